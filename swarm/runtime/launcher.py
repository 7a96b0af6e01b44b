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

import ctypes
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import zenoh

from swarm.assembly import assemble
from swarm.recording import COUNTERS_KINDS, RECORDED_KINDS, Recorder, RecordingError
from swarm.runtime.agent import lockstep_problems
from swarm.runtime.report import write_counters, write_report
from swarm.runtime import topology
from swarm.runtime.overload import overload_warning, plant_lag_warning
from swarm.runtime.ports import free_port, free_ports
from swarm.runtime.session import session_config
from swarm.runtime.sitl import SitlError, sitl_instances
from swarm.scenario import Scenario
from swarm.supervision_spec import SupervisionSpec
from swarm.wire import Rejected, decode_status, decode_telemetry, status_key, telemetry_key

GRACE_S = 5.0
STALL_S = 60.0
STARTUP_S = 200.0
PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


@dataclass
class Child:
    """A started process: ``must_finish`` (the run is over when all such have exited 0), ``base``
    (what the swarm runs on: stopped after the rest), ``grace`` (s between SIGTERM and SIGKILL) and
    how to start it again; ``restart_at`` (monotonic s) is set while it waits to be restarted."""

    name: str
    proc: subprocess.Popen
    log: Path
    must_finish: bool
    base: bool = False
    grace: float = GRACE_S
    argv: list[str] = field(default_factory=list)
    cwd: Path | None = None
    env: dict[str, str] | None = None
    restarts: int = 0
    restart_at: float | None = None


@dataclass
class Launch:
    """The children of one run and how to stop them."""

    run_dir: Path
    children: list[Child] = field(default_factory=list)

    def start(self, name: str, argv: list[str], must_finish: bool, base: bool = False, grace: float = GRACE_S) -> Child:
        """Start ``swarm <argv>``."""
        return self.start_program(name, [sys.executable, "-m", "swarm.cli", *argv], must_finish, base, grace)

    def start_program(self, name: str, argv: list[str], must_finish: bool, base: bool = False, grace: float = GRACE_S,
                      cwd: Path | None = None, env: dict[str, str] | None = None) -> Child:
        """Start any program, logging to ``logs/<name>.log``."""
        log = self.run_dir / "logs" / f"{name.replace(' ', '_')}.log"
        child = Child(name, _spawn(argv, log, "wb", cwd, env), log, must_finish, base, grace, argv, cwd, env)
        self.children.append(child)
        return child

    def restart(self, child: Child) -> None:
        """Start ``child`` again with the same command, its output appended to its log."""
        child.proc = _spawn(child.argv, child.log, "ab", child.cwd, child.env)
        child.restarts += 1
        child.restart_at = None

    def failed(self) -> Child | None:
        """A child that exited non-zero, or a long-lived one that exited at all (not one waiting to be
        restarted)."""
        for c in self.children:
            code = c.proc.poll()
            if c.restart_at is None and code is not None and (code != 0 or not c.must_finish):
                return c
        return None

    def due(self, now: float) -> list[Child]:
        """The children whose restart time has come."""
        return [c for c in self.children if c.restart_at is not None and c.restart_at <= now]

    def finished(self) -> bool:
        return all(c.proc.poll() == 0 for c in self.children if c.must_finish)

    def stop_all(self) -> None:
        """SIGTERM to the swarm's processes, then - once they are gone - to the ones it ran on."""
        for base in (False, True):
            group = [c for c in reversed(self.children) if c.base == base]
            for c in group:
                if c.proc.poll() is None:
                    c.proc.send_signal(signal.SIGTERM)
            start = time.monotonic()
            for c in group:
                try:
                    c.proc.wait(max(0.1, start + c.grace - time.monotonic()))
                except subprocess.TimeoutExpired:
                    c.proc.kill()
                    c.proc.wait()

    def pids(self) -> list[int]:
        return [c.proc.pid for c in self.children]


def _spawn(argv: list[str], log: Path, mode: str, cwd: Path | None, env: dict[str, str] | None) -> subprocess.Popen:
    with log.open(mode) as out:
        return subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=cwd,
                                env=None if env is None else {**os.environ, **env}, preexec_fn=_die_with_parent)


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


