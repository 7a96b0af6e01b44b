"""The networked runtime as a user runs it: real processes, real Zenoh sessions, real MAVLink sockets."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import msgpack
import numpy as np
import pytest
import zenoh

from swarm.link_faults import unit_draw
from swarm.runtime.session import session_config
from swarm.wire import SCHEMA_VERSION, command_key, state_key, telemetry_key

from conftest import SCENARIOS, all_gone, finish, run_metrics, start_run, wait_started

RING = SCENARIOS / "paper" / "ring_adaptive_filter.toml"
RING_50HZ = SCENARIOS / "rates" / "ring_50hz.toml"
@pytest.mark.timeout(240)
@pytest.mark.parametrize("mode", ["auto", "client"])  # 4 agents: auto is a peer mesh; client: a star through the router
def test_lockstep_run_reproduces_the_simulator(tmp_path, mode):
    proc = start_run(RING, tmp_path, "--set", "simulation.duration=1.5", "--quiet", "--mode", mode)
    _, pids = wait_started(proc)
    code, _, err = finish(proc, 200)
    assert code == 0, err
    assert all_gone(pids)
    net = json.loads((tmp_path / "metrics.json").read_text())
    sim = run_metrics("paper/ring_adaptive_filter", overrides=("simulation.duration=1.5",))
    for i in "1234":
        assert np.allclose(net["final_positions"][i], sim["final_positions"][i], atol=1e-6, rtol=0)
    assert net["min_h"] == pytest.approx(sim["min_h"], abs=1e-6)
    assert net["qp_solves"] == sim["qp_solves"]
    # Each agent heard from its graph neighbours only, every tick.
    neighbours = {"1": {"2", "4"}, "2": {"1", "3"}, "3": {"2", "4"}, "4": {"1", "3"}}
    for agent, sources in net["messages_received"].items():
        assert set(sources) == neighbours[agent]
        assert all(count >= 1499 for count in sources.values())
    assert net["ticks"] == {i: 1500 for i in "1234"}
    assert all(not r for r in net["messages_rejected"].values())
    assert net["plant_report_lateness_ms"] is None  # simulated time: no schedule to be late for
    for name in ("recording.mcap", "plant.json", "trajectories.png", "barrier.png", "formation_error.png"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.timeout(120)
def test_ctrl_c_stops_every_process(tmp_path):
    proc = start_run(RING, tmp_path, "--set", "simulation.duration=60")
    _, pids = wait_started(proc)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    code, _, err = finish(proc, 60)
    assert code == 130
    assert "interrupted" in err
    assert all_gone(pids)


@pytest.mark.timeout(120)
def test_a_killed_agent_stops_a_lockstep_run_and_is_named_and_the_partial_run_reported(tmp_path):
    proc = start_run(RING, tmp_path, "--set", "simulation.duration=60", "--quiet")
    _, pids = wait_started(proc)
    recording = tmp_path / "recording.mcap"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (recording.exists() and recording.stat().st_size > 100_000):
        time.sleep(0.2)  # well into the flight: ~100 kB is ~60 ticks of the four agents' messages
    agent3 = pids[2 + 3]  # router, plant, gateway, agents 1..4
    os.kill(agent3, signal.SIGKILL)
    code, _, err = finish(proc, 60)
    assert code == 1
    assert "agent 3 exited with status -9; stopping the run (every lockstep tick waits for every process)" in err
    assert all_gone(pids)
    run = json.loads((tmp_path / "metrics.json").read_text())["run"]
    assert not run["completed"] and run["ended"] == "agent 3 exited with status -9"


HOSTILE = {
    "garbage": b"\xc1\xc1\xc1 not msgpack",
    "not_a_record": msgpack.packb({"v": SCHEMA_VERSION, "kind": "state", "id": 2}),
    "bad_version": msgpack.packb([7, "state", 2]),
}


def vec(*values: float) -> bytes:
    return np.array(values, dtype="<f8").tobytes()


def hostile_states(sender: int) -> list[bytes]:
    def record(id=sender, k=0, vectors=vec(*[0.0] * 24)):  # x, z, delta, u (n = m = 2), theta (16)
        return msgpack.packb([SCHEMA_VERSION, "state", id, k, 0.0, 0, 2, vectors, True])

    variants = [record(vectors="a"), record(vectors=vec(float("nan"), *[0.0] * 23)), record(vectors=vec(*[0.0] * 30000)),
                record(vectors=[0.0] * 24), record(id=sender + 1), record(k=0), record(k=10**9)]
    return list(HOSTILE.values()) + variants


def hostile_telemetry(vid: int) -> list[bytes]:
    def record(id=vid, k=0, ids=(), vectors=vec(0.0, 0.0, 0.0, 0.0)):  # x, velocity (n = 2), then the vehicles in reach
        return msgpack.packb([SCHEMA_VERSION, "telemetry", id, k, 0.0, ids if isinstance(ids, str) else list(ids), vectors])

    other = vid % 4 + 1
    variants = [record(vectors=vec(1e308 * 10, 0.0, 0.0, 0.0)), record(id=vid + 1), record(ids=(99,), vectors=vec(*[0.0] * 8)),
                record(ids=(other,), vectors=vec(0.0, 0.0, 0.0, 0.0, float("nan"), 0.0, 0.0, 0.0, 0.0)), record(ids="many"),
                record(ids=(other,), vectors=vec(0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, -1.0)),  # a negative margin
                record(k=10**9)]  # a tick from the far future must not become the agent's clock
    return list(HOSTILE.values()) + variants


def hostile_commands(vid: int) -> list[bytes]:
    def record(id=vid, k=0, u=vec(5.0, 5.0)):
        return msgpack.packb([SCHEMA_VERSION, "cmd", id, k, 0.0, u])

    # an old tick replayed; a tick from the far future (a stamp beyond MAVLink's uint32 milliseconds); a
    # finite velocity beyond MAVLink's float32
    return list(HOSTILE.values()) + [record(u=vec(1e9, float("inf"))), record(id=vid + 1), record(k=0), record(k=10**9),
                                     record(u=vec(1e300, 0.0))]


@pytest.mark.timeout(240)
def test_hostile_messages_are_rejected_counted_and_change_nothing(tmp_path):
    overrides = ("simulation.duration=4",)
    proc = start_run(RING_50HZ, tmp_path, *sum((["--set", o] for o in overrides), []), "--quiet")
    router, pids = wait_started(proc)
    swarm = "rates_ring_50hz"
    with zenoh.open(session_config("peer", [router])) as attacker:
        progress = []
        watch = attacker.declare_subscriber(state_key(swarm, 1), lambda s: progress.append(1))
        deadline = time.monotonic() + 120
        while len(progress) < 5 and time.monotonic() < deadline:  # tick 0 is "old" from here on
            time.sleep(0.01)
        watch.undeclare()
        while proc.poll() is None and time.monotonic() < deadline:
            for agent in (1, 2, 3, 4):
                for payload in hostile_states(agent):
                    attacker.put(state_key(swarm, agent), payload)
                for payload in hostile_telemetry(agent):
                    attacker.put(telemetry_key(swarm, agent), payload)
                for payload in hostile_commands(agent):  # what the gateway reads
                    attacker.put(command_key(swarm, agent), payload)
            time.sleep(0.02)
    code, _, err = finish(proc, 100)
    assert code == 0, err
    assert all_gone(pids)
    net = json.loads((tmp_path / "metrics.json").read_text())
    reasons = set()
    for counts in net["messages_rejected"].values():
        reasons |= set(counts)
    for expected in ("undecodable", "not_a_record", "bad_version", "bad_vectors", "not_finite", "too_large", "id_mismatch",
                     "stale", "future_tick", "bad_others"):
        assert expected in reasons, (expected, net["messages_rejected"])
    assert net["safe"]
    gateway_log = (tmp_path / "logs" / "gateway.log").read_text()
    assert "rejected {" in gateway_log
    for reason in ("id_mismatch", "undecodable", "stale", "future_tick", "out_of_range"):
        assert f"'{reason}'" in gateway_log, gateway_log
    sim = run_metrics("rates/ring_50hz", overrides=overrides)
    for i in "1234":  # every forged message was dropped: the run is the simulator's, to the bit
        assert np.allclose(net["final_positions"][i], sim["final_positions"][i], atol=1e-6, rtol=0)


@pytest.mark.timeout(120)
def test_wallclock_run_keeps_its_rate(tmp_path):
    proc = start_run(RING_50HZ, tmp_path, "--clock", "wallclock", "--set", "simulation.duration=4", "--quiet")
    _, pids = wait_started(proc)
    code, _, err = finish(proc, 100)
    assert code == 0, err
    assert all_gone(pids)
    net = json.loads((tmp_path / "metrics.json").read_text())
    assert net["safe"]
    ticks = sum(net["ticks"].values())
    missed = sum(net["missed_ticks"].values())
    assert ticks >= 4 * 190 and missed <= 0.05 * ticks
    late = net["plant_report_lateness_ms"]  # the plant's own account of keeping real time
    assert 0 < late["p50"] <= late["p99"] <= late["max"] and 0 <= late["behind"] < late["periods"] == 200


MONITOR_SHOWS = ("4 agents", "agent   3  tick",
                 "4 agents, unreadable {'undecodable': ",  # what the monitor itself read
                 "ALARM: agent 2 rejected ", "ALARM: agent 4 rejected ")  # what agent 3's neighbours rejected, as it happened


def _monitor_until(router: str, needed: tuple[str, ...], seconds: float) -> tuple[int, str]:
    """``swarm monitor`` the ring until its output holds every string of ``needed`` (at most ``seconds``;
    agents publish their counters once a second of flight time, which a loaded host stretches), then
    stopped with SIGINT; its exit code and output."""
    mon = subprocess.Popen([sys.executable, "-m", "swarm.cli", "monitor", "--swarm", "paper_ring_adaptive_filter",
                            "--connect", router, "--seconds", str(seconds)], stdout=subprocess.PIPE, text=True)
    shown = ""
    assert mon.stdout is not None
    try:
        for line in mon.stdout:
            shown += line
            if all(s in shown for s in needed):
                break
        mon.send_signal(signal.SIGINT)
        rest, _ = mon.communicate(timeout=30)
    finally:
        if mon.poll() is None:  # it did not stop: never leave it behind
            mon.kill()
            mon.wait()
    return mon.returncode, shown + rest


@pytest.mark.timeout(120)
def test_monitor_shows_a_live_swarm(tmp_path):
    proc = start_run(RING, tmp_path, "--set", "simulation.duration=60", "--quiet")
    router, pids = wait_started(proc)
    try:
        with zenoh.open(session_config("peer", [router])) as attacker:  # garbage on a state key: counted
            garbage = attacker.declare_publisher(state_key("paper_ring_adaptive_filter", 3))
            stop = threading.Event()

            def forge() -> None:
                while not stop.wait(0.1):
                    garbage.put(HOSTILE["garbage"])

            forger = threading.Thread(target=forge)
            forger.start()
            try:
                code, shown = _monitor_until(router, MONITOR_SHOWS, 60.0)
            finally:
                stop.set()
                forger.join(5)
                garbage.undeclare()
    finally:
        proc.send_signal(signal.SIGINT)
        finish(proc, 60)
    assert code == 0
    for expected in MONITOR_SHOWS:
        assert expected in shown, (expected, shown)
    for neighbour in (2, 4):
        alarm = next(line for line in shown.splitlines() if line.startswith(f"ALARM: agent {neighbour} rejected "))
        assert "undecodable" in alarm, alarm
    row = next(line for line in shown.splitlines() if "agent   3  tick" in line)
    x = row.split("x [")[1].split("]")[0].split()
    assert len(x) == 2 and all(abs(float(v)) < 50.0 for v in x), row  # the position in metres (n = 2)
    assert all_gone(pids)


def lockstep_matches_the_simulator(name: str, overrides: tuple[str, ...], tmp_path) -> dict:
    """``swarm run deploy/scenarios/<name>.toml`` in lockstep: its metrics, once its final positions are
    checked to be the simulator's."""
    proc = start_run(SCENARIOS / f"{name}.toml", tmp_path, *sum((["--set", o] for o in overrides), []), "--quiet")
    code, _, err = finish(proc, 180)
    assert code == 0, err
    net = json.loads((tmp_path / "metrics.json").read_text())
    sim = run_metrics(name, overrides=overrides)
    for i in "1234":
        assert np.allclose(net["final_positions"][i], sim["final_positions"][i], atol=1e-6, rtol=0)
    assert net["safe"]
    return net


