"""The fault scenarios (deploy/scenarios/faults/), each flown by ``swarm run`` in wall clock on the
bundled plant: the fault is carried out at its flight time and is in the recording, the swarm stays
safe, and the formation comes back; against the fault-free flight where the fault is a link's."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.bench.faults import touched, track_deviation
from swarm.fault_spec import fault_end
from swarm.recording import read_recording, run_events
from swarm.runtime.report import load_run_scenario, series_from_recording
from swarm.scenario import load_scenario
from swarm.wire import agent_of_key, decode_stats, decode_telemetry, vehicle_of_key

from conftest import SCENARIOS, all_gone, finish, run_metrics, start_run, wait_started

FAULTS = SCENARIOS / "faults"
pytestmark = pytest.mark.timeout(300)


def fly(name: str, tmp_path: Path, *extra: str) -> dict:
    """``swarm run faults/<name>.toml`` in wall clock; its metrics, once every process is gone."""
    proc = start_run(FAULTS / f"{name}.toml", tmp_path, "--clock", "wallclock", "--quiet", *extra)
    _, pids = wait_started(proc)
    code, _, err = finish(proc, 240)
    assert code == 0, err[-3000:]
    assert all_gone(pids)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["run"]["completed"], metrics["run"]
    return metrics


def fault_events(run_dir: Path) -> list[list]:
    return [e for e in run_events(run_dir / "recording.mcap") if e[1] == "fault"]


def off_fault_free_track(run_dir: Path, agents: list[int]) -> float:
    """How far (m) ``agents``' vehicles got from where the fault-free flight has them at the same tick."""
    scenario = load_run_scenario(run_dir)
    _, off = track_deviation(scenario, run_dir)
    cols = [assemble(scenario).ids.index(i) for i in agents]
    return float(np.nanmax(off[:, cols]))


def counters_of(run_dir: Path, agent: int) -> dict:
    stats = [decode_stats(payload, agent).counters for _, key, payload in read_recording(run_dir / "recording.mcap")
             if agent_of_key(key, "stats") == agent]
    assert len(stats) >= 1
    return stats[-1]


def test_a_fault_ends_when_its_process_is_back_or_its_window_is_over_and_touches_its_own():
    kill, lost, router, drop, split = (load_scenario(FAULTS / f"{name}.toml").faults[0] for name in
                                       ("agent_kill", "agent_lost", "router_restart", "ring_link_drop", "line_split"))
    assert (fault_end(kill), fault_end(lost), fault_end(router), fault_end(drop), fault_end(split)) == (5.0, np.inf, 5.0,
                                                                                                        9.0, np.inf)
    assert touched(kill, (1, 2, 3, 4)) == {3} and touched(drop, (1, 2, 3, 4)) == {2, 3}
    assert touched(router, (1, 2, 3, 4)) == {1, 2, 3, 4}


def test_ring_link_drop_ends_where_the_fault_free_flight_does(tmp_path):
    m = fly("ring_link_drop", tmp_path)
    free = run_metrics("rates/ring_50hz")
    assert m["safe"] and m["min_h"] > 0.0
    assert abs(m["final_formation_error"] - free["final_formation_error"]) < 0.02  # m
    assert sum(m["messages_received"]["2"].values()) < sum(m["messages_received"]["1"].values())  # 2-3 was down


def test_line_split_keeps_the_halves_apart(tmp_path):
    m = fly("line_split", tmp_path)
    assert m["safe"] and m["min_interagent_distance"] > 0.5  # the safety radius (m)


def test_an_agent_killed_and_restarted_rejoins_and_its_neighbours_keep_their_track(tmp_path):
    m = fly("agent_kill", tmp_path)
    events = fault_events(tmp_path)
    assert [e[2] for e in events] == ["agent_kill"] and m["run"]["restarts"] == {"agent 3": 1}
    assert m["safe"] and m["min_h"] > 0.0 and m["min_interagent_distance"] > 0.5
    assert m["final_formation_error"] < 0.05  # m
    # while agent 3 is gone its neighbours fly on without it, and while it catches up (rejoining) they
    # leave it out rather than being drawn back towards it: measured 0.79 m, at 4.5 s (1.36 m when
    # they followed it at once)
    assert off_fault_free_track(tmp_path, [1, 2, 4]) < 1.0  # m
    assert counters_of(tmp_path, 2)["ignored_neighbours"] > 0
    plant = json.loads((tmp_path / "plant.json").read_text())
    assert plant["held_periods"] > 0  # vehicle 3 was held while its agent was gone
    counters = counters_of(tmp_path, 3)
    assert counters["resumed_from_tick"] >= 140 and counters["state_file_refused"] == 0  # killed at 3 s = tick 150