def _progress(rec: Recorder, scenario: Scenario, asm, swarm: str, last_counts: dict, elapsed: float) -> str:
    xs, known = {}, set(asm.ids)
    for i in asm.ids:
        payload = rec.latest.get(telemetry_key(swarm, i))
        if payload is None:
            continue
        try:
            xs[i] = decode_telemetry(payload, i, scenario.n, known)
        except Rejected:
            continue
    if not xs:
        return "  waiting for telemetry" + _phases(rec, asm.ids, swarm)
    t = max(m.t for m in xs.values())
    err = max(float(np.linalg.norm(m.x - asm.targets[asm.ids.index(i)])) for i, m in xs.items())
    hs = " ".join(f"{i}:{float(asm.barriers.value(m.x).min()):.3f}" for i, m in xs.items()) if len(asm.barriers) else "-"
    rates = {k: (rec.counts[k] - last_counts.get(k, 0)) / max(elapsed, 1e-9) for k in ("state", "cmd", "telemetry")}
    last_counts.update(rec.counts)
    return (f"  t = {t:7.2f} s  error {err:8.4f} m  min h {hs}  msgs/s state {rates['state']:.0f} "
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
              record: bool = True, session_mode: str = "auto") -> int:
    """One networked run; returns the exit status (0 = completed, 2 = the scenario cannot run so).

    ``clock`` is ``lockstep`` or ``wallclock``; None takes lockstep for the paper's bare plant and
    wall clock for vehicles flown through an autopilot (which fly in real time only).

    ``every_second``, if given, is called about once a second with {child name: pid} (benchmarks
    sample CPU and memory with it). ``record=False`` records only the agents' final counters, so
    that the launcher does not compete with the swarm for CPU; metrics.json then holds the counters.
    ``session_mode`` is the Zenoh mode of the gateway and the agents: ``peer`` (direct links between
    peers, lowest latency), ``client`` (one link each, through the router: less work per process) or
    ``auto`` (:func:`swarm.runtime.topology.session_mode`). A completed run whose agents missed more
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
    session_mode = topology.session_mode(session_mode, len(asm.ids))
    problems = lockstep_problems(scenario) if clock == "lockstep" else []
    if problems:
        print("swarm run: " + "\n  ".join(["cannot run in lockstep:", *problems]), file=sys.stderr)
        return 2
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "logs").mkdir(exist_ok=True)
    state_dir = run_dir / "state"  # the agents' persisted states: this run's only
    shutil.rmtree(state_dir, ignore_errors=True)
    state_dir.mkdir()
    (run_dir / "scenario.json").write_text(scenario.model_dump_json(indent=1))
    swarm = scenario.name.replace("/", "_")
    router = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    common = ["--scenario", str(scenario_path), *sum((["--set", o] for o in overrides), [])]
    zenoh_args = ["--connect", router, "--swarm", swarm, "--mode", session_mode]
    launch = Launch(run_dir)
    interrupted = False

    def on_sigint(*_):
        nonlocal interrupted
        interrupted = True

    previous = signal.signal(signal.SIGINT, on_sigint)
    signal.signal(signal.SIGTERM, on_sigint)
    status, ended = 1, "the launcher failed"
    try:
        r = launch.start("router", ["router", "--listen", router], must_finish=False)
        _wait_for_line(r.log, "router listening", r.proc, 20.0)
        with zenoh.open(session_config("peer", [router])) as session:
            rec = Recorder(session, swarm, run_dir / "recording.msgpack", RECORDED_KINDS if record else COUNTERS_KINDS)
            try:
                vehicles = _start_vehicles(launch, scenario, common, clock)
                launch.start("gateway", ["gateway", *common, *zenoh_args, *vehicles, "--clock", clock], must_finish=flown,
                             grace=scenario.vehicles.landing_timeout + GRACE_S if flown else GRACE_S)
                persisted = ["--state-dir", str(state_dir)] if clock == "wallclock" else []
                for i in asm.ids:
                    launch.start(f"agent {i}", ["agent", *common, *zenoh_args, "--id", str(i), "--clock", clock,
                                                *persisted], True)
                print(f"running {scenario.name}: {len(asm.ids)} agents, {clock}, Zenoh {session_mode}s of router {router}, "
                      f"pids {launch.pids()}",
                      file=sys.stderr, flush=True)
                status, ended = _watch(launch, rec, scenario, asm, swarm, clock, quiet, lambda: interrupted,
                                       every_second)
            except SitlError as err:
                print(f"swarm run: {err}", file=sys.stderr, flush=True)
                status, ended = 2, str(err)
            finally:
                launch.stop_all()
                time.sleep(0.2)
                rec.note("run", "completed" if status == 0 else "ended", ended)
                rec.close()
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
        print(f"wrote {run_dir}/metrics.json, recording.msgpack, plots; logs in {run_dir}/logs")
    if status != 0:
        print(f"swarm run: the run did not complete ({ended}): metrics.json covers it up to there", file=sys.stderr,
              flush=True)
        return status
    for warning in (overload_warning(metrics, len(asm.ids), 1.0 / scenario.control_period),
                    plant_lag_warning(metrics["plant_report_lateness_ms"], scenario.control_period * 1e3)):
        if warning is not None:
            print(warning, file=sys.stderr, flush=True)
    return status


def _refusal(child: Child, supervision: SupervisionSpec, clock: str) -> str | None:
    """Why ``child``, which died, is not restarted; None when it is."""
    if not child.name.startswith("agent "):
        return "only agents are restarted"
    if clock == "lockstep":
        return "every lockstep tick waits for every agent"
    if supervision.agents == "stop":
        return "supervision.agents = \"stop\""
    if child.restarts >= supervision.max_restarts:
        return f"it was restarted {child.restarts} times, supervision.max_restarts"
    return None


def _watch(launch: Launch, rec: Recorder, scenario: Scenario, asm, swarm: str, clock: str, quiet: bool, interrupted,
           every_second: Callable[[dict[str, int]], None] | None) -> tuple[int, str]:
    """Watch the run until it ends: its status (0 completed, 1 failed, 130 interrupted) and why it
    ended. A dead agent is restarted as ``scenario.supervision`` says (:func:`_refusal`)."""
    last_counts: dict = {}
    last_print = time.monotonic()
    last_change, last_total = time.monotonic(), 0
    supervision = scenario.supervision
    while True:
        time.sleep(0.05)
        now = time.monotonic()
        if interrupted():
            print("interrupted: stopping every process", file=sys.stderr, flush=True)
            return 130, "interrupted"
        for child in launch.due(now):
            launch.restart(child)
            rec.note(child.name, "restarted", f"restart {child.restarts} of {supervision.max_restarts}")
            print(f"{child.name} restarted (pid {child.proc.pid})", file=sys.stderr, flush=True)
        bad = launch.failed()
        if bad is not None:
            ended = f"{bad.name} exited with status {bad.proc.returncode}"
            rec.note(bad.name, "exited", f"status {bad.proc.returncode}")
            refusal = _refusal(bad, supervision, clock)
            if refusal is None:
                delay = supervision.restart_backoff * 2 ** bad.restarts
                bad.restart_at = now + delay
                print(f"{ended}; restarting it in {delay:g} s", file=sys.stderr, flush=True)
                continue
            tail = bad.log.read_text(errors="replace")[-800:]
            print(f"{ended}; stopping the run ({refusal})\n{tail}", file=sys.stderr, flush=True)
            return 1, ended
        if launch.finished():
            return 0, "completed"
        total = sum(rec.counts.values())
        if total != last_total:
            last_change, last_total = now, total
        elif now - last_change > (STARTUP_S if total == 0 else STALL_S):
            print(f"no message for {now - last_change:.0f} s: stopping the run", file=sys.stderr, flush=True)
            return 1, f"no message for {now - last_change:.0f} s"
        if now - last_print >= 1.0:
            if every_second is not None:
                every_second({c.name: c.proc.pid for c in launch.children})
            if not quiet:
                print(_progress(rec, scenario, asm, swarm, last_counts, now - last_print), flush=True)
            last_print = now
