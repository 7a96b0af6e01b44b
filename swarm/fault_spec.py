"""The scenario's ``[[faults]]`` schedule: what goes wrong, when (flight time, s) and for how long.

Link faults act on one graph edge, in both directions, on the neighbour states produced in their
window; the receiving agent applies them (and the simulator, identically), so they hold in lockstep
as in wall clock:

``link_drop``
    every message lost (``duration`` omitted: for good).
``link_loss``
    a ``fraction`` of the messages lost; which ones is a fixed function of (sender, receiver, tick)
    (:func:`swarm.link_faults.unit_draw`), so that a run and its simulation lose the same ones.
``link_delay``
    every message ``delay`` seconds later than the network delivers it.

Process and vehicle faults act on what the swarm runs as (wall clock only; ``swarm sim`` flies
without them):

``agent_kill``
    SIGKILL to the agent's process; started again ``restart_after`` s later, or never when omitted.
``agent_freeze``
    SIGSTOP to the agent's process, SIGCONT ``duration`` s later.
``gateway_kill``
    SIGKILL to the gateway; started again ``restart_after`` s later, or never.
``router_restart``
    SIGKILL to the Zenoh router; started again on the same endpoint ``gap`` s later.
``vehicle_silent``
    the vehicle's reports stop reaching the gateway for ``duration`` s (for good when omitted): a
    lost telemetry link. Applied by the gateway.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union

from pydantic import ConfigDict, Field, StrictInt, TypeAdapter, ValidationError

from swarm.strict_model import StrictModel


class _Timed(StrictModel):
    model_config = ConfigDict(allow_inf_nan=False)  # and, from StrictModel, no unknown keys; frozen
    start: float = Field(ge=0.0)  # flight time (s)


class LinkDropSpec(_Timed):
    kind: Literal["link_drop"]
    edge: tuple[StrictInt, StrictInt]
    duration: float | None = Field(None, gt=0.0)


class LinkLossSpec(_Timed):
    kind: Literal["link_loss"]
    edge: tuple[StrictInt, StrictInt]
    fraction: float = Field(gt=0.0, le=1.0)
    duration: float | None = Field(None, gt=0.0)


class LinkDelaySpec(_Timed):
    kind: Literal["link_delay"]
    edge: tuple[StrictInt, StrictInt]
    delay: float = Field(gt=0.0, le=10.0)  # s, on top of the network's own
    duration: float | None = Field(None, gt=0.0)


class AgentKillSpec(_Timed):
    kind: Literal["agent_kill"]
    agent: StrictInt
    restart_after: float | None = Field(None, gt=0.0)


class AgentFreezeSpec(_Timed):
    kind: Literal["agent_freeze"]
    agent: StrictInt
    duration: float = Field(gt=0.0)


class GatewayKillSpec(_Timed):
    kind: Literal["gateway_kill"]
    restart_after: float | None = Field(None, gt=0.0)


class RouterRestartSpec(_Timed):
    kind: Literal["router_restart"]
    gap: float = Field(gt=0.0, le=60.0)


class VehicleSilentSpec(_Timed):
    kind: Literal["vehicle_silent"]
    vehicle: StrictInt
    duration: float | None = Field(None, gt=0.0)


FaultSpec = Annotated[Union[LinkDropSpec, LinkLossSpec, LinkDelaySpec, AgentKillSpec, AgentFreezeSpec, GatewayKillSpec,
                            RouterRestartSpec, VehicleSilentSpec], Field(discriminator="kind")]
LINK_KINDS = ("link_drop", "link_loss", "link_delay")
PROCESS_KINDS = ("agent_kill", "agent_freeze", "gateway_kill", "router_restart")


def describe(fault: FaultSpec) -> str:
    """One line for logs and the recording: ``link_drop 2-3 for 5 s``, ``agent_kill 3, restart after 2 s``."""
    kind = fault.kind
    if isinstance(fault, (LinkDropSpec, LinkLossSpec, LinkDelaySpec)):
        what = f"{kind} {fault.edge[0]}-{fault.edge[1]}"
        what += f" {fault.fraction:.0%}" if isinstance(fault, LinkLossSpec) else ""
        what += f" +{fault.delay:g} s" if isinstance(fault, LinkDelaySpec) else ""
        return what + (" for good" if fault.duration is None else f" for {fault.duration:g} s")
    if isinstance(fault, (AgentKillSpec, GatewayKillSpec)):
        who = f" {fault.agent}" if isinstance(fault, AgentKillSpec) else ""
        return f"{kind}{who}" + (", not restarted" if fault.restart_after is None else
                                 f", restart after {fault.restart_after:g} s")
    if isinstance(fault, AgentFreezeSpec):
        return f"{kind} {fault.agent} for {fault.duration:g} s"
    if isinstance(fault, RouterRestartSpec):
        return f"{kind}, back after {fault.gap:g} s"
    return f"{kind} {fault.vehicle}" + (" for good" if fault.duration is None else f" for {fault.duration:g} s")


_ADAPTER: TypeAdapter = TypeAdapter(FaultSpec)


class FaultError(ValueError):
    """A fault that cannot be carried out; the message names the key and the reason."""


def parse_fault(doc: Any) -> FaultSpec:
    """A validated fault from a table (``{"kind": ..., ...}``). Raises FaultError naming every bad key."""
    try:
        return _ADAPTER.validate_python(doc)
    except ValidationError as err:
        # an error's loc is (kind, key, ...) inside a kind, () for the kind itself
        raise FaultError("; ".join(f"{'.'.join(map(str, e['loc'][1:])) or 'kind'}: {e['msg']}"
                                   for e in err.errors())) from None


def fault_problems(fault: FaultSpec, edges: set[tuple[int, int]], ids: set[int], flown: bool, key: str = "") -> list[str]:
    """What makes ``fault`` impossible in a swarm of agents ``ids`` with graph ``edges`` (sorted
    pairs) whose vehicles are ``flown`` through autopilots or not; each problem starts with ``key``
    (the fault's place, ``faults[k].``) and the key."""
    out = []
    if isinstance(fault, GatewayKillSpec) and fault.restart_after is not None and flown:
        out.append(f"{key}restart_after: a gateway that flies vehicles through their autopilots is not started again "
                   f"(it would fly their take-off again)")
    edge = getattr(fault, "edge", None)
    if edge is not None and tuple(sorted(edge)) not in edges:
        out.append(f"{key}edge: {list(edge)} is not an edge of graph.edges")
    for name in ("agent", "vehicle"):
        value = getattr(fault, name, None)
        if value is not None and value not in ids:
            out.append(f"{key}{name}: {value} is not an agent id (ids {sorted(ids)})")
    return out


def fault_end(fault: FaultSpec) -> float:
    """The flight time (s) a fault ends at - its window's end, or when its process is back - inf for one for good."""
    if isinstance(fault, (AgentKillSpec, GatewayKillSpec)):
        return math.inf if fault.restart_after is None else fault.start + fault.restart_after
    if isinstance(fault, RouterRestartSpec):
        return fault.start + fault.gap
    return math.inf if fault.duration is None else fault.start + fault.duration
