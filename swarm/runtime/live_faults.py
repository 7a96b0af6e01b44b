"""Faults injected into a running swarm: ``swarm fault`` asks, ``swarm run`` carries them out.

The launcher of a wall-clock run answers queries on ``swarm/<s>/fault`` (:func:`swarm.wire.fault_request_key`):
a query's payload is a fault record (:func:`swarm.wire.encode_fault`; its ``start`` is ignored). A
fault of the scenario's swarm (its agent, vehicle or edge exists) is taken - the reply is the fault
as it will act - and the launcher's watch loop carries it out at its next pass, from the flight
time of then: a process fault itself (:class:`swarm.runtime.fault_plan.FaultPlan`), a link fault or
``vehicle_silent`` by publishing it on ``swarm/<s>/fault/live``, where the agents and the gateway
add it to their own. Anything else gets an error reply that says why. The launcher also answers
queries on ``swarm/<s>/fault/live`` with every fault it has published, so that an agent or a gateway
that starts again (a restart) carries on with the faults injected before it.
"""

from __future__ import annotations

import queue

import zenoh

from swarm.fault_spec import FaultSpec, describe, fault_problems
from swarm.scenario import Scenario
from swarm.wire import Rejected, decode_fault, encode_fault, fault_request_key, live_fault_key


class LiveFaults:
    """The launcher's queryable for ``swarm fault`` and its publisher to the swarm."""

    def __init__(self, session: zenoh.Session, swarm: str, scenario: Scenario):
        self.edges = {tuple(sorted(e)) for e in scenario.graph.edges}
        self.ids = {a.id for a in scenario.agents}
        self.flown = scenario.vehicles.flown
        self.requested: queue.Queue[FaultSpec] = queue.Queue()
        self.published: list[bytes] = []
        self.publisher = session.declare_publisher(live_fault_key(swarm))
        self.queryable = session.declare_queryable(fault_request_key(swarm), self._on_query)
        self.replay = session.declare_queryable(live_fault_key(swarm), self._on_replay)

    def _on_replay(self, query: zenoh.Query) -> None:
        for payload in list(self.published):
            query.reply(query.key_expr, payload)

    def _on_query(self, query: zenoh.Query) -> None:
        try:
            fault = decode_fault(bytes(query.payload) if query.payload is not None else b"")
        except Rejected as err:
            query.reply_err(f"not a fault record ({err.reason})")
            return
        problems = fault_problems(fault, self.edges, self.ids, self.flown)
        if problems:
            query.reply_err("; ".join(problems))
            return
        self.requested.put(fault)
        query.reply(query.key_expr, f"taken: {describe(fault)}, from the flight time of the launcher's next pass")

    def take(self) -> list[FaultSpec]:
        """The faults asked for since the last call, in order."""
        out = []
        while True:
            try:
                out.append(self.requested.get_nowait())
            except queue.Empty:
                return out

    def publish(self, fault: FaultSpec) -> None:
        """Send a link fault or ``vehicle_silent`` (``start`` in flight time) to the agents and the gateway."""
        payload = encode_fault(fault)
        self.published.append(payload)
        self.publisher.put(payload)

    def close(self) -> None:
        self.replay.undeclare()
        self.queryable.undeclare()
        self.publisher.undeclare()
