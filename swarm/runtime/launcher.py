"""``swarm run``: router, vehicles, gateway and one process per agent, started, watched and stopped.

The vehicles are the bundled plant (``swarm plant``), SITL instances (:mod:`swarm.runtime.sitl`) or
the user's own (``vehicles.backend = "mavlink"``). Every child runs ``python -m swarm.cli ...`` (a
SITL its firmware) with its output in ``DIR/logs/<name>.log``, dies with the launcher
(PR_SET_PDEATHSIG) and is stopped with SIGTERM (SIGKILL after a grace period) at the end of the run
and on Ctrl-C. A child that dies is named; an agent in a wall-clock run is restarted as the
scenario's ``[supervision]`` says (:mod:`swarm.supervision_spec`), any other death ends the run.
Every exit and restart, and how the run ended, go into the recording (:meth:`Recorder.note`), and
the report is written for a run that did not complete too (``metrics.json``: ``run``). The swarm's
own processes stop first (a gateway that flies vehicles lands them before it exits, and is given the
time to), then what they ran on: the vehicles and the router. Live progress comes from the
launcher's own Zenoh session, which also records every message.
"""

from __future__ import annotations

import json
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from swarm.assembly import assemble
from swarm.fault_spec import PROCESS_KINDS, describe
from swarm.progress import Progress
from swarm.recording import COUNTERS_KINDS, DEFAULT_CAP_BYTES, RECORDED_KINDS, Recorder, RecordingError
from swarm.runtime.agent import lockstep_problems
from swarm.runtime.children import GRACE_S, Child, Launch
from swarm.runtime.fault_plan import FaultPlan
from swarm.runtime.live_faults import LiveFaults
from swarm.runtime.report import write_counters, write_report, write_run_scenario
from swarm.runtime.secure import agent_user, write_secure_files
from swarm.runtime import topology
from swarm.runtime.overload import overload_warning, plant_lag_warning
from swarm.runtime.ports import free_ports
from swarm.runtime.session import open_session, session_config
from swarm.runtime.sitl import SitlError, sitl_instances
from swarm.scenario import Scenario
from swarm.supervision_spec import SupervisionSpec
from swarm.view.live import LiveView
from swarm.wire import (Rejected, TelemetryMsg, alarm_key, decode_denial, decode_status, decode_telemetry, status_key,
                        telemetry_key)

STALL_S = 60.0
STARTUP_S = 200.0


