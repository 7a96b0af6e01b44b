"""The gateway's flight sequence against the bundled plant's autopilot emulation, for both profiles,
and the faults of the MAVLink side: real processes, real MAVLink datagrams on loopback."""

import json
import os
import signal
import subprocess
import sys

import pytest

from swarm.runtime.report import vehicle_phases

from conftest import SCENARIOS, all_gone, finish, start_run, wait_for_phase, wait_started

COPTER_PLANT = SCENARIOS / "sitl" / "copter_4_plant.toml"
SEQUENCE = ["connecting", "estimator", "mode", "arming", "takeoff", "airborne", "formation", "landing", "landed"]
SHORT = ("--set", "simulation.duration=8", "--quiet")


def in_order(phases: list[str], expected: list[str]) -> bool:
    """Whether ``expected`` appears in ``phases`` in that order (other phases may come between)."""
    it = iter(phases)
    return all(step in it for step in expected)


def assert_flew_and_landed(metrics: dict, ids=(1, 2, 3, 4)) -> None:
    for vid in ids:
        entry = metrics["vehicles"][str(vid)]
        assert in_order(entry["phases"], SEQUENCE), (vid, entry["events"])
        assert entry["final"] == "landed" and entry["detail"].startswith("disarmed"), (vid, entry["events"])


