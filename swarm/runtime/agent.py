"""``swarm agent``: one agent as its own OS process on one Zenoh session.

The agent subscribes to the exact state keys of its graph neighbours (never a wildcard over
agents) and to its own vehicle's telemetry (which lists the vehicles in reach when the inter-agent
barrier is on); it publishes its state and its command, declares a liveliness token, and answers
queries on its state key with its latest state (for late joiners, which query their neighbours at
start).  Every incoming message is validated (``swarm.wire``); rejects are counted by reason.

Clocks:

``lockstep``
    Tick k runs when the agent holds its telemetry of tick k and every neighbour's state of
    tick k - 1: the same one-period delay as ``swarm sim``, deterministic.
``wallclock``
    Each telemetry report from the vehicle triggers a step with the newest neighbour data that is
    younger than ``network.age_limit`` (older data counts as a dropped link; the age runs from the
    tick at which the agent took the message in, at most one period after it arrived). Reports
    that arrive while a step is still running are skipped and counted as missed ticks; a jump of more
than ``TELEMETRY_GAP_S`` is telemetry that did not come at all (a silent vehicle, a gateway
restarting), counted as ``gap_ticks``; after one the agent rejoins, as a restarted one does
(:meth:`AgentController.rejoin`: its neighbours leave it out until it has caught up). The
    reference model starts at the vehicle's first reported position (z0 = x(t0): a flown vehicle
    hovers near, not at, its x0). An agent whose first report is not the flight's first joins a
    flight in progress (a restart): it has queried its neighbours' latest states. With a state
    folder (``--state-dir``) the agent writes its adaptive parameters and reference state there every
    ``PERSIST_EVERY`` ticks (:mod:`swarm.runtime.agent_state_file`), and a restarted agent resumes
    from them instead of theta(0) and z = x; a file it may not resume from is reported and counted
    (``state_file_refused``), and the agent starts fresh.

Ticks: a message older than the newest taken in from its source is ``stale``; one beyond
:meth:`AgentNode._state_limit` or :meth:`AgentNode._telemetry_limit` is ``future_tick`` - so that a
forged tick can neither freeze the lockstep nor take a wall-clock agent past its flight. (A forged
wall-clock tick inside the flight looks like a gateway's catch-up; only authenticated sessions keep
it out.)

Fault injection: the scenario's link faults (``[[faults]]`` of kind ``link_drop``, ``link_loss``,
``link_delay``; :mod:`swarm.link_faults`) are applied by the receiving agent - a neighbour's state
they lose is discarded (counted as ``fault_dropped``), one they delay is used only once its delay
has passed - exactly as ``swarm sim`` applies them, so a lockstep run with link faults still
reproduces the simulator; in wall clock a link fault injected into the running swarm (``swarm
fault``, :mod:`swarm.runtime.live_faults`) is added to them from its flight time. Random loss and
extra delay (``[network]``) are the simulator's only.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from swarm.assembly import assemble
from swarm.control.agent_controller import AgentController, NeighbourData
from swarm.control.qp_filter import FilterStatus
from swarm.control.sensed import SensedAgents
from swarm.fault_spec import LINK_KINDS
from swarm.link_faults import TIME_EPS, LinkFaults
from swarm.runtime.agent_state_file import (AgentState, StateFileError, load_state, save_state, scenario_digest,
                                            state_path)
from swarm.runtime.heap import freeze_startup_objects
from swarm.runtime.interrupts import Interrupted, WaitTimeout, deadline, ignore_stop_signals, raise_on_stop_signals
from swarm.runtime.scheduling import use_batch_scheduling
from swarm.runtime.session import config_from_args, open_session, use_compact_runtime
from swarm.scenario import Scenario, load_scenario
from swarm.sim.timeseries import STATUS_CODES
from swarm.wire import (FUTURE_TICKS, CommandMsg, Rejected, StateMsg, StatsMsg, TelemetryMsg, alive_key, check_tick,
                        command_key, decode_fault, decode_state, decode_telemetry, encode_command, encode_state,
                        encode_stats, encode_telemetry, live_fault_key, state_key, stats_key, telemetry_key)

WAIT_TIMEOUT = 30.0
STATS_EVERY_S = 1.0  # flight time between the counters an agent publishes (swarm monitor shows them live)
STARTUP_TIMEOUT = 180.0
END_GRACE = 1.0
CHANNEL_CAPACITY = 256
PRUNE_EVERY = 25  # ticks between clean-ups of old neighbour states and telemetry
WARM_UP_STEPS = 5
PERSIST_EVERY = 10  # ticks between writes of the agent's state file
TELEMETRY_GAP_S = 0.5  # telemetry that skips more than this (s) did not come (a fault), it was not missed


def lockstep_problems(s: Scenario) -> list[str]:
    """Network settings a lockstep run cannot reproduce (they need the simulator's seeded network)."""
    net, out = s.network, []
    if net.drop_probability:
        out.append("network.drop_probability: random loss is simulated by swarm sim only (use --clock wallclock)")
    if net.delay is not None and abs(net.delay - s.control_period) > 1e-12:
        out.append("network.delay: a lockstep run delivers neighbour data exactly one control period late")
    if net.neighbour_rate is not None and abs(1.0 / net.neighbour_rate - s.control_period) > 1e-12:
        out.append("network.neighbour_rate: a lockstep run publishes neighbour data at the control rate")
    for k, fault in enumerate(s.faults):
        if fault.kind not in LINK_KINDS:
            out.append(f"faults[{k}].kind: {fault.kind} acts on processes and vehicles in real time (use --clock wallclock)")
    return out


class AgentNode:
    """The agent's Zenoh I/O around its :class:`AgentController`.

    Neighbour states and the vehicle's telemetry arrive in ring channels (``CHANNEL_CAPACITY``
    samples each, oldest dropped first) that the main thread drains itself: it blocks in the
    telemetry channel's ``recv`` (one thread wake per tick, no Python callback thread per key) and
    takes whatever the neighbours sent meanwhile without blocking.
    """

    def __init__(self, session: zenoh.Session, swarm: str, scenario: Scenario, agent_id: int, clock: str,
                 state_dir: Path | None = None):
        asm = assemble(scenario)
        if agent_id not in asm.ids:
            raise ValueError(f"agent id {agent_id} is not in the scenario (ids {list(asm.ids)})")
        self.session, self.swarm, self.id, self.clock = session, swarm, agent_id, clock
        self.scenario = scenario
        self.ctrl: AgentController = asm.controller(agent_id)
        self.scratch: AgentController = asm.controller(agent_id)  # for warm_up only
        self.x0 = dict(zip(asm.ids, asm.x0))
        self.n, self.m = scenario.n, scenario.m
        self.q = self.ctrl.theta.shape[1]
        self.period = scenario.control_period
        self.ticks = int(round(scenario.simulation.duration / self.period))
        self.neighbours = asm.graph.neighbours(agent_id)
        self.vehicles = set(asm.ids)
        self.sensing = scenario.interagent is not None and scenario.interagent.enabled
        self.age_limit = scenario.network.age_limit
        self.links = asm.link_faults()
        self.kept_ticks = self.links.kept_ticks(self.period)
        self.states: dict[int, dict[int, tuple[float, StateMsg]]] = {j: {} for j in self.neighbours}
        self.newest: dict[int, int] = {j: -1 for j in self.neighbours}  # newest accepted tick of each neighbour
        self.telemetry: dict[int, TelemetryMsg] = {}
        self.latest_tick = -1
        self.pruned_at = 0
        self.received: Counter[int] = Counter()
        self.rejected: Counter[str] = Counter()
        self.counts: Counter[str] = Counter()
        self.last_state_payload: bytes | None = None
        self.state_file = None if state_dir is None else state_path(state_dir, agent_id)
        self.digest = scenario_digest(scenario)
        self.resumed_from: int | None = None  # the tick of the state a restarted agent resumed from
        # best effort: on a session that also has a UDP link, the data goes over it (a lost datagram
        # is one lost message; over TCP it would hold up every later one until sent again)
        self.state_pub = session.declare_publisher(state_key(swarm, agent_id), reliability=zenoh.Reliability.BEST_EFFORT)
        self.stats_pub = session.declare_publisher(stats_key(swarm, agent_id))
        self.stats_every = max(1, int(round(STATS_EVERY_S / self.period)))  # ticks between live counters
        self.cmd_pub = session.declare_publisher(command_key(swarm, agent_id), reliability=zenoh.Reliability.BEST_EFFORT)
        self.state_subs = {j: session.declare_subscriber(state_key(swarm, j), zenoh.handlers.RingChannel(CHANNEL_CAPACITY))
                           for j in self.neighbours}
        self.telemetry_sub = session.declare_subscriber(telemetry_key(swarm, agent_id),
                                                        zenoh.handlers.RingChannel(CHANNEL_CAPACITY))
        # (channel, handler, sender) of everything the agent reads, drained in this order each tick
        self.inputs: list[tuple[Any, Callable[[bytes, int], None], int]] = [
            (self.telemetry_sub.handler, self._on_telemetry, agent_id),
            *((self.state_subs[j].handler, self._on_state, j) for j in self.neighbours)]
        self.handles: list[Any] = [*self.state_subs.values(), self.telemetry_sub,
                                   session.declare_queryable(state_key(swarm, agent_id), self._on_query)]
        if clock == "wallclock":  # faults injected into the running swarm (swarm fault)
            faults = session.declare_subscriber(live_fault_key(swarm), zenoh.handlers.RingChannel(CHANNEL_CAPACITY))
            self.inputs.append((faults.handler, self._on_live_fault, 0))
            self.handles.append(faults)

    def warm_up(self, steps: int = WARM_UP_STEPS) -> None:
        """Run a tick's work ``steps`` times on a scratch controller from the scenario's initial
        positions - decode telemetry, step, encode the command, encode and decode the state - so
        that first calls (bytecode specialisation, numpy's, PIQP's and msgpack's first use) do not
        delay the flight's first real tick (chain latency of the first tick at N = 4: 3.8-6.4 ms
        without, 1.9-4.8 ms with; 2.3 ms is typical)."""
        x = self.x0[self.id]
        others = [j for j in self.x0 if j != self.id]
        sensed = (SensedAgents(np.array(others, dtype=int), np.array([self.x0[j] for j in others]).reshape(-1, self.n),
                               np.zeros((len(others), self.n))) if self.sensing else SensedAgents.nobody(self.n))
        view = {j: NeighbourData(self.x0[j], self.x0[j]) for j in self.neighbours}
        for k in range(steps):
            t = k * self.period
            tel = decode_telemetry(encode_telemetry(TelemetryMsg(self.id, k, t, x, np.zeros(self.n), sensed)),
                                   self.id, self.n, self.vehicles)
            out = self.scratch.step(t, tel.x, view, tel.others if self.sensing else None)
            encode_command(CommandMsg(self.id, k, t, out.u))
            state = StateMsg(self.id, k, t, tel.x, out.z, out.delta, out.u, self.scratch.theta.reshape(-1), 0)
            decode_state(encode_state(state), self.id, self.n, self.m, self.q)

    def announce(self) -> None:
        """Declare the liveliness token: the agent is ready to step (the gateway starts the vehicles
        once every agent has), so only call it right before the control loop."""
        self.handles.append(self.session.liveliness().declare_token(alive_key(self.swarm, "agent", self.id)))

    # ---- receiving -------------------------------------------------------------------------
    def _accept(self, handler: Callable[[bytes, int], None], payload: bytes, sender: int) -> None:
        """Run ``handler``; a rejected or broken message is counted, never raised."""
        try:
            handler(payload, sender)
        except Rejected as err:
            self.rejected[err.reason] += 1
        except Exception:  # a handler bug must not stop the agent
            self.rejected["handler_error"] += 1

    def _take_telemetry(self) -> None:
        """Wait for the next telemetry sample and take it in."""
        self._accept(self._on_telemetry, bytes(self.telemetry_sub.handler.recv().payload), self.id)

    def _take_state(self, j: int) -> None:
        """Wait for neighbour j's next state sample and take it in."""
        self._accept(self._on_state, bytes(self.state_subs[j].handler.recv().payload), j)

    def _drain(self) -> None:
        """Everything that arrived since the last tick, without waiting: telemetry, then each neighbour."""
        for channel, handler, sender in self.inputs:
            while (sample := channel.try_recv()) is not None:
                self._accept(handler, bytes(sample.payload), sender)

    def _state_limit(self) -> int:
        """The latest tick a neighbour's state may carry: ``FUTURE_TICKS`` past this agent's newest
        telemetry; before any telemetry in wall clock, any tick of the flight (the agent may be
        joining a flight in progress, and its neighbours are well into it)."""
        if self.clock == "wallclock" and self.latest_tick < 0:
            return self.ticks
        return self._next_ticks()

    def _next_ticks(self) -> int:
        """``FUTURE_TICKS`` past this agent's newest telemetry (tick 0 before any)."""
        return max(self.latest_tick, 0) + FUTURE_TICKS

    def _telemetry_limit(self) -> int:
        """The latest tick the vehicle's telemetry may carry: in lockstep ``FUTURE_TICKS`` past the
        newest (the plant reports tick by tick); in wall clock the flight's last, as a gateway that
        fell behind forwards only its newest report and so telemetry may jump ahead by any number
        of ticks (a limit from the agent's own clock rejected such jumps for good at 64 agents)."""
        return self.ticks if self.clock == "wallclock" else self._next_ticks()

    def _on_state(self, payload: bytes, sender: int) -> None:
        msg = decode_state(payload, sender, self.n, self.m, self.q)
        if self.links.lost(sender, self.id, msg.k, msg.t):
            self.counts["fault_dropped"] += 1
            return
        known = self.states[sender]
        check_tick(msg.k, self.newest[sender], self._state_limit())
        if msg.k in known:
            raise Rejected("duplicate")
        known[msg.k] = (time.monotonic(), msg)
        self.newest[sender] = msg.k
        self.received[sender] += 1

    def _on_telemetry(self, payload: bytes, sender: int) -> None:
        msg = decode_telemetry(payload, sender, self.n, self.vehicles)
        check_tick(msg.k, self.latest_tick, self._telemetry_limit())
        self.telemetry[msg.k] = msg
        self.latest_tick = msg.k  # never lower: older ticks are rejected above
        self.counts["telemetry"] += 1

    def _on_live_fault(self, payload: bytes, sender: int) -> None:
        """A link fault injected now (``start`` in flight time): added to the scheduled ones when it is
        on one of this agent's edges."""
        fault = decode_fault(payload)
        if fault.kind in LINK_KINDS and self.id in fault.edge:  # type: ignore[union-attr]
            self.links = LinkFaults(self.links.faults + LinkFaults.of([fault]).faults)
            self.kept_ticks = self.links.kept_ticks(self.period)
            self.counts["live_faults"] += 1

    def query_live_faults(self) -> None:
        """Take in the faults injected into the running swarm before this agent started (a restart)."""
        for reply in self.session.get(live_fault_key(self.swarm), timeout=1.0):
            if reply.ok is not None:
                self._accept(self._on_live_fault, bytes(reply.ok.payload), 0)

    def _on_query(self, query: zenoh.Query) -> None:
        payload = self.last_state_payload
        if payload is not None:
            query.reply(state_key(self.swarm, self.id), payload)

    def query_neighbours(self) -> None:
        """Late join: fetch every neighbour's latest state from its queryable."""
        for j in self.neighbours:
            for reply in self.session.get(state_key(self.swarm, j), timeout=1.0):
                if reply.ok is not None:
                    self._accept(self._on_state, bytes(reply.ok.payload), j)

    # ---- stepping --------------------------------------------------------------------------
    def _step(self, k: int, tel: TelemetryMsg, view: dict[int, NeighbourData]) -> None:
        sensed = tel.others if self.sensing else None
        theta = self.ctrl.theta.copy()
        out = self.ctrl.step(k * self.period, tel.x, view, sensed)
        status = STATUS_CODES[out.status.value if isinstance(out.status, FilterStatus) else None]
        self.cmd_pub.put(encode_command(CommandMsg(self.id, k, k * self.period, out.u)))  # the vehicle waits for it
        state = encode_state(StateMsg(self.id, k, k * self.period, tel.x, out.z, out.delta, out.u, theta.reshape(-1), status,
                                      out.tracking))
        self.last_state_payload = state
        self.state_pub.put(state)
        self.counts["ticks"] += 1
        if k % self.stats_every == 0:
            self.stats_pub.put(encode_stats(StatsMsg(self.id, self.stats())))

    def _prune(self, k: int) -> None:
        """Every ``PRUNE_EVERY`` ticks forget old ticks, but keep each neighbour's newest state (a
        dropped link reuses it). Called after tick k's messages are out, so that it is not on the
        command's path (in a 32-agent run it cost up to 0.18 ms, at p99)."""
        if k - self.pruned_at < PRUNE_EVERY:
            return
        self.pruned_at = k
        for j, known in self.states.items():
            newest = self.newest[j]
            for old in [kk for kk in known if kk < k - self.kept_ticks and kk != newest]:
                del known[old]
        for old in [kk for kk in self.telemetry if kk < k - 2]:
            del self.telemetry[old]

    def _lockstep_view(self, k: int) -> dict[int, NeighbourData]:
        """Neighbour data for tick k: each neighbour's newest state of a tick before k (of one a link
        fault delays, one that has arrived by tick k), unless it is older than the age limit (the
        simulator's one-period-late delivery, link faults included)."""
        view: dict[int, NeighbourData] = {}
        t = k * self.period
        for j in self.neighbours:
            delayed = self.links.delays(j, self.id)
            earlier = [kk for kk, (_, msg) in self.states[j].items() if kk < k and (
                not delayed or msg.t + self.period + self.links.delay(j, self.id, msg.t) <= t + TIME_EPS)]
            if not earlier:
                continue
            msg = self.states[j][max(earlier)][1]
            if self.age_limit is not None and t - msg.t > self.age_limit + 1e-9:
                self.counts["stale_links"] += 1
                continue
            view[j] = NeighbourData(msg.x, msg.z, msg.tracking)
        return view

    def _await_tick(self, k: int) -> None:
        """Block until the telemetry of tick k and the awaited neighbours' states of tick k - 1 are in."""
        t_prev = (k - 1) * self.period
        awaited = [j for j in self.neighbours if k > 0 and not self.links.lost(j, self.id, k - 1, t_prev)]
        limit = STARTUP_TIMEOUT if k == 0 else WAIT_TIMEOUT
        try:
            with deadline(limit):
                while k not in self.telemetry:
                    self._take_telemetry()
                for j in awaited:
                    while k - 1 not in self.states[j]:
                        self._take_state(j)
        except WaitTimeout:
            missing = [f"agent {j}" for j in awaited if k - 1 not in self.states[j]]
            missing += [] if k in self.telemetry else ["own telemetry"]
            raise TimeoutError(f"tick {k}: waited {limit:.0f} s for {', '.join(missing)}") from None

    def run_lockstep(self) -> None:
        for k in range(self.ticks):
            self._await_tick(k)
            self._drain()
            tel = self.telemetry[k]
            view = self._lockstep_view(k)
            self._step(k, tel, view)
            self._prune(k)

    def _wallclock_view(self) -> dict[int, NeighbourData]:
        """Each neighbour's newest state (of one a link fault delays, the newest whose delay has passed
        since it was taken in), unless it was taken in longer than the age limit ago."""
        now, view = time.monotonic(), {}
        for j in self.neighbours:
            if self.newest[j] >= 0:
                held = self.states[j][self.newest[j]] if not self.links.delays(j, self.id) else self._delayed(j, now)
                if held is None:
                    continue
                taken, msg = held
                if self.age_limit is None or now - taken <= self.age_limit:
                    view[j] = NeighbourData(msg.x, msg.z, msg.tracking)
                else:
                    self.counts["stale_links"] += 1
        return view

    def _delayed(self, j: int, now: float) -> tuple[float, StateMsg] | None:
        """Neighbour j's newest state whose link-fault delay has passed since it was taken in, with the
        time it became usable (the age limit runs from there); None while none has."""
        known = self.states[j]
        for kk in sorted(known, reverse=True):
            taken, msg = known[kk]
            usable = taken + self.links.delay(j, self.id, msg.t)
            if usable <= now:
                return usable, msg
        return None

    def run_wallclock(self) -> None:
        """Step on each new telemetry report until the flight time is over (by the vehicle's clock,
        or by the wall clock when the last reports do not come: a vehicle that stops reporting is
        waited for until the end of the flight, not given up on)."""
        done = -1
        end_at = None  # monotonic time by which the flight is over
        while done < self.ticks - 1:
            wait = STARTUP_TIMEOUT if end_at is None else end_at - time.monotonic()
            try:
                with deadline(wait):
                    while self.latest_tick <= done:
                        self._take_telemetry()
            except WaitTimeout:
                if end_at is not None:  # the flight is over; its last reports did not come (a lost vehicle)
                    return
                raise TimeoutError(f"no telemetry for {STARTUP_TIMEOUT:.0f} s") from None
            self._drain()
            k = self.latest_tick
            skipped = max(0, k - done - 1) if done >= 0 else 0
            cut_off = skipped * self.period > TELEMETRY_GAP_S
            self.counts["gap_ticks" if cut_off else "missed_ticks"] += skipped
            if cut_off:  # frozen, or its telemetry stopped: it is behind, as a restarted agent is
                self.ctrl.rejoin()
            tel = self.telemetry[k]
            if end_at is None:  # z starts at the vehicle (a flown vehicle hovers near x0; a restart joins late)
                end_at = time.monotonic() + (self.ticks - k) * self.period + END_GRACE
                self._start(k, tel.x)
            view = self._wallclock_view()
            self._step(k, tel, view)
            if self.state_file is not None and k % PERSIST_EVERY == 0:
                save_state(self.state_file, self.swarm, self.id, self.digest, AgentState(k, self.ctrl.theta, self.ctrl.z))
            self._prune(k)
            done = k

    def _start(self, k: int, x: np.ndarray) -> None:
        """The first tick, k, with the vehicle at x: resume from the state file when there is one this
        agent may resume from (of an earlier tick of this flight), else z = x and theta(0). An agent
        that joins a flight in progress (k past ``FUTURE_TICKS``) rejoins: its neighbours leave it out
        until it has caught up (:meth:`AgentController.rejoin`)."""
        if k > FUTURE_TICKS:
            self.ctrl.rejoin()
        if self.state_file is None or not self.state_file.exists():
            self.ctrl.start_reference_at(x)
            return
        try:
            saved = load_state(self.state_file, self.swarm, self.id, self.digest, self.ctrl.theta.shape, self.n)
            if saved.k >= k:
                raise StateFileError(f"{self.state_file}: its tick {saved.k} is not before this one ({k}): another flight's")
        except StateFileError as err:
            print(f"swarm agent {self.id}: {err}; starting fresh", file=sys.stderr, flush=True)
            self.counts["state_file_refused"] += 1
            self.ctrl.start_reference_at(x)
            return
        self.ctrl.theta, self.resumed_from = saved.theta, saved.k
        self.ctrl.start_reference_at(saved.z)
        print(f"swarm agent {self.id}: resumed at tick {k} from the state of tick {saved.k} ({self.state_file})",
              file=sys.stderr, flush=True)

    def stats(self) -> dict[str, Any]:
        c = self.ctrl
        return {"messages_received": {str(j): n for j, n in self.received.items()}, "messages_rejected": dict(self.rejected),
                "ticks": self.counts["ticks"], "missed_ticks": self.counts["missed_ticks"],
                "gap_ticks": self.counts["gap_ticks"],
                "stale_links": self.counts["stale_links"], "fault_dropped": self.counts["fault_dropped"],
                "state_file_refused": self.counts["state_file_refused"], "live_faults": self.counts["live_faults"],
                **({} if self.resumed_from is None else {"resumed_from_tick": self.resumed_from}),
                "telemetry": self.counts["telemetry"],
                "ignored_neighbours": c.ignored_neighbours,
                "qp_solves": c.filter.solves, "qp_infeasible": c.filter.infeasible,
                "commands_clipped": c.clipped_commands, "parameter_projections": c.projections}

    def close(self) -> None:
        """Publish the closing counters (``closed``: 1, so that an observer tells them from the live
        ones: ``swarm record`` ends on them) and undeclare everything."""
        self.stats_pub.put(encode_stats(StatsMsg(self.id, {**self.stats(), "closed": 1})))
        for handle in self.handles:
            handle.undeclare()


def main(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, args.overrides)
    use_batch_scheduling()
    use_compact_runtime()
    with open_session(config_from_args(args)) as session:
        node = AgentNode(session, args.swarm, scenario, args.id, args.clock, args.state_dir)
        freeze_startup_objects()
        code = 0
        try:
            raise_on_stop_signals()
            if args.clock == "wallclock":
                node.query_neighbours()
                node.query_live_faults()
            node.warm_up()
            node.announce()
            print(f"swarm agent {args.id}: ready ({args.clock}), neighbours {', '.join(map(str, node.neighbours)) or 'none'}",
                  flush=True)
            (node.run_lockstep if args.clock == "lockstep" else node.run_wallclock)()
        except Interrupted:
            pass
        except TimeoutError as err:
            print(f"swarm agent {args.id}: {err}", file=sys.stderr, flush=True)
            code = 1
        finally:
            ignore_stop_signals()
            node.close()
            counts = node.stats()
            print(f"swarm agent {args.id}: {counts['ticks']} ticks, {counts['missed_ticks']} missed, "
                  f"{counts['gap_ticks']} in gaps, rejected {counts['messages_rejected'] or 'nothing'}, "
                  f"{counts['qp_infeasible']} infeasible QPs", flush=True)
            time.sleep(0.05)
    return code
