"""The processes of one ``swarm run``: started, restarted, stopped, and what their exits mean.

Every child dies with the launcher (PR_SET_PDEATHSIG) and is stopped with SIGTERM, then SIGKILL
after its grace period. A child that waits to be restarted (``restart_at``) or was retired by a
fault (``retired``: killed for good, by design) is not a failure of the run.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

GRACE_S = 5.0
PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


@dataclass
class Child:
    """A started process: ``must_finish`` (the run is over when all such have exited 0), ``base``
    (what the swarm runs on: stopped after the rest), ``grace`` (s between SIGTERM and SIGKILL) and
    how to start it again; ``restart_at`` (monotonic s) is set while it waits to be restarted, and
    ``retired`` once a fault has killed it for good. ``restarts`` counts every start after the first,
    ``planned`` those a fault asked for (they do not spend the supervision's ``max_restarts``)."""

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
    planned: int = 0
    restart_at: float | None = None
    retired: bool = False
    ready_line: str | None = None  # what its log says once it serves (each start, again)
    ready: int = 0  # starts whose ready_line has appeared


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
        child.retired = False

    def failed(self) -> Child | None:
        """A child that exited non-zero, or a long-lived one that exited at all (not one waiting to be
        restarted, nor a retired one)."""
        for c in self.children:
            code = c.proc.poll()
            if c.restart_at is None and not c.retired and code is not None and (code != 0 or not c.must_finish):
                return c
        return None

    def due(self, now: float) -> list[Child]:
        """The children whose restart time has come."""
        return [c for c in self.children if c.restart_at is not None and c.restart_at <= now]

    def finished(self) -> bool:
        """Whether every child that must finish has (exit status 0), but for the retired ones."""
        return all(c.proc.poll() == 0 for c in self.children if c.must_finish and not c.retired)

    def newly_ready(self) -> list[Child]:
        """The restarted children whose log has just shown their ``ready_line`` again."""
        out = []
        for c in self.children:
            if c.ready_line is not None and c.ready <= c.restarts and c.restart_at is None:
                if c.log.read_text(errors="replace").count(c.ready_line) > c.ready:
                    c.ready += 1
                    out.append(c)
        return out

    def named(self) -> dict[str, Child]:
        return {c.name: c for c in self.children}

    def stop_all(self) -> None:
        """SIGTERM (and SIGCONT, for a frozen one) to the swarm's processes, then - once they are gone -
        to the ones it ran on."""
        for base in (False, True):
            group = [c for c in reversed(self.children) if c.base == base]
            for c in group:
                if c.proc.poll() is None:
                    c.proc.send_signal(signal.SIGTERM)
                    c.proc.send_signal(signal.SIGCONT)  # a frozen one (agent_freeze) takes its SIGTERM now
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