def _wait_for_line(log: Path, text: str, proc: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    raise RuntimeError(f"{log.stem} did not start: {log.read_text(errors='replace')[-500:]}")


def _phases(rec: Recorder, ids: tuple[int, ...], swarm: str) -> str:
    """``: vehicles 1 takeoff, 2 arming, ...`` from the flown vehicles' latest status (empty without any)."""
    phases = []
    for i in ids:
        payload = rec.latest.get(status_key(swarm, i))
        try:
            phases.append(f"{i} {decode_status(payload, i).phase}" if payload is not None else f"{i} -")
        except Rejected:
            continue
    return ": vehicles " + ", ".join(phases) if any(not p.endswith(" -") for p in phases) else ""


def _latest_telemetry(rec: Recorder, scenario: Scenario, ids: tuple[int, ...], swarm: str) -> dict[int, TelemetryMsg]:
    """Each vehicle's newest telemetry the recorder has seen (none for a vehicle not heard from)."""
    xs, known = {}, set(ids)
    for i in ids:
        payload = rec.latest.get(telemetry_key(swarm, i))
        if payload is None:
            continue
        try:
            xs[i] = decode_telemetry(payload, i, scenario.n, known)
        except Rejected:
            continue
    return xs


def _progress(rec: Recorder, scenario: Scenario, asm, swarm: str, last_counts: dict, lowest_h: list[float],
              elapsed: float) -> str:
    """One progress line; ``last_counts`` (message counts at the previous line) and ``lowest_h`` (one
    value: the lowest h of the lines so far) are updated."""
    xs = _latest_telemetry(rec, scenario, asm.ids, swarm)
    if not xs:
        return "  waiting for telemetry" + _phases(rec, asm.ids, swarm)
    t = max(m.t for m in xs.values())
    err = max(float(np.linalg.norm(m.x - asm.targets[asm.ids.index(i)])) for i, m in xs.items())
    rates = {k: (rec.counts[k] - last_counts.get(k, 0)) / max(elapsed, 1e-9) for k in ("state", "cmd", "telemetry")}
    last_counts.update(rec.counts)
    clearance = ""
    if len(asm.barriers):  # the vehicle nearest an obstacle now, and the lowest h of these once-a-second samples
        # (the plant's minimum over every step is in the run's report)
        h_now = {i: float(asm.barriers.value(m.x).min()) for i, m in xs.items()}
        nearest = min(h_now, key=h_now.__getitem__)
        lowest_h[0] = min(lowest_h[0], h_now[nearest])
        clearance = f"  min h {h_now[nearest]:.3f} (vehicle {nearest}), lowest sampled {lowest_h[0]:.3f}"
    return (f"  t {t:7.2f} s  formation error {err:8.4f} m{clearance}  messages/s: state {rates['state']:.0f} "
            f"cmd {rates['cmd']:.0f} telemetry {rates['telemetry']:.0f}")


def _start_vehicles(launch: Launch, scenario: Scenario, common: list[str], clock: str) -> list[str]:
    """Start what the vehicles run on (bundled plant, SITL instances, or nothing for the user's own);
    the gateway's arguments that reach them. Raises SitlError."""
    v, count = scenario.vehicles, len(scenario.agents)
    if v.backend == "plant":
        ports = [str(p) for p in free_ports(socket.SOCK_DGRAM, count)]
        plant = ["plant", *common, "--ports", ",".join(ports), "--clock", clock, "--out", str(launch.run_dir)]
        if not v.flown:  # the paper's plant ends the flight itself
            launch.start("plant", plant, must_finish=True, base=True)
            return ["--ports", ",".join(ports)]
        launch.start("plant", plant, must_finish=False, base=True)
        return ["--links", ",".join(f"udpout:127.0.0.1:{p}" for p in ports)]
    if v.backend == "mavlink":
        return []
    instances = sitl_instances(scenario, launch.run_dir)
    for sitl in instances:
        launch.start_program(sitl.name, sitl.argv, must_finish=False, base=True, cwd=sitl.cwd, env=sitl.env)
    return ["--links", ",".join(sitl.link for sitl in instances)]


def run_swarm(scenario: Scenario, scenario_path: Path, overrides: list[str], run_dir: Path, clock: str | None,
              quiet: bool = False, every_second: Callable[[dict[str, int]], None] | None = None,
              record: bool = True, session_mode: str = "auto", secure: bool = False,
              recording_cap: int = DEFAULT_CAP_BYTES, foxglove: int | None = None) -> int:
    """One networked run; returns the exit status (0 = completed, 2 = the scenario cannot run so).

    ``clock`` is ``lockstep`` or ``wallclock``; None takes lockstep for the paper's bare plant and
    wall clock for vehicles flown through an autopilot (which fly in real time only).

    ``every_second``, if given, is called about once a second with {child name: pid} (benchmarks
    sample CPU and memory with it). ``record=False`` records only the agents' final counters, so
    that the launcher does not compete with the swarm for CPU; metrics.json then holds the counters (a
    scenario with faults needs the recording: they act at the flight time of its telemetry).
    ``session_mode`` is the Zenoh mode of the gateway and the agents: ``peer`` (direct links between
    peers, lowest latency), ``client`` (one link each, through the router: less work per process) or
    ``auto`` (:func:`swarm.runtime.topology.session_mode`). ``secure`` authenticates every process
    with its own password and lets each do only what its role needs (:mod:`swarm.runtime.secure`;
    clients of the router, which enforces it and raises an alarm for each denial). ``recording_cap``
    bounds the recording (bytes; :mod:`swarm.recording`: the oldest segments go). ``foxglove``: serve the
    view live on this loopback port too (:mod:`swarm.view.live`; 0: any free port). A completed run whose agents missed more
    than 1 % of their ticks gets a warning on stderr, quiet or not (:mod:`swarm.runtime.overload`).
    """
    asm = assemble(scenario)
    flown = scenario.vehicles.flown
    clock = clock or ("wallclock" if flown else "lockstep")
    if flown and clock == "lockstep":
        print(f"swarm run: --clock lockstep: vehicles flown through an autopilot (vehicles.backend = "
              f"{scenario.vehicles.backend!r}, autopilot {scenario.vehicles.default_autopilot()!r}) fly in real time; "
              f"use --clock wallclock", file=sys.stderr)
        return 2
    problems = lockstep_problems(scenario) if clock == "lockstep" else []
    if secure and scenario.network.routers > 1:
        problems.append("--secure with network.routers = 2: a secured router does not yet authenticate to another")
    if secure and session_mode == "peer":
        problems.append("--secure --mode peer: access control is enforced by the router, which peers bypass; "
                        "a secured swarm's processes are clients of the router")
    session_mode = "client" if secure else topology.session_mode(session_mode, len(asm.ids))
    if not record and scenario.faults:
        problems.append("faults: they act at the flight time of the recorded telemetry, which record=False leaves out")
    if problems:
        print("swarm run: " + "\n  ".join([f"cannot run so ({clock}):", *problems]), file=sys.stderr)
        return 2
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "logs").mkdir(exist_ok=True)
    state_dir = run_dir / "state"  # the agents' persisted states: this run's only
    shutil.rmtree(state_dir, ignore_errors=True)
    state_dir.mkdir()
    write_run_scenario(run_dir, scenario)
    swarm = scenario.name.replace("/", "_")
    routers = [f"tcp/127.0.0.1:{port}" for port in free_ports(socket.SOCK_STREAM, scenario.network.routers)]
    router = routers[0]
    common = ["--scenario", str(scenario_path), *sum((["--set", o] for o in overrides), [])]
    files = write_secure_files(run_dir / "secure", swarm, asm.graph, router) if secure else None

    def zenoh_args(user: str) -> list[str]:
        """The session flags of ``user``'s process (its credentials, in a secured swarm)."""
        own = [] if files is None else ["--config", str(files.of(user))]
        return [*(arg for r in routers for arg in ("--connect", r)), "--swarm", swarm, "--mode", session_mode, *own]

    launch = Launch(run_dir)
    interrupted = False

    def on_sigint(*_):
        nonlocal interrupted
        interrupted = True

    previous = signal.signal(signal.SIGINT, on_sigint)
    signal.signal(signal.SIGTERM, on_sigint)
    status, ended = 1, "the launcher failed"
    try:
        guarded = [] if files is None else ["--config", str(files.router), "--alarms", swarm]
        for k, endpoint in enumerate(routers):  # the second joins the first: one network, either one enough
            joins = [] if k == 0 else ["--connect", router]
            r = launch.start("router" if k == 0 else f"router {k + 1}",
                             ["router", "--listen", endpoint, *joins, *guarded], must_finish=False)
            r.ready_line = "router listening"
            _wait_for_line(r.log, r.ready_line, r.proc, 20.0)
            r.ready = 1
        if len(routers) > 1:
            print(f"routers {', '.join(routers)}: every process connects to both", file=sys.stderr, flush=True)
        own = session_config("peer", routers) if files is None else \
            session_config("client", routers, config_file=files.of("launcher"))
        with open_session(own) as session:
            viewer = None if foxglove is None else LiveView(foxglove)
            if viewer is not None:
                print(f"foxglove: ws://127.0.0.1:{viewer.port} (layout deploy/foxglove/swarm_layout.json)",
                      file=sys.stderr, flush=True)
            rec = Recorder(session, swarm, run_dir / "recording.mcap", RECORDED_KINDS if record else COUNTERS_KINDS,
                           recording_cap, asm, viewer)
            live = LiveFaults(session, swarm, scenario) if clock == "wallclock" and record else None
            bar = Progress()
            alarms = session.declare_subscriber(alarm_key(swarm), lambda sample: _print_alarm(bytes(sample.payload), bar))
            try:
                vehicles = _start_vehicles(launch, scenario, common, clock)
                launch.start("gateway", ["gateway", *common, *zenoh_args("gateway"), *vehicles, "--clock", clock], must_finish=flown,
                             grace=scenario.vehicles.landing_timeout + GRACE_S if flown else GRACE_S)
                persisted = ["--state-dir", str(state_dir)] if clock == "wallclock" else []
                for i in asm.ids:
                    launch.start(f"agent {i}", ["agent", *common, *zenoh_args(agent_user(i)), "--id", str(i), "--clock", clock,
                                                *persisted], True)
                secured = "" if files is None else f"secured ({files.folder}), "
                print(f"running {scenario.name} (swarm {swarm}): {len(asm.ids)} agents, {clock}, {secured}Zenoh "
                      f"{session_mode}s of router {router}, pids {launch.pids()}", file=sys.stderr, flush=True)
                status, ended = _watch(launch, rec, scenario, asm, swarm, clock, quiet, lambda: interrupted,
                                       every_second, live, bar)
            except SitlError as err:
                print(f"swarm run: {err}", file=sys.stderr, flush=True)
                status, ended = 2, str(err)
            finally:
                bar.end()
                alarms.undeclare()
                if live is not None:
                    live.close()
                launch.stop_all()
                time.sleep(0.2)
                rec.note("run", "completed" if status == 0 else "ended", ended)
                rec.close()
                if viewer is not None:
                    viewer.close()
    finally:
        launch.stop_all()
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if status == 2:
        return status
    try:
        metrics = write_report(run_dir) if record else write_counters(run_dir)
    except RecordingError as err:  # nothing flew: no report to make
        print(f"swarm run: no report: {err}", file=sys.stderr, flush=True)
        return status
    if record and not quiet:
        keys = ("safe", "min_h", "final_formation_error", "settled_formation_error", "min_interagent_distance",
                "qp_infeasible", "missed_ticks")
        print(json.dumps({k: metrics[k] for k in keys}, indent=2))
        print(f"wrote {run_dir}/metrics.json, recording.mcap, plots; logs in {run_dir}/logs")
    if status != 0:
        print(f"swarm run: the run did not complete ({ended}): metrics.json covers it up to there", file=sys.stderr,
              flush=True)
        return status
    faulted = any(e[1] == "fault" for e in metrics["run"]["events"])
    if not faulted:  # no fault cut the telemetry off: a gap in it is the host's, as missed ticks are
        metrics = {**metrics, "missed_ticks": {i: n + metrics["gap_ticks"][i] for i, n in metrics["missed_ticks"].items()}}
    for warning in (overload_warning(metrics, len(asm.ids), 1.0 / scenario.control_period),
                    plant_lag_warning(metrics["plant_report_lateness_ms"], scenario.control_period * 1e3)):
        if warning is not None:
            print(warning, file=sys.stderr, flush=True)
    return status


