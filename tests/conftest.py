"""Shared test helpers."""

from __future__ import annotations

import json
import subprocess
import sys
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
