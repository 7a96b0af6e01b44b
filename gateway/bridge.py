"""``swarm gateway``: velocity commands from Zenoh to MAVLink setpoints, telemetry from MAVLink to Zenoh.

One MAVLink link per vehicle. For each vehicle i the gateway

- forwards LOCAL_POSITION_NED as ``vehicle/i/telemetry`` (tick k = time_boot_ms / period) and,
  when the swarm uses the inter-agent barrier, adds the other vehicles within reach of i from their
  telemetry of the same tick (the proximity sensing the barrier needs - agents read only their graph
  neighbours' state); in lockstep it then waits until every vehicle has reported the tick;
- turns ``agent/i/cmd`` into a velocity-only SET_POSITION_TARGET_LOCAL_NED stamped with the tick,
  unless the tick is older than the newest command of that vehicle (``stale``: a replay must not
  keep the age limit from acting) or more than ``FUTURE_TICKS`` past its newest report
  (``future_tick``: nor may a forged tick reach the vehicle with a stamp MAVLink cannot carry), or,
  in wall clock, more than the command age limit behind it (``late``: a command computed from
  telemetry that old is not what the safety filter vouched for - 100 ms late on every command took
  a vehicle 0.04 m into an obstacle - so the vehicle is held instead), or the velocity is beyond
  float32, which MAVLink carries (``out_of_range``);
- in wall-clock mode enforces a command age limit: a vehicle whose last command is older is held
  where it last reported (a position-only setpoint, flown by the bundled plant's position hold: the
  paper's vehicles drift away under zero velocity);
- drops (and counts as ``not_finite``) a report with a NaN or infinite position or velocity;
- in wall-clock mode forwards only the newest of the reports waiting from a vehicle (the older
  ones are counted as ``telemetry_superseded``): when the gateway falls behind - a stall, an
  overloaded host - it catches up at once instead of sending every late report in turn (at 64
  agents on two cores, reports had queued in its sockets for 0.2-0.6 s).

Malformed or mis-addressed commands are counted by reason and dropped. The counters go out on
``gateway/stats`` every second and at exit.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter, defaultdict
from typing import Any

import numpy as np
import zenoh

from swarm.assembly import agents_in_order
from swarm.control.sensed import SensedAgents
from swarm.fault_spec import VehicleSilentSpec, fault_end
from swarm.mavlink_udp import (DRAIN_PASSES, POSITION_ONLY_MASK, VELOCITY_ONLY_MASK, EndpointPoller, MavlinkUdp,
                               heartbeat_message, three)
from swarm.runtime.thread_state import keep_thread_state
from swarm.scenario import load_scenario
from swarm.wire import (FUTURE_TICKS, Rejected, StatsMsg, TelemetryMsg, alive_key, alive_of_key, check_tick, command_key,
                        decode_command, decode_fault, encode_stats, encode_telemetry, gateway_stats_key, live_fault_key,
                        telemetry_key)

HEARTBEAT_PERIOD = 1.0
STATS_PERIOD = 1.0  # s between the counters the gateway publishes (swarm monitor shows them live)
FLOAT32_MAX = float(np.finfo(np.float32).max)  # MAVLink setpoints are float32
GCS_SYSTEM, GCS_COMPONENT = 255, 190


def _silence(fault: VehicleSilentSpec) -> tuple[int, float, float]:
    """(vehicle, start, end) of a ``vehicle_silent`` fault (flight time, s; end inf for good)."""
    return fault.vehicle, fault.start, fault_end(fault)


def newest_reports(reports: list[tuple[int, Any]]) -> tuple[list[tuple[int, Any]], int]:
    """Each vehicle's newest LOCAL_POSITION_NED of ``reports`` ((vehicle id, message) in arrival
    order), in the order the vehicles first appear, and how many older ones they supersede."""
    newest: dict[int, Any] = {}
    for vid, msg in reports:
        if vid not in newest or msg.time_boot_ms >= newest[vid].time_boot_ms:
            newest[vid] = msg
    return list(newest.items()), len(reports) - len(newest)


class Gateway:
    """Bridge between the swarm's Zenoh keys and one MAVLink endpoint per vehicle."""

    def __init__(self, session: zenoh.Session, swarm: str, scenario_path, overrides: list[str], ports: list[int],
                 clock: str, command_age_limit: float):
        s = load_scenario(scenario_path, overrides)
        self.scenario = s
        self.session = session
        self.swarm = swarm
        self.ids = tuple(a.id for a in agents_in_order(s))
        self.n, self.m = s.n, s.m
        self.period = s.control_period
        self.period_ms = int(round(self.period * 1000))
        self.clock = clock
        self.age_limit = command_age_limit
        self.late_ticks = math.ceil(command_age_limit / self.period - 1e-9)  # ticks a command may lag its vehicle
        self.reach = None if s.interagent is None or not s.interagent.enabled else 2.0 * s.interagent.sensing_radius
        self.links = {i: MavlinkUdp(GCS_SYSTEM, GCS_COMPONENT, peer=("127.0.0.1", p)) for i, p in zip(self.ids, ports)}
        self.send_locks = {i: threading.Lock() for i in self.ids}
        self.telemetry_pubs = {i: session.declare_publisher(telemetry_key(swarm, i), reliability=zenoh.Reliability.BEST_EFFORT)
                               for i in self.ids}  # best effort: over a UDP link where the session has one
        self.stats_pub = session.declare_publisher(gateway_stats_key(swarm))
        self.stats_at = time.monotonic()
        self.index = {i: a for a, i in enumerate(self.ids)}
        self.id_array = np.array(self.ids, dtype=int)
        self.nobody = SensedAgents.nobody(self.n)
        self.latest: dict[int, TelemetryMsg] = {}
        self.positions = np.full((len(self.ids), self.n), np.nan)
        self.velocities = np.zeros((len(self.ids), self.n))
        self.margins = np.zeros(len(self.ids))  # how far from its position a dead-reckoned vehicle can be (m)
        self.by_tick: dict[int, dict[int, TelemetryMsg]] = defaultdict(dict)
        self.last_command = {i: time.monotonic() for i in self.ids}
        self.newest_command = {i: -1 for i in self.ids}  # tick of each vehicle's newest forwarded command
        self.held = {i: False for i in self.ids}
        self.rejected: Counter[str] = Counter()
        self.counts: Counter[str] = Counter()
        self.stop = threading.Event()
        self.command_ids = {command_key(swarm, i): i for i in self.ids}
        # one subscriber for every vehicle's commands, run on Zenoh's own thread (no Python thread
        # to wake per command): it only decodes and sends a datagram
        self.subscribers = [session.declare_subscriber(command_key(swarm, "*"),
                                                       zenoh.handlers.Callback(self._on_command, indirect=False))]
        self.token = session.liveliness().declare_token(alive_key(swarm, "gateway", 0))
        self.silences = [_silence(f) for f in s.faults if isinstance(f, VehicleSilentSpec)]
        if clock == "wallclock":  # a vehicle_silent injected into the running swarm (swarm fault), before or now
            self.subscribers.append(session.declare_subscriber(live_fault_key(swarm), self._on_live_fault))
            for reply in session.get(live_fault_key(swarm), timeout=1.0):
                if reply.ok is not None:
                    self._on_live_fault(reply.ok)

    def _on_live_fault(self, sample: zenoh.Sample) -> None:
        try:
            fault = decode_fault(bytes(sample.payload))
        except Rejected as err:
            self.rejected[err.reason] += 1
            return
        if isinstance(fault, VehicleSilentSpec) and fault.vehicle in self.index:
            self.silences.append(_silence(fault))
            self.counts["live_faults"] += 1

    def _silenced(self, vid: int, t: float) -> bool:
        """Whether a ``vehicle_silent`` fault keeps vehicle ``vid``'s report of flight time t (s) from
        the gateway (counted as ``fault_silenced``): as though its telemetry link were lost."""
        if self.silences and any(v == vid and start <= t < end for v, start, end in self.silences):
            self.counts["fault_silenced"] += 1
            return True
        return False

    def _send(self, vid: int, msg_factory) -> None:
        link = self.links[vid]
        with self.send_locks[vid]:
            link.send(msg_factory(link))

    def _setpoint(self, vid: int, stamp_ms: int, u: np.ndarray) -> None:
        vx, vy, vz = three(u)
        self._send(vid, lambda link: link.mav.set_position_target_local_ned_encode(
            stamp_ms, vid, 1, 1, VELOCITY_ONLY_MASK, 0.0, 0.0, 0.0, vx, vy, vz, 0.0, 0.0, 0.0, 0.0, 0.0))

    def _hold(self, vid: int, stamp_ms: int, position: np.ndarray) -> None:
        """A position-only setpoint: hold vehicle ``vid`` at ``position`` (m)."""
        x, y, z = three(position)
        self._send(vid, lambda link: link.mav.set_position_target_local_ned_encode(
            stamp_ms, vid, 1, 1, POSITION_ONLY_MASK, x, y, z, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))

    def _on_command(self, sample: zenoh.Sample) -> None:
        keep_thread_state()  # runs on Zenoh's thread: one Python thread state for all commands
        vid = self.command_ids.get(str(sample.key_expr))
        try:
            if vid is None:
                raise Rejected("unknown_vehicle")
            cmd = decode_command(bytes(sample.payload), vid, self.m)
            if not (np.abs(cmd.u) <= FLOAT32_MAX).all():
                raise Rejected("out_of_range")
            latest = self.latest.get(vid)  # a command's tick may be FUTURE_TICKS past its vehicle's newest report
            check_tick(cmd.k, self.newest_command[vid], -1 if latest is None else latest.k + FUTURE_TICKS)
            if self.clock == "wallclock" and latest is not None and latest.k - cmd.k > self.late_ticks:
                raise Rejected("late")
        except Rejected as err:
            self.rejected[err.reason] += 1
            return
        self.newest_command[vid] = cmd.k
        self.last_command[vid] = time.monotonic()
        self.held[vid] = False
        try:
            self._setpoint(vid, cmd.k * self.period_ms, cmd.u)
        except OSError:  # a full or closed socket must not raise into Zenoh's thread
            self.counts["setpoint_send_failed"] += 1
            return
        self.counts["commands"] += 1

    def _publish(self, tels: list[TelemetryMsg], positions: np.ndarray | None = None,
                 velocities: np.ndarray | None = None, margins: np.ndarray | None = None) -> None:
        """Publish each of ``tels`` with the vehicles within reach of it.

        Parameters
        ----------
        tels : list of TelemetryMsg
            Reports of distinct vehicles.
        positions, velocities : ndarray, shape (N, n), optional
            Every vehicle's newest position (m, NaN if never heard from) and velocity (m/s), in id
            order; None when the swarm does not sense (no vehicles in reach are added).
        margins : ndarray, shape (N,), optional
            How far from that position each can be (m; a dead-reckoned one); zeros when not given.
        """
        if positions is not None and velocities is not None and self.reach is not None and tels:
            rows = np.array([self.index[tel.id] for tel in tels])
            gap = positions[rows, None, :] - positions[None, :, :]  # (len(tels), N, n), all pairs at once
            near = (gap * gap).sum(axis=2) <= self.reach**2  # False for vehicles not heard from (NaN), silently
            near[np.arange(len(tels)), rows] = False
            for tel, row in zip(tels, near):
                tel.others = SensedAgents(self.id_array[row], positions[row], velocities[row],
                                          None if margins is None else margins[row])
        for tel in tels:
            self.telemetry_pubs[tel.id].put(encode_telemetry(tel))
        self.counts["telemetry"] += len(tels)

    def _telemetry_of(self, vid: int, msg) -> TelemetryMsg:
        """Vehicle ``vid``'s LOCAL_POSITION_NED as telemetry (no vehicles in reach yet); kept as its latest."""
        k = int(msg.time_boot_ms) // self.period_ms
        tel = TelemetryMsg(vid, k, k * self.period, np.array([msg.x, msg.y, msg.z][: self.n], dtype=float),
                           np.array([msg.vx, msg.vy, msg.vz][: self.n], dtype=float), self.nobody)
        self.latest[vid] = tel
        return tel

    def _on_reports(self, reports: list[tuple[int, Any]]) -> None:
        """Publish a batch of (vehicle id, LOCAL_POSITION_NED) as telemetry.

        In lockstep, tick k goes out once every vehicle has reported it. In wall clock, every
        vehicle's position of the batch is taken in before any goes out, so each vehicle's
        neighbours in reach are the newest the gateway holds.
        """
        tels = [self._telemetry_of(vid, msg) for vid, msg in reports]
        if self.reach is None:
            self._publish(tels)
        elif self.clock == "lockstep":
            for tel in tels:
                tick = self.by_tick[tel.k]
                tick[tel.id] = tel
                if len(tick) == len(self.ids):
                    positions = np.array([tick[i].x for i in self.ids])
                    velocities = np.array([tick[i].v for i in self.ids])
                    self._publish([tick[i] for i in self.ids], positions, velocities)
                    for old in [t for t in self.by_tick if t <= tel.k]:
                        del self.by_tick[old]
        else:
            for tel in tels:
                a = self.index[tel.id]
                self.positions[a], self.velocities[a] = tel.x, tel.v
            self._publish(tels, self.positions, self.velocities)

    def _watchdog(self) -> None:
        """Wall clock: hold the vehicles whose command is older than the age limit where they last
        reported (nothing for one that never reported: the plant holds it after its own timeout)."""
        now = time.monotonic()
        for vid in self.ids:
            latest = self.latest.get(vid)
            if not self.held[vid] and now - self.last_command[vid] > self.age_limit and latest is not None:
                self._hold(vid, latest.k * self.period_ms, latest.x)
                self.held[vid] = True
                self.counts["held_stale_command"] += 1

    def wait_for_agents(self, timeout: float) -> None:
        """Until every agent's liveliness token is visible: only then does the first heartbeat go
        to the vehicles (the bundled plant in lockstep starts on it), so no report is lost."""
        deadline = time.monotonic() + timeout
        missing = set(self.ids)
        while missing and not self.stop.is_set():
            for reply in self.session.liveliness().get(alive_key(self.swarm, "agent", "*"), timeout=1.0):
                if reply.ok is not None:
                    missing.discard(alive_of_key(str(reply.ok.key_expr), "agent"))
            if missing and time.monotonic() > deadline:
                raise TimeoutError(f"agents {sorted(missing)} did not come up")
            if missing:
                time.sleep(0.05)

    def _reports(self, received: list[tuple[int, float, Any]]) -> list[tuple[int, Any]]:
        """(vehicle id, LOCAL_POSITION_NED) of ``received``; a report with a NaN or infinite position
        or velocity is dropped and counted (``not_finite``), so it neither reaches an agent nor
        supersedes a good one; nor does the report of a vehicle a fault silences."""
        out = []
        for vid, _, msg in received:
            if msg.get_type() != "LOCAL_POSITION_NED" or self._silenced(vid, msg.time_boot_ms / 1000.0):
                continue
            if all(map(math.isfinite, (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz))):
                out.append((vid, msg))
            else:
                self.rejected["not_finite"] += 1
        return out

    def rejections(self) -> Counter[str]:
        """Everything rejected so far, by reason: messages, and datagrams from strangers."""
        strangers = Counter({"stranger_datagram": sum(link.strangers for link in self.links.values())})
        return +(self.rejected + strangers)

    def publish_stats(self, now: float | None = None) -> None:
        """Publish the counters if ``STATS_PERIOD`` has passed since the last time (None: now, whatever)."""
        if now is not None and now - self.stats_at < STATS_PERIOD:
            return
        self.stats_at = time.monotonic()
        self.stats_pub.put(encode_stats(StatsMsg(0, {**self.counts, "messages_rejected": dict(self.rejections())})))

    def run(self) -> None:
        last_hb = -HEARTBEAT_PERIOD
        poller = EndpointPoller(self.links)
        try:
            while not self.stop.is_set():
                now = time.monotonic()
                self.publish_stats(now)
                if now - last_hb >= HEARTBEAT_PERIOD:
                    last_hb = now
                    for vid in self.ids:
                        self._send(vid, lambda link: heartbeat_message(link.mav, vehicle=False))
                if self.clock == "lockstep":  # the plant waits for every tick: nothing queues, every report counts
                    reports = self._reports(poller.receive(0.01))
                else:
                    reports, superseded = newest_reports(self._reports(poller.receive(0.01, passes=DRAIN_PASSES)))
                    self.counts["telemetry_superseded"] += superseded
                self._on_reports(reports)
                if self.clock == "wallclock":
                    self._watchdog()
        finally:
            poller.close()

    def close(self) -> None:
        self.publish_stats()
        for sub in self.subscribers:
            sub.undeclare()
        self.token.undeclare()
        for link in self.links.values():
            link.close()