def test_an_agent_killed_for_good_leaves_its_vehicle_held_and_the_others_reach_their_targets(tmp_path):
    m = fly("agent_lost", tmp_path)
    assert [e[2] for e in fault_events(tmp_path)] == ["agent_kill"] and m["run"]["restarts"] == {}
    assert m["safe"] and m["min_interagent_distance"] > 0.5
    asm = assemble(load_scenario(FAULTS / "agent_lost.toml"))
    final = {int(i): np.array(x) for i, x in m["final_positions"].items()}
    for a, i in enumerate(asm.ids):
        if i != 3:
            assert np.linalg.norm(final[i] - asm.targets[a]) < 0.05, i  # m
    run, _ = series_from_recording(asm, tmp_path / "recording.mcap")
    at_kill = run.x[140, asm.ids.index(3)]  # its last states, just before the kill at tick ~150
    assert np.linalg.norm(final[3] - at_kill) < 1.0  # held where it was (m), not drifted off


def test_a_frozen_agent_resumes_and_the_formation_comes_back(tmp_path):
    m = fly("agent_freeze", tmp_path)
    events = [e[1:3] for e in run_events(tmp_path / "recording.mcap")]
    assert ["fault", "agent_freeze"] in events and ["agent 3", "resumed"] in events
    assert m["safe"] and m["final_formation_error"] < 0.05 and m["gap_ticks"]["3"] > 100  # 3 s frozen
    assert off_fault_free_track(tmp_path, [1, 2, 4]) < 1.0  # m: it rejoins after its gap (measured 0.85 m)


def test_a_killed_gateway_is_restarted_and_the_plant_answers_it(tmp_path):
    m = fly("gateway_kill", tmp_path)
    assert m["run"]["restarts"] == {"gateway": 1}
    assert m["safe"] and m["min_h"] > 0.0 and m["min_interagent_distance"] > 0.5
    assert m["final_formation_error"] < 0.05
    assert all(gap > 50 for gap in m["gap_ticks"].values())  # no telemetry while it was gone
    # the gap is not counted as missed: were it, each agent's missed ticks would hold its gap (100-150 ticks);
    # a loaded host misses some ticks of its own (66 of 3,382 in all on one at a quarter of its speed)
    assert all(m["missed_ticks"][i] < m["gap_ticks"][i] / 2 for i in m["gap_ticks"])


@pytest.mark.parametrize("mode", ["peer", "client"])
def test_a_restarted_router_is_reconnected_to(tmp_path, mode):
    m = fly("router_restart", tmp_path, "--mode", mode)
    events = run_events(tmp_path / "recording.mcap")
    assert [e[1:3] for e in events if e[1] == "router"] == [["router", "restarted"], ["router", "ready"]]
    assert m["safe"] and m["min_h"] > 0.0 and m["final_formation_error"] < 0.05
    gaps = m["gap_ticks"].values()
    if mode == "peer":  # direct links between peers: the router is not on the data path (a host's stall aside)
        assert all(gap < 50 for gap in gaps)
    else:  # clients: nothing flows until they are back; the router was gone 2 s and took ~0.7 s to start
        assert all(gap > 50 for gap in gaps)
        ready = next(e[0] for e in events if e[1:3] == ["router", "ready"])
        back = min(t for t, key, _ in read_recording(tmp_path / "recording.mcap")
                   if t > ready and key.endswith("/telemetry"))
        assert back - ready < 3.0  # s: generous; docs/faults.md has the measured figure


def telemetry_gap(recording: Path, after: float) -> float:
    """The longest time (s) without any vehicle's telemetry in the recording after time ``after``, until the flight's end."""
    times = [t for t, key, _ in read_recording(recording) if t > after and key.endswith("/telemetry")]
    return float(np.diff(times).max())


