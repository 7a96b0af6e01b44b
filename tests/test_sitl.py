"""Real autopilots: the swarm flown end to end on ArduCopter SITL and PX4 SITL (SIH) instances that
``swarm run`` starts, flies, lands and stops itself.

The binaries come from ``ARDUCOPTER`` / ``PX4_SITL`` or, when present, from ``../shared/`` beside the
project; without them these tests are skipped with a reason that says how to get one.
"""

import json
import os
import re
import signal
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from swarm.recording import read_recording
from swarm.runtime.report import vehicle_phases
from swarm.runtime.sitl import ARDUCOPTER_ENV, HOW_TO_GET, PX4_ENV
from swarm.wire import agent_of_key, decode_telemetry, vehicle_of_key

from conftest import ROOT, SCENARIOS, all_gone, finish, start_run, wait_for_phase, wait_started
from test_flown_plant import assert_flew_and_landed, in_order

SHARED = ROOT.parent / "shared"
FOUND_AT = {ARDUCOPTER_ENV: SHARED / "sitl" / "arducopter", PX4_ENV: SHARED / "px4"}
FORMATION_TIME = ("--set", "simulation.duration=60")  # s of formation flight: ~45 s to within 0.5 m on ArduCopter
LANDED_AT = re.compile(r"at north (-?[\d.]+) m, east (-?[\d.]+) m of the swarm frame \(GLOBAL_POSITION_INT\)")


def sitl(variable: str) -> str:
    """The SITL of ``variable`` (its environment value, else ../shared/); without one the test is
    skipped, or fails where SWARM_REQUIRE_SITL=1 (CI must fly the real autopilots)."""
    given = os.environ.get(variable) or (str(FOUND_AT[variable]) if FOUND_AT[variable].exists() else None)
    if given is None:
        if os.environ.get("SWARM_REQUIRE_SITL") == "1":
            pytest.fail(f"SWARM_REQUIRE_SITL=1 but no {variable}: {HOW_TO_GET[variable]}")
        pytest.skip(f"no {variable}: {HOW_TO_GET[variable]}")
    return given


def fly(scenario: Path, out: Path, variable: str, *extra: str, timeout: float = 420) -> dict:
    """``swarm run`` a SITL scenario to its end; its metrics, with every process gone."""
    env = {**os.environ, variable: sitl(variable)}
    proc = start_run(scenario, out, "--quiet", *extra, env=env)
    _, pids = wait_started(proc)
    code, _, err = finish(proc, timeout)
    assert code == 0, err[-3000:]
    assert all_gone(pids, timeout=20.0)
    assert not any(_alive_below(out / "sitl"))
    return json.loads((out / "metrics.json").read_text())


def _alive_below(folder: Path) -> list[int]:
    """PIDs of processes whose working directory lies under ``folder`` (SITL instances left behind)."""
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if Path(os.readlink(proc / "cwd")).is_relative_to(folder):
                    found.append(int(proc.name))
            except OSError:
                continue
    return found


def assert_safe_formation(metrics: dict, final_error: float = 0.5) -> None:
    assert metrics["safe"] and metrics["min_h"] > 0.0  # from the vehicles' own reports, every tick of the flight
    assert metrics["min_interagent_distance"] >= 2.0  # the scenario's safety radius
    assert metrics["settled_formation_error"] < 0.5  # each vehicle's mean position over the last 5 s
    assert metrics["final_formation_error"] < final_error  # the last tick's reports


@pytest.mark.timeout(480)
def test_copter_4_flies_on_four_arducopter_sitl_instances(tmp_path):
    metrics = fly(SCENARIOS / "sitl" / "copter_4.toml", tmp_path, ARDUCOPTER_ENV, *FORMATION_TIME)
    assert_safe_formation(metrics)
    assert_flew_and_landed(metrics)


PX4_SIH_REPORT_JITTER = 1.0  # m: the bound on a single tick's formation error on PX4 SIH, see the test


