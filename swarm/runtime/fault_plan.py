"""The launcher's side of the ``[[faults]]`` schedule: process faults carried out at their flight time.

``swarm run`` (wall clock) calls :meth:`FaultPlan.apply` on every pass of its watch loop with the
flight time (the newest telemetry's, s) and the monotonic time. A process fault acts on the
launcher's children (:mod:`swarm.fault_spec`): SIGKILL with a restart after its gap, or for good
(the child is retired: its exit neither ends the run nor is restarted); SIGSTOP then SIGCONT. The
faults the agents (link faults) and the gateway (``vehicle_silent``) apply themselves are only noted.
Every fault goes into the recording at the time it acts (``fault`` events of :meth:`Recorder.note`),
and each end of one (the restart, the SIGCONT) too.
"""

from __future__ import annotations

import signal
from dataclasses import dataclass, field
from typing import Callable

from swarm.fault_spec import (AgentFreezeSpec, AgentKillSpec, FaultSpec, GatewayKillSpec, RouterRestartSpec,
                              describe)
from swarm.runtime.children import Child

Note = Callable[[str, str, str], None]  # (process, event, detail) into the recording


@dataclass
class FaultPlan:
    """The faults of one run still to come, and the SIGCONTs still owed."""

    faults: list[FaultSpec]
    resumes: list[tuple[float, Child]] = field(default_factory=list)  # (monotonic s, frozen child)
    done: int = 0

    def __post_init__(self) -> None:
        self.faults = sorted(self.faults, key=lambda f: f.start)

    def add(self, fault: FaultSpec) -> None:
        """A fault asked for during the run (``swarm fault``), its ``start`` the flight time it acts at."""
        upcoming = sorted([*self.faults[self.done:], fault], key=lambda f: f.start)
        self.faults = [*self.faults[:self.done], *upcoming]

    def pending(self) -> bool:
        """Whether a fault or a SIGCONT is still to come."""
        return self.done < len(self.faults) or bool(self.resumes)

    def apply(self, flight_t: float | None, now: float, children: dict[str, Child], note: Note) -> None:
        """Carry out every fault whose start is at or before ``flight_t`` (s; None before the flight),
        and every SIGCONT due by ``now`` (monotonic s)."""
        for at, child in [r for r in self.resumes if r[0] <= now]:
            self.resumes.remove((at, child))
            if child.proc.poll() is None:
                child.proc.send_signal(signal.SIGCONT)
                note(child.name, "resumed", "SIGCONT")
        while flight_t is not None and self.done < len(self.faults) and self.faults[self.done].start <= flight_t:
            fault = self.faults[self.done]
            self.done += 1
            note("fault", fault.kind, f"{describe(fault)} at flight time {flight_t:.2f} s")
            target = _target(fault, children)
            if target is None:
                continue
            if target.proc.poll() is not None:  # gone already (finished, or waiting for a restart): nothing to do
                note(target.name, "not running", f"{fault.kind} finds it not running")
                continue
            if isinstance(fault, AgentFreezeSpec):
                target.proc.send_signal(signal.SIGSTOP)
                self.resumes.append((now + fault.duration, target))
                continue
            target.proc.kill()
            gap = fault.gap if isinstance(fault, RouterRestartSpec) else fault.restart_after
            target.retired, target.restart_at = gap is None, None if gap is None else now + gap
            if gap is not None:
                target.planned += 1


def _target(fault: FaultSpec, children: dict[str, Child]) -> Child | None:
    """The child a process fault acts on (None for the faults others apply)."""
    if isinstance(fault, (AgentKillSpec, AgentFreezeSpec)):
        return children.get(f"agent {fault.agent}")
    if isinstance(fault, GatewayKillSpec):
        return children.get("gateway")
    if isinstance(fault, RouterRestartSpec):
        return children.get("router")
    return None