def test_with_two_routers_clients_move_to_the_second_when_the_first_dies(tmp_path):
    m = fly("router_failover", tmp_path, "--mode", "client")
    events = run_events(tmp_path / "recording.mcap")
    killed = next(e[0] for e in events if e[1:3] == ["fault", "router_restart"])
    assert [e[1:3] for e in events if e[1].startswith("router")] == [["router", "restarted"], ["router", "ready"]]
    assert m["safe"] and m["min_h"] > 0.0 and m["final_formation_error"] < 0.05
    assert telemetry_gap(tmp_path / "recording.mcap", killed - 1.0) < 1.0  # s: no single point of failure


def test_a_silent_vehicle_is_held_and_its_agent_steps_again_when_it_reports(tmp_path):
    m = fly("vehicle_silent", tmp_path)
    assert [e[2] for e in fault_events(tmp_path)] == ["vehicle_silent"]
    assert m["safe"] and m["min_h"] > 0.0 and m["final_formation_error"] < 0.05
    assert m["gap_ticks"]["2"] > 100 and m["gap_ticks"]["1"] < 50  # 3 s silent: 150 ticks; 1 heard on
    assert off_fault_free_track(tmp_path, [1, 3, 4]) < 1.0  # m (measured 0.26 m)


def wait_for_flight_time(recording: Path, t: float, timeout: float = 120.0) -> None:
    """Return once the recording holds telemetry of flight time ``t`` (s) or later."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if recording.exists():
            for _, key, payload in read_recording(recording):
                vid = vehicle_of_key(key, "telemetry")
                if vid is not None and decode_telemetry(payload, vid, 2, {1, 2, 3, 4}).t >= t:
                    return
        time.sleep(0.3)
    pytest.fail(f"no telemetry of t >= {t} s after {timeout} s")


def swarm_fault(router: str, *words: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarm.cli", "fault", "--connect", router, "--swarm", "rates_ring_50hz",
                           *words], capture_output=True, text=True, timeout=60)


def test_swarm_fault_injects_into_a_running_swarm_and_refuses_what_it_has_not(tmp_path):
    proc = start_run(SCENARIOS / "rates" / "ring_50hz.toml", tmp_path, "--clock", "wallclock", "--quiet",
                     "--set", "simulation.duration=30")
    router, pids = wait_started(proc)
    wait_for_flight_time(tmp_path / "recording.mcap", 2.0)
    # the loss outlasts agent 3's restart however slow the host is to start it (each swarm fault, and the
    # restarted agent, start a Python process and a Zenoh session: seconds on a loaded host)
    drop = swarm_fault(router, "link_loss", "edge=[2, 3]", "fraction=1.0", "duration=12.0")
    kill = swarm_fault(router, "agent_kill", "agent=3", "restart_after=1.0")  # it comes back while 2-3 is down
    stranger = swarm_fault(router, "agent_kill", "agent=9")
    typo = swarm_fault(router, "link_loss", "edge=[1, 2]", "fractoin=0.5")
    code, _, err = finish(proc, 200)
    assert code == 0, err[-3000:]
    assert all_gone(pids)
    assert kill.returncode == 0 and "taken: agent_kill 3, restart after 1 s" in kill.stdout, kill.stderr
    assert drop.returncode == 0 and "taken: link_loss 2-3 100% for 12 s" in drop.stdout, drop.stderr
    assert stranger.returncode == 1 and "agent: 9 is not an agent id" in stranger.stderr
    assert typo.returncode == 2 and "fractoin: Extra inputs are not permitted" in typo.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert sorted(e[2] for e in fault_events(tmp_path)) == ["agent_kill", "link_loss"]
    assert m["run"]["restarts"] == {"agent 3": 1}
    for i in (2, 3):  # both ends of the link took it in and dropped what it lost - agent 3 after its restart too
        counters = counters_of(tmp_path, i)
        assert counters["live_faults"] == 1 and counters["fault_dropped"] > 50, counters
    assert "resumed_from_tick" in counters_of(tmp_path, 3)  # those are the restarted agent's counters
    assert counters_of(tmp_path, 1)["live_faults"] == 0 and counters_of(tmp_path, 4)["live_faults"] == 0
    assert m["safe"] and m["min_h"] > 0.0 and m["final_formation_error"] < 0.05