@pytest.mark.timeout(400)
@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_copter_formation_flies_the_whole_sequence_on_the_emulation(tmp_path, autopilot):
    proc = start_run(COPTER_PLANT, tmp_path, "--set", f'vehicles.autopilot="{autopilot}"', "--set",
                     "simulation.duration=60", "--quiet")  # ~45 s to within 0.5 m
    _, pids = wait_started(proc)
    code, out, err = finish(proc, 360)
    assert code == 0, err[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["safe"] and metrics["min_h"] > 0.0
    assert metrics["min_interagent_distance"] >= 2.0  # the scenario's safety radius, over every plant step
    assert metrics["final_formation_error"] < 0.5
    assert_flew_and_landed(metrics)
    assert all_gone(pids)


def _run_with(tmp_path, *sets: str, timeout: float = 200) -> tuple[int, str, dict, list[int]]:
    args = [item for s in sets for item in ("--set", s)]
    proc = start_run(COPTER_PLANT, tmp_path, *SHORT, *args)  # later settings win
    _, pids = wait_started(proc)
    code, _, err = finish(proc, timeout)
    assert all_gone(pids)
    return code, err, vehicle_phases(tmp_path / "recording.mcap"), pids


def _failed_run(tmp_path, setting: str) -> tuple[str, dict]:
    """A short run with one fault that fails the takeoff: the gateway's log and the vehicles' phases."""
    code, _, phases, _ = _run_with(tmp_path, setting)
    assert code == 1
    return (tmp_path / "logs" / "gateway.log").read_text(), phases


@pytest.mark.timeout(240)
def test_a_refused_arming_names_the_vehicle_the_command_and_the_result_and_lands_the_rest(tmp_path):
    gateway, phases = _failed_run(tmp_path, "vehicles.emulation.refuse_arming=[2]")
    assert ("vehicle 2: arming refused: MAV_CMD_COMPONENT_ARM_DISARM answered MAV_RESULT_DENIED 3 times; the "
            "autopilot said: Arm: refused (emulation fault refuse_arming)" in gateway)
    assert phases["2"]["final"] == "failed" and "arming" in phases["2"]["phases"]
    assert "takeoff" not in phases["2"]["phases"]
    for vid in ("1", "3", "4"):  # they armed or took off meanwhile: down and disarmed again
        assert phases[vid]["final"] == "landed", phases[vid]["events"]
        assert "formation" not in phases[vid]["phases"]


@pytest.mark.timeout(240)
def test_a_refused_mode_change_is_a_clear_error_and_nobody_flies(tmp_path):
    gateway, phases = _failed_run(tmp_path, "vehicles.emulation.refuse_mode=[3]")
    assert "vehicle 3: GUIDED refused: MAV_CMD_DO_SET_MODE answered MAV_RESULT_DENIED 3 times" in gateway
    assert phases["3"]["final"] == "failed" and "arming" not in phases["3"]["phases"]
    assert all(phases[v]["final"] == "landed" and "formation" not in phases[v]["phases"] for v in ("1", "2", "4"))


@pytest.mark.timeout(240)
def test_a_wrong_system_id_on_the_link_names_both_ids(tmp_path):
    gateway, phases = _failed_run(tmp_path, "vehicles.emulation.wrong_sysid=[4]")
    assert "vehicle 4 on udpout:127.0.0.1:" in gateway
    assert "the autopilot's HEARTBEAT has system id 104, the scenario expects 4" in gateway
    assert phases["4"]["final"] == "failed"


@pytest.mark.timeout(240)
def test_garbage_bytes_on_a_link_are_counted_and_the_flight_goes_on(tmp_path):
    code, err, phases, _ = _run_with(tmp_path, "vehicles.emulation.garbage=[1]")
    assert code == 0, err[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert_flew_and_landed(metrics)
    counters = (tmp_path / "logs" / "gateway.log").read_text().splitlines()[-1]
    assert "'bad_data'" in counters  # counted, not raised
    assert metrics["safe"]


@pytest.mark.timeout(240)
def test_a_vehicle_that_goes_silent_is_reported_lost_and_the_others_fly_on(tmp_path):
    code, err, phases, _ = _run_with(tmp_path, 'vehicles.emulation.silent_after={"2" = 10.0}',
                                     "simulation.duration=12")
    assert code == 0, err[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    two = metrics["vehicles"]["2"]
    assert "lost" in two["phases"] and two["phases"].index("lost") > two["phases"].index("formation")
    assert any(event[1] == "lost" and "no HEARTBEAT for 3 s" in event[2] for event in two["events"])
    assert two["final"] == "failed" and "no COMMAND_ACK" in two["detail"]  # it cannot be told to land
    assert_flew_and_landed(metrics, ids=(1, 3, 4))
    # the others kept clear of it by the plant's truth: of where it was dead-reckoned to fly on (its
    # last setpoint, then braking) by the safety radius plus a margin for its unknown Lambda, bias, wind
    assert metrics["min_interagent_distance"] >= metrics["safety_radius"] and metrics["safe"]


@pytest.mark.timeout(240)
def test_the_monitor_shows_phases_and_an_agent_killed_mid_flight_is_restarted_and_its_vehicle_flies_on(tmp_path):
    """Agent 3 is killed mid-flight: the gateway holds its vehicle, the launcher restarts the agent,
    the vehicle flies the formation again, and the run completes with the exit and the restart in
    its metrics."""
    proc = start_run(COPTER_PLANT, tmp_path, "--set", "simulation.duration=60", "--quiet")
    router, pids = wait_started(proc)
    recording = tmp_path / "recording.mcap"
    wait_for_phase(recording, 3, "formation")
    monitor = subprocess.run([sys.executable, "-m", "swarm.cli", "monitor", "--swarm", "sitl_copter_4_plant",
                              "--connect", router, "--seconds", "3"], capture_output=True, text=True, timeout=60)
    assert monitor.returncode == 0, monitor.stderr
    assert "  vehicle   3  formation" in monitor.stdout, monitor.stdout  # the vehicles' phases beside the agents
    agent_3 = pids[-2]  # the launcher lists router, plant, gateway, then the agents in id order
    os.kill(agent_3, signal.SIGKILL)
    code, _, err = finish(proc, 200)
    assert code == 0, err[-3000:]
    assert "agent 3 exited with status -9; restarting it in 0.5 s" in err and "agent 3 restarted" in err
    phases = vehicle_phases(recording)
    three = phases["3"]
    assert in_order(three["phases"], ["formation", "holding", "formation", "landing", "landed"]), three["events"]
    assert any(e[1] == "holding" and "its agent is gone" in e[2] for e in three["events"])
    assert all(phases[v]["final"] == "landed" for v in ("1", "2", "3", "4"))
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["run"]["completed"] and metrics["run"]["restarts"] == {"agent 3": 1}
    assert [e[1:3] for e in metrics["run"]["events"]] == [["agent 3", "exited"], ["agent 3", "restarted"]]
    assert metrics["safe"]
    assert all_gone(pids)


@pytest.mark.timeout(240)
def test_an_agent_killed_mid_flight_under_supervision_stop_ends_the_run_and_all_land(tmp_path):
    proc = start_run(COPTER_PLANT, tmp_path, "--set", "simulation.duration=60", "--set", 'supervision.agents="stop"',
                     "--quiet")
    _, pids = wait_started(proc)
    recording = tmp_path / "recording.mcap"
    wait_for_phase(recording, 3, "formation")
    os.kill(pids[-2], signal.SIGKILL)
    code, _, err = finish(proc, 200)
    assert code == 1 and "agent 3 exited with status -9; stopping the run (supervision.agents = \"stop\")" in err
    phases = vehicle_phases(recording)
    assert in_order(phases["3"]["phases"], ["formation", "holding", "landing", "landed"]), phases["3"]["events"]
    assert all(phases[v]["final"] == "landed" for v in ("1", "2", "3", "4"))
    metrics = json.loads((tmp_path / "metrics.json").read_text())  # written for the partial run too
    assert not metrics["run"]["completed"] and metrics["run"]["ended"] == "agent 3 exited with status -9"
    assert all_gone(pids)