@pytest.mark.timeout(480)
def test_px4_4_flies_on_four_px4_sitl_instances(tmp_path):
    """Connect -> OFFBOARD -> armed -> airborne -> formation -> landed -> disarmed, safe, nothing left.

    PX4 flies velocity setpoints on its velocity estimate, which in SIH is off the truth by up to
    0.5 m/s for seconds; px4_4 anchors them in position (``gateway.position_anchor``). Held in
    formation, each vehicle's reported position then jitters around its target by 0.05-0.3 m (standard
    deviation per axis, at about 1 Hz) with a mean within 0.04 m of it over the last 20 s: the settled
    error (5 s means) was 0.10-0.19 m in four runs, while the last tick alone, the largest of four
    such jitters, was 0.11-0.75 m over thirteen. This test holds the settled error to 0.5 m like ArduCopter's, and
    the last tick to ``PX4_SIH_REPORT_JITTER``.
    """
    metrics = fly(SCENARIOS / "sitl" / "px4_4.toml", tmp_path, PX4_ENV)  # its 80 s: ~45 s to reach the formation
    assert_safe_formation(metrics, final_error=PX4_SIH_REPORT_JITTER)
    assert_flew_and_landed(metrics)


@pytest.mark.timeout(300)
def test_vehicles_with_homes_20_m_apart_meet_targets_4_m_apart_in_the_swarm_frame(tmp_path):
    metrics = fly(SCENARIOS / "sitl" / "frames_2.toml", tmp_path, ARDUCOPTER_ENV)
    targets = {"1": (0.0, -2.0), "2": (0.0, 2.0)}
    for vid, target in targets.items():
        landed = LANDED_AT.search(metrics["vehicles"][vid]["detail"])
        assert landed, metrics["vehicles"][vid]
        where = np.array([float(landed.group(1)), float(landed.group(2))])
        assert np.linalg.norm(where - np.array(target)) < 0.5, (vid, where)


FREEZE_S = 12.0  # s the agent is stopped for
PX4_VELOCITY_LOOP = "vehicles.params={ MPC_XY_VEL_P_ACC = 3.0, MPC_XY_VEL_I_ACC = 1.5 }"  # px4_4.toml's


def _age_limit_chain(tmp_path: Path, variable: str, *extra: str) -> float:
    """Fly straight_2, freeze agent 1 (SIGSTOP) mid-leg; the time from its last command to the first
    report of its vehicle below 0.1 m/s (s, by the recorder's clock)."""
    env = {**os.environ, variable: sitl(variable)}
    proc = start_run(SCENARIOS / "sitl" / "straight_2.toml", tmp_path, "--quiet", *extra, env=env)
    _, pids = wait_started(proc)
    recording = tmp_path / "recording.mcap"
    wait_for_phase(recording, 1, "formation")
    time.sleep(8.0)  # up to speed
    agent_1 = pids[-2]  # router, two SITL, gateway, then the agents in id order
    os.kill(agent_1, signal.SIGSTOP)
    time.sleep(FREEZE_S)
    os.kill(agent_1, signal.SIGCONT)
    code, _, err = finish(proc, 300)
    assert code == 0, err[-3000:]
    assert all_gone(pids, timeout=20.0)
    commands, reports = [], []
    for t, key, payload in read_recording(recording):
        if agent_of_key(key, "cmd") == 1:
            commands.append(t)
        elif vehicle_of_key(key, "telemetry") == 1:
            reports.append((t, float(np.linalg.norm(decode_telemetry(payload, 1, 2, {1, 2}).v))))
    gap = int(np.argmax(np.diff(commands)))  # the freeze: the longest silence between two commands
    last = commands[gap]
    speed_at_stop = max(v for t, v in reports if last - 0.5 <= t <= last)
    assert speed_at_stop > 1.0  # it was flying the leg
    stopped = next(t for t, v in reports if t > last and v < 0.1)
    return stopped - last


@pytest.mark.timeout(420)
@pytest.mark.parametrize("variable,extra", [
    (ARDUCOPTER_ENV, ()),
    (PX4_ENV, ("--set", 'vehicles.backend="px4-sitl"', "--set", PX4_VELOCITY_LOOP))], ids=["ardupilot", "px4"])