def _refusal(child: Child, supervision: SupervisionSpec, clock: str, flown: bool) -> str | None:
    """Why ``child``, which died, is not restarted; None when it is."""
    role = {"agent": "agents", "router": "router"}.get(child.name.split()[0], child.name)
    if role not in ("agents", "gateway", "router"):
        return "the vehicles' own processes are not restarted: they hold the flight's state"
    if clock == "lockstep":
        return "every lockstep tick waits for every process"
    if role == "gateway" and flown:
        return "a gateway that flies vehicles through their autopilots would fly their take-off again"
    if getattr(supervision, role) == "stop":
        return f"supervision.{role} = \"stop\""
    if child.restarts - child.planned >= supervision.max_restarts:
        return f"it was restarted {child.restarts - child.planned} times after dying, supervision.max_restarts"
    return None


def _print_alarm(payload: bytes, bar: Progress) -> None:
    """Show one of the router's access-control alarms (the recording has it too)."""
    try:
        alarm = decode_denial(payload)
    except Rejected:
        return
    bar.say(f"ALARM: access control denied {alarm.user} {alarm.action} on {alarm.key} ({alarm.count} so far)")


def _noting(rec: Recorder, bar: Progress):
    """:meth:`Recorder.note` that also prints the event."""
    def note(process: str, event: str, detail: str) -> None:
        rec.note(process, event, detail)
        bar.say(f"{process}: {event} ({detail})")
    return note


