"""Shared test helpers."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import zenoh
from hypothesis import settings

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "deploy" / "scenarios"

settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True)
settings.load_profile("ci")


@pytest.fixture
def scenarios() -> Path:
    return SCENARIOS


def run_metrics(name: str, paper: bool = False, overrides: tuple[str, ...] = ()) -> dict:
    """Simulate ``deploy/scenarios/<name>.toml`` (optionally with the paper's law) and return its metrics."""
    from swarm.assembly import assemble
    from swarm.scenario import load_scenario
    from swarm.sim.run import metrics_of
    from swarm.sim.simulator import simulate

    scenario = load_scenario(SCENARIOS / f"{name}.toml", list(overrides))
    asm = assemble(scenario.as_paper_law() if paper else scenario)
    return metrics_of(asm, simulate(asm))


def lone_session() -> zenoh.Session:
    """A Zenoh peer session that reaches nobody: loopback listener on a free port, no scouting."""
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
    return zenoh.open(cfg)


@pytest.fixture
def nodes(tmp_path: Path) -> Iterator[Callable[..., subprocess.Popen]]:
    """Start ``swarm`` node processes by hand (``start(*argv, prefix=())``, each logging to its own
    file in tmp_path); every one still running at the end is terminated, and killed if it does not exit."""
    procs: list[subprocess.Popen] = []

    def start(*argv: str, prefix: tuple[str, ...] = ()) -> subprocess.Popen:
        log = open(tmp_path / f"{argv[0]}-{len(procs)}.log", "wb")
        proc = subprocess.Popen([*prefix, sys.executable, "-m", "swarm.cli", *argv], stdout=log, stderr=subprocess.STDOUT)
        log.close()
        procs.append(proc)
        return proc

    try:
        yield start
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def wait_for_line(log: Path, text: str, timeout: float, proc: subprocess.Popen | None = None) -> None:
    """Return once ``log`` holds ``text``; fail with the log's end after ``timeout`` s, or as soon as
    ``proc`` (the process writing it) has exited without it."""
    deadline = time.monotonic() + timeout
    while text not in log.read_text(errors="replace"):
        assert (proc is None or proc.poll() is None) and time.monotonic() < deadline, log.read_text(errors="replace")[-800:]
        time.sleep(0.05)


STARTED = re.compile(r"router (tcp/127\.0\.0\.1:\d+), pids \[([\d, ]+)\]")


def start_run(scenario: Path, out: Path, *extra: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    """``swarm run scenario --out out *extra`` (in ``env``, else this process's environment)."""
    return subprocess.Popen([sys.executable, "-m", "swarm.cli", "run", str(scenario), "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def wait_started(proc: subprocess.Popen, timeout: float = 60.0) -> tuple[str, list[int]]:
    """Read the launcher's output until it names its router and children."""
    found: list = []

    def reader():
        for line in proc.stderr:
            m = STARTED.search(line)
            if m:
                found.append((m.group(1), [int(p) for p in m.group(2).split(",")]))
                break

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    t.join(timeout)
    assert found, "the launcher did not report its children"
    return found[0]


def wait_for_phase(recording: Path, vehicle: int, phase: str, timeout: float = 120.0) -> None:
    """Return once the recording shows ``vehicle`` in ``phase`` (a flight gateway's status); fail after
    ``timeout`` s."""
    from swarm.runtime.report import vehicle_phases

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if recording.exists() and vehicle_phases(recording).get(str(vehicle), {}).get("final") == phase:
            return
        time.sleep(0.5)
    pytest.fail(f"vehicle {vehicle} not in {phase} after {timeout} s")


def write_recording(path: Path, entries: list[tuple[float, str, bytes]]) -> None:
    """A recording of wire messages ``(t_wall s, key, payload)``, as the recorder writes it."""
    from swarm.mcap_out import McapOut, wire_schema

    with path.open("wb") as f:
        out = McapOut(f)
        for t, key, payload in entries:
            out.log(key, wire_schema(key.rsplit("/", 1)[-1]), payload, int(t * 1e9), int(t * 1e9))
        out.finish()


def all_gone(pids: list[int], timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = []
        for pid in pids:
            try:
                os.kill(pid, 0)
                alive.append(pid)
            except ProcessLookupError:
                pass
        if not alive:
            return True
        time.sleep(0.1)
    return False


def finish(proc: subprocess.Popen, timeout: float) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"swarm run did not finish in {timeout} s: {err[-2000:]}")
    return proc.returncode, out, err
