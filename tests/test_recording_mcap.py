"""A run's recording is an MCAP file that the maintained readers open: every channel with a schema,
the wire channels as many messages as the processes' own counters say crossed the wire, the scene
where the states say the vehicles were, on the flight clock; `swarm report` remakes the run's
metrics from it exactly, and `swarm sim --mcap` writes the same view channels."""

import json
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from swarm.assembly import assemble
from swarm.scenario import load_scenario
from swarm.wire import agent_of_key, decode_state, decode_stats, vehicle_of_key

from conftest import SCENARIOS, finish, start_run

RING_50HZ = SCENARIOS / "rates" / "ring_50hz.toml"
DURATION = 2.0  # s: 100 ticks at 50 Hz
TICKS = 100


def summary_of(path: Path):
    with path.open("rb") as f:
        return make_reader(f).get_summary()


def scene_positions(path: Path) -> dict[int, dict[str, tuple[float, float, float]]]:
    """Each vehicle's sphere position in every /view/scene message, by the message's log time (ns)."""
    out: dict[int, dict[str, tuple[float, float, float]]] = {}
    with path.open("rb") as f:
        for _, _, message, scene in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/view/scene"]):
            out[message.log_time] = {e.id: (e.spheres[0].pose.position.x, e.spheres[0].pose.position.y,
                                            e.spheres[0].pose.position.z) for e in scene.entities
                                     if e.id.startswith("vehicle/")}
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run")
    code, _, err = finish(start_run(RING_50HZ, out, "--set", f"simulation.duration={DURATION}", "--quiet"), 200)
    assert code == 0, err
    return out


@pytest.mark.timeout(240)
def test_every_channel_has_a_schema_and_the_wire_channels_hold_what_the_processes_counted(run_dir):
    path = run_dir / "recording.mcap"
    summary = summary_of(path)
    assert summary is not None and summary.statistics is not None  # complete and indexed
    counts = {c.topic: summary.statistics.channel_message_counts.get(c.id, 0) for c in summary.channels.values()}
    for channel in summary.channels.values():
        assert channel.schema_id in summary.schemas and summary.schemas[channel.schema_id].data
    wire = {c.topic: c for c in summary.channels.values() if c.message_encoding == "msgpack"}
    assert {summary.schemas[c.schema_id].name for c in wire.values()} >= {"swarm.wire.state", "swarm.wire.cmd",
                                                                          "swarm.wire.telemetry", "swarm.wire.stats"}
    final: dict[str, dict] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=[t for t in wire if t.endswith("/stats")],
                                                                log_time_order=False):
            final[channel.topic] = decode_stats(message.data, agent_of_key(channel.topic, "stats") or 0).counters
    ticks = Counter()
    for topic, counters in final.items():
        if (agent := agent_of_key(topic, "stats")) is not None:
            ticks[agent] = counters["ticks"]
            assert counts[f"swarm/rates_ring_50hz/agent/{agent}/state"] == counts[f"swarm/rates_ring_50hz/agent/{agent}/cmd"] \
                == counters["ticks"] == TICKS
    assert set(ticks) == {1, 2, 3, 4}
    telemetry = sum(n for topic, n in counts.items() if vehicle_of_key(topic, "telemetry") is not None)
    assert telemetry == final["swarm/rates_ring_50hz/gateway/stats"]["telemetry"]
    assert counts["/view/scene"] == TICKS  # one frame per control tick
    assert all(counts[f"/view/agent/{i}"] == TICKS for i in (1, 2, 3, 4))


@pytest.mark.timeout(240)
def test_the_scene_is_where_the_states_say_on_the_flight_clock(run_dir):
    path = run_dir / "recording.mcap"
    asm = assemble(load_scenario(RING_50HZ))
    states: dict[int, dict[str, np.ndarray]] = defaultdict(dict)
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if (agent := agent_of_key(channel.topic, "state")) is not None:
                msg = decode_state(message.data, agent, asm.scenario.n, asm.scenario.m, asm.parameter_columns)
                assert message.log_time == round(msg.t * 1e9)  # the flight clock
                states[message.log_time][f"vehicle/{agent}"] = msg.x
    scenes = scene_positions(path)
    assert len(scenes) == TICKS and set(scenes) == set(states)
    for t, vehicles in scenes.items():
        assert set(vehicles) == {"vehicle/1", "vehicle/2", "vehicle/3", "vehicle/4"}
        for vid, (x, y, z) in vehicles.items():
            assert (x, y, z) == (states[t][vid][0], states[t][vid][1], 0.0)  # exact: float64 both ways


@pytest.mark.timeout(240)
def test_report_remakes_the_runs_metrics_exactly_and_sim_writes_the_same_view(run_dir, tmp_path):
    first = json.loads((run_dir / "metrics.json").read_text())
    (run_dir / "metrics.json").unlink()
    done = subprocess.run([sys.executable, "-m", "swarm.cli", "report", str(run_dir)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads((run_dir / "metrics.json").read_text()) == first
    sim = subprocess.run([sys.executable, "-m", "swarm.cli", "sim", str(RING_50HZ), "--set", f"simulation.duration={DURATION}",
                          "--mcap", "--no-plots", "--quiet", "--out", str(tmp_path)], capture_output=True, text=True,
                         timeout=120)
    assert sim.returncode == 0, sim.stderr
    view = {c.topic: c for c in summary_of(run_dir / "recording.mcap").channels.values() if c.topic.startswith("/view/")}
    simulated = {c.topic: c for c in summary_of(tmp_path / "recording.mcap").channels.values()}
    assert set(simulated) == set(view) and all(simulated[t].message_encoding == view[t].message_encoding for t in view)
    net, alone = scene_positions(run_dir / "recording.mcap"), scene_positions(tmp_path / "recording.mcap")
    assert set(alone) == set(net)
    for t in net:  # the lockstep run reproduces the simulation (tests/test_runtime.py): so does its scene
        assert np.allclose([net[t][v] for v in sorted(net[t])], [alone[t][v] for v in sorted(net[t])], atol=1e-6)