def _watch(launch: Launch, rec: Recorder, scenario: Scenario, asm, swarm: str, clock: str, quiet: bool, interrupted,
           every_second: Callable[[dict[str, int]], None] | None, live: LiveFaults | None,
           bar: Progress) -> tuple[int, str]:
    """Watch the run until it ends: its status (0 completed, 1 failed, 130 interrupted) and why it
    ended. A dead process is restarted as ``scenario.supervision`` says (:func:`_refusal`); the
    scenario's faults and those ``swarm fault`` asks for (``live``) are carried out at their flight time."""
    last_counts: dict = {}
    lowest_h = [np.inf]
    last_print = time.monotonic()
    last_change, last_total = time.monotonic(), 0
    supervision = scenario.supervision
    plan = FaultPlan(list(scenario.faults) if clock == "wallclock" else [])
    while True:
        time.sleep(0.05)
        now = time.monotonic()
        if interrupted():
            bar.say("interrupted: stopping every process")
            return 130, "interrupted"
        asked = live.take() if live is not None else []
        if plan.pending() or asked:
            tels = _latest_telemetry(rec, scenario, asm.ids, swarm)
            flight_t = max((m.t for m in tels.values()), default=None)
            for fault in asked:
                fault = fault.model_copy(update={"start": flight_t or 0.0})
                if fault.kind in PROCESS_KINDS:
                    plan.add(fault)
                else:  # the agents and the gateway carry it out
                    assert live is not None
                    live.publish(fault)
                    _noting(rec, bar)("fault", fault.kind, f"{describe(fault)} at flight time {fault.start:.2f} s (swarm fault)")
            plan.apply(flight_t, now, launch.named(), _noting(rec, bar))
        for child in launch.due(now):
            launch.restart(child)
            rec.note(child.name, "restarted", f"restart {child.restarts}" + (
                f" ({child.planned} of them by faults)" if child.planned else f" of {supervision.max_restarts}"))
            bar.say(f"{child.name} restarted (pid {child.proc.pid})")
        for child in launch.newly_ready():
            _noting(rec, bar)(child.name, "ready", child.ready_line or "")
        bad = launch.failed()
        if bad is not None:
            ended = f"{bad.name} exited with status {bad.proc.returncode}"
            rec.note(bad.name, "exited", f"status {bad.proc.returncode}")
            refusal = _refusal(bad, supervision, clock, scenario.vehicles.flown)
            if refusal is None:
                delay = supervision.restart_backoff * 2 ** bad.restarts
                bad.restart_at = now + delay
                bar.say(f"{ended}; restarting it in {delay:g} s")
                continue
            tail = bad.log.read_text(errors="replace")[-800:]
            bar.say(f"{ended}; stopping the run ({refusal})\n{tail}")
            return 1, ended
        if launch.finished():
            return 0, "completed"
        total = sum(rec.counts.values())
        if total != last_total:
            last_change, last_total = now, total
        elif now - last_change > (STARTUP_S if total == 0 else STALL_S):
            bar.say(f"no message for {now - last_change:.0f} s: stopping the run")
            return 1, f"no message for {now - last_change:.0f} s"
        if now - last_print >= 1.0:
            if every_second is not None:
                every_second({c.name: c.proc.pid for c in launch.children})
            if not quiet:
                bar.show(_progress(rec, scenario, asm, swarm, last_counts, lowest_h, now - last_print))
            last_print = now