def test_the_age_limit_holds_a_vehicle_whose_agent_stops_commanding(tmp_path, variable, extra):
    chain = _age_limit_chain(tmp_path, variable, *extra)
    print(f"\nage-limit chain ({variable}): last command -> reported speed < 0.1 m/s in {chain * 1e3:.0f} ms")
    assert 0.5 < chain < FREEZE_S  # the age limit (0.5 s) first, then the vehicle's own braking


@pytest.mark.timeout(420)
def test_a_sitl_vehicle_that_stops_answering_is_reported_lost_then_heard_again_and_lands(tmp_path):
    """The ArduCopter SITL process of vehicle 1 is frozen (SIGSTOP) mid-leg for 5 s: its link goes
    silent. It is reported lost, heard again once it runs on, and the flight ends with both landed."""
    env = {**os.environ, ARDUCOPTER_ENV: sitl(ARDUCOPTER_ENV)}
    proc = start_run(SCENARIOS / "sitl" / "straight_2.toml", tmp_path, "--quiet", env=env)
    _, pids = wait_started(proc)
    recording = tmp_path / "recording.mcap"
    wait_for_phase(recording, 1, "formation")
    time.sleep(4.0)
    sitl_1 = pids[1]  # router, then the SITL instances in id order
    os.kill(sitl_1, signal.SIGSTOP)
    time.sleep(5.0)
    os.kill(sitl_1, signal.SIGCONT)
    code, _, err = finish(proc, 300)
    assert code == 0, err[-3000:]
    assert all_gone(pids, timeout=20.0)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    one = metrics["vehicles"]["1"]
    lost = [e for e in one["events"] if e[1] == "lost"]
    assert lost and "no HEARTBEAT for 3 s" in lost[0][2], one["events"]
    after = one["events"][one["events"].index(lost[0]) + 1]
    assert after[2] == "heard again" and after[1] in ("formation", "holding"), one["events"]
    assert_flew_and_landed(metrics, ids=(1, 2))
    assert metrics["safe"]


@pytest.mark.timeout(240)
def test_arducopter_sitl_refusing_to_arm_is_an_error_with_its_reason_and_nothing_flies(tmp_path):
    """ArduCopter with its arming checks on and an arming voltage above its battery's refuses to arm:
    the run fails naming the vehicle, the command, the MAV_RESULT and ArduCopter's own reason, no
    vehicle takes off and no process is left."""
    env = {**os.environ, ARDUCOPTER_ENV: sitl(ARDUCOPTER_ENV)}
    proc = start_run(SCENARIOS / "sitl" / "straight_2.toml", tmp_path, "--quiet", "--set", "vehicles.params.ARMING_CHECK=1",
                     "--set", "vehicles.params.BATT_ARM_VOLT=30", env=env)
    _, pids = wait_started(proc)
    code, _, _ = finish(proc, 200)
    assert code == 1
    assert all_gone(pids, timeout=20.0) and not _alive_below(tmp_path / "sitl")
    gateway = (tmp_path / "logs" / "gateway.log").read_text()
    refused = re.findall(r"vehicle (\d): arming refused: MAV_CMD_COMPONENT_ARM_DISARM answered (MAV_RESULT_\w+) 3 times; "
                         r"the autopilot said: ([^\n]*)", gateway)
    assert refused, gateway[-3000:]
    assert all("Battery 1 below minimum arming voltage" in said for _, _, said in refused)
    phases = vehicle_phases(tmp_path / "recording.mcap")
    assert all("takeoff" not in phases[v]["phases"] and phases[v]["final"] in ("failed", "landed") for v in ("1", "2"))


def _free_arducopter_instance() -> int:
    """An ArduCopter SITL instance number I whose MAVLink port, 5760 + 10 I, is free on loopback."""
    for instance in range(30, 60):
        with socket.socket() as probe:
            try:
                probe.bind(("127.0.0.1", 5760 + 10 * instance))
                return instance
            except OSError:
                continue
    pytest.fail("no free ArduCopter SITL instance among 30-59")