@pytest.mark.timeout(200)
def test_link_faults_are_injected_and_the_lockstep_run_still_matches(tmp_path):
    net = lockstep_matches_the_simulator("faults/line_split", ("simulation.duration=5", "faults.0.start=1.0"), tmp_path)
    # 2 and 3 stopped hearing each other at t = 1 s (50 ticks in), the others did not.
    assert net["messages_received"]["2"]["3"] < 60 and net["messages_received"]["2"]["1"] >= 249


@pytest.mark.timeout(200)
def test_partial_loss_and_delay_in_lockstep_lose_and_delay_what_the_simulator_does(tmp_path):
    overrides = ("simulation.duration=5", "faults.0.start=1.0", "faults.1.start=1.5")
    net = lockstep_matches_the_simulator("faults/lossy_links", overrides, tmp_path)
    # 1-2 loses 30 % of the 200 messages each way from t = 1 s to the end: the draws say which
    lost = sum(unit_draw(1, 2, k) < 0.3 for k in range(50, 250))
    assert 249 - lost <= net["messages_received"]["2"]["1"] <= 250 - lost and 40 < lost < 80  # the last may be late
    assert net["messages_received"]["4"]["3"] >= 249  # delayed, not lost


def test_lockstep_refuses_random_loss(tmp_path):
    done = subprocess.run([sys.executable, "-m", "swarm.cli", "run", str(SCENARIOS / "rates" / "ring_20hz_lossy.toml"),
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "network.drop_probability: random loss is simulated by swarm sim only" in done.stderr