@pytest.mark.timeout(240)
def test_an_arducopter_sitl_with_another_system_id_is_an_error_naming_both_ids(tmp_path):
    """Vehicle 2's link leads to an ArduCopter SITL started with system id 9: the run fails naming the
    link and both ids, vehicle 1 does not fly, and the launcher leaves no process of its own."""
    binary = Path(sitl(ARDUCOPTER_ENV))
    links = []
    sitls = []
    try:
        for vid, sysid in ((1, 1), (2, 9)):
            instance = _free_arducopter_instance()
            cwd = tmp_path / "by_hand" / f"vehicle_{vid}"
            cwd.mkdir(parents=True)
            (cwd / "swarm.parm").write_text("AHRS_EKF_TYPE 10\nARMING_CHECK 0\n")
            sitls.append(subprocess.Popen(
                [str(binary), "--model", "+", "--speedup", "1", "--defaults",
                 f"{binary.parent / 'copter.parm'},{cwd / 'swarm.parm'}", f"-I{instance}", "--sysid", str(sysid),
                 "--home", f"-35.36326,{149.16523 + 0.0001 * vid:.5f},584,0"],
                cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            links.append(f"tcp:127.0.0.1:{5760 + 10 * instance}")
            time.sleep(1.0)  # its port bound before the next instance looks for one
        sets = ["vehicles.backend=\"mavlink\"", "vehicles.autopilot=\"ardupilot\"",
                *(f"agents.{k}.vehicle.link=\"{link}\"" for k, link in enumerate(links))]
        proc = start_run(SCENARIOS / "sitl" / "straight_2.toml", tmp_path / "run", "--quiet",
                         *(item for s in sets for item in ("--set", s)))
        _, pids = wait_started(proc)
        code, _, _ = finish(proc, 200)
        assert code == 1
        assert all_gone(pids, timeout=20.0)
    finally:
        for sitl_process in sitls:
            sitl_process.terminate()
            sitl_process.wait(10)
    gateway = (tmp_path / "run" / "logs" / "gateway.log").read_text()
    assert f"vehicle 2 on {links[1]}" in gateway
    assert "the autopilot's HEARTBEAT has system id 9, the scenario expects 2" in gateway
    phases = vehicle_phases(tmp_path / "run" / "recording.mcap")
    assert phases["2"]["final"] == "failed" and "takeoff" not in phases["1"]["phases"]


@pytest.mark.timeout(300)
def test_an_agent_killed_mid_flight_holds_its_arducopter_until_it_is_restarted(tmp_path):
    """Agent 2 is killed (SIGKILL) mid-leg at 5 m/s: its liveliness token goes and the gateway holds its
    vehicle; the launcher restarts the agent, which flies the vehicle on; both land and disarm at the
    end, no process left."""
    env = {**os.environ, ARDUCOPTER_ENV: sitl(ARDUCOPTER_ENV)}
    proc = start_run(SCENARIOS / "sitl" / "straight_2.toml", tmp_path, "--quiet", env=env)
    _, pids = wait_started(proc)
    recording = tmp_path / "recording.mcap"
    wait_for_phase(recording, 2, "formation")
    time.sleep(5.0)  # mid-leg, at speed
    os.kill(pids[-1], signal.SIGKILL)  # router, two SITL, gateway, then the agents in id order
    code, _, err = finish(proc, 200)
    assert code == 0, err[-3000:]
    assert "agent 2 exited with status -9; restarting it" in err
    assert all_gone(pids, timeout=20.0) and not _alive_below(tmp_path / "sitl")
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    two = metrics["vehicles"]["2"]
    assert in_order(two["phases"], ["formation", "holding", "formation", "landing", "landed"]), two["events"]
    assert any(e[1] == "holding" and "its agent is gone" in e[2] for e in two["events"]), two["events"]
    assert metrics["run"]["restarts"] == {"agent 2": 1}
    assert_flew_and_landed(metrics, ids=(1, 2))
    assert metrics["safe"]
