"""The gateway for vehicles flown through an autopilot (SITL, real vehicles, the plant's emulation).

Every vehicle runs its flight sequence (:class:`gateway.vehicle.Vehicle`) on its own thread. When
every vehicle is airborne and every agent is up, the swarm's flight clock starts: at tick k (time
k T from that moment, T the control period) the gateway publishes each flying vehicle's newest
report in the swarm frame as ``vehicle/i/telemetry`` of tick k, with the vehicles in reach when
the swarm senses. Ticks come from this clock, never from a vehicle's ``time_boot_ms``, so a vehicle
that booted minutes earlier reports the same ticks as one that booted now. After the flight's last
tick, on SIGTERM / Ctrl-C, or for a vehicle whose agent is gone for longer than
``vehicles.agent_lost_land_after``, the vehicles land; the gateway exits once all are down.

Each vehicle's phase goes out on ``vehicle/i/status`` at every change and once a second.
"""

from __future__ import annotations

import threading
import time
from collections import Counter

import numpy as np
import zenoh

from gateway.autopilots import autopilot_named
from gateway.bridge import Gateway
from gateway.vehicle import Vehicle
from swarm.assembly import agents_in_order
from swarm.wire import TelemetryMsg, VehicleStatusMsg, alive_key, alive_of_key, encode_status, status_key

END_GRACE = 1.0  # s after the last tick for the agents' last commands
STATUS_PERIOD = 1.0
STALE_REPORT_PERIODS = 3  # a report older than this many control periods is not sent as a tick's


class FlightError(RuntimeError):
    """The swarm could not take off (a vehicle's sequence failed)."""


class FlightGateway(Gateway):
    """Zenoh side of :class:`gateway.bridge.Gateway`, with vehicles flown through their autopilots.

    Parameters
    ----------
    links : list of str
        One pymavlink connection string per vehicle, in id order.
    """

    def __init__(self, session: zenoh.Session, swarm: str, scenario_path, overrides: list[str], links: list[str],
                 command_age_limit: float):
        super().__init__(session, swarm, scenario_path, overrides, [], "wallclock", command_age_limit)
        s = self.scenario
        v = s.vehicles
        if len(links) != len(self.ids):
            raise ValueError(f"{len(self.ids)} vehicles need {len(self.ids)} links, got {len(links)}")
        self.started = time.monotonic()
        self.print_lock = threading.Lock()
        self.ticks = int(round(s.simulation.duration / self.period))
        self.vehicles = {
            a.id: Vehicle(a.id, url, autopilot_named(v.autopilot_of(a)), v.sysid_of(a), v.altitude_of(a),
                          v.origin.point(), self.period, command_age_limit, v.heartbeat_timeout, v.anchor_setpoints,
                          self._on_status)
            for a, url in zip(agents_in_order(s), links)}
        self.land_after = v.agent_lost_land_after
        self.landing_timeout = v.landing_timeout
        self.status_pubs = {i: session.declare_publisher(status_key(swarm, i)) for i in self.ids}
        self.subscribers.append(session.liveliness().declare_subscriber(
            alive_key(swarm, "agent", "*"), zenoh.handlers.Callback(self._on_agent), history=True))

    def _on_status(self, vid: int, phase: str, detail: str) -> None:
        line = f"{time.monotonic() - self.started:7.2f} s  vehicle {vid}: {phase}" + (f" ({detail})" if detail else "")
        with self.print_lock:  # vehicles report from their own threads
            print(line, flush=True)
        self._put_status(vid)

    def _put_status(self, vid: int) -> None:
        vehicle = self.vehicles[vid]
        self.status_pubs[vid].put(encode_status(VehicleStatusMsg(vid, time.monotonic() - self.started, vehicle.phase,
                                                                 vehicle.detail)))

    def _on_agent(self, sample: zenoh.Sample) -> None:
        vid = alive_of_key(str(sample.key_expr), "agent")
        if vid in self.vehicles:
            self.vehicles[vid].agent_gone(sample.kind == zenoh.SampleKind.DELETE)

    def _setpoint(self, vid: int, stamp_ms: int, u: np.ndarray) -> None:
        if not self.vehicles[vid].command(u):
            self.counts["commands_not_flying"] += 1

    def fly(self, startup_timeout: float) -> None:
        """Take off, fly the formation for the scenario's duration, land; return once every vehicle is down.

        Raises
        ------
        FlightError
            A vehicle failed before the formation (its status and the gateway's log say why); the
            others have landed.
        """
        for vehicle in self.vehicles.values():
            vehicle.start()
        try:
            self._await_airborne(startup_timeout)
            self.wait_for_agents(startup_timeout)
            self._formation()
        finally:
            self._land_all("end of the flight" if not self.stop.is_set() else "stopped")

    def _await_airborne(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        last_status = time.monotonic()
        while not self.stop.is_set():
            phases = {vid: v.phase for vid, v in self.vehicles.items()}
            failed = [v for v in self.vehicles.values() if v.phase == "failed" or (v.done and v.phase != "airborne")]
            if failed:
                raise FlightError("; ".join(f"vehicle {v.id} {v.phase}: {v.detail}" for v in failed))
            if all(p == "airborne" for p in phases.values()):
                return
            if time.monotonic() > deadline:
                raise FlightError(f"not every vehicle airborne within {timeout:g} s: {phases}")
            if time.monotonic() - last_status >= STATUS_PERIOD:
                last_status = time.monotonic()
                for vid in self.ids:
                    self._put_status(vid)
            time.sleep(0.05)

    def _formation(self) -> None:
        """The flight clock: publish tick k at k T from its start, until the last tick."""
        start = time.monotonic()
        for vehicle in self.vehicles.values():
            vehicle.begin_formation()
        last_status, k = start, 0
        while k < self.ticks and not self.stop.is_set():
            time.sleep(max(0.0, start + k * self.period - time.monotonic()))
            now = time.monotonic()
            behind = int((now - start) / self.period)
            if behind > k:  # the gateway woke too late for some ticks: they are skipped, not sent late
                self.counts["ticks_skipped"] += behind - k
                k = behind
            self._publish_tick(k, now)
            self.publish_stats(now)
            if now - last_status >= STATUS_PERIOD:
                last_status = now
                for vid, vehicle in self.vehicles.items():
                    self._put_status(vid)
                    if vehicle.agent_gone_at is not None and now - vehicle.agent_gone_at > self.land_after:
                        vehicle.land(f"its agent has been gone for {self.land_after:g} s")
            k += 1
        self.stop.wait(END_GRACE)

    def _publish_tick(self, k: int, now: float) -> None:
        """Each flying vehicle's newest report as tick k's telemetry (none from a lost vehicle, nor a stale
        report); the vehicles in reach of each come from every vehicle's report, a stale one dead-reckoned
        (:meth:`gateway.vehicle.Vehicle.reckoned`)."""
        tels = []
        for a, vid in enumerate(self.ids):
            vehicle = self.vehicles[vid]
            report = vehicle.report
            if report is None:
                continue
            stale = now - report.at > STALE_REPORT_PERIODS * self.period or self._silenced(vid, k * self.period)
            # the others sense it even when its report is not sent: a silent one where its autopilot takes it
            self.positions[a], self.velocities[a], self.margins[a] = \
                vehicle.reckoned(now) if stale else (report.x, report.v, 0.0)
            if vehicle.phase not in ("formation", "holding"):
                continue
            if stale:
                self.counts["stale_reports"] += 1
                continue
            tel = TelemetryMsg(vid, k, k * self.period, report.x.copy(), report.v.copy(), self.nobody)
            self.latest[vid] = tel
            tels.append(tel)
        self._publish(tels, self.positions, self.velocities, self.margins)

    def _land_all(self, reason: str) -> None:
        for vehicle in self.vehicles.values():
            vehicle.land(reason)
        deadline = time.monotonic() + self.landing_timeout
        last_status = time.monotonic()
        while not all(v.done for v in self.vehicles.values()) and time.monotonic() < deadline:
            time.sleep(0.1)
            if time.monotonic() - last_status >= STATUS_PERIOD:
                last_status = time.monotonic()
                for vid in self.ids:
                    self._put_status(vid)
        for vehicle in self.vehicles.values():
            vehicle.stop()
            vehicle.join(2.0)
        for vid in self.ids:
            self._put_status(vid)

    def rejections(self) -> Counter[str]:
        """Everything rejected so far, by reason: messages, and what the autopilots' links dropped."""
        links = [v.link for v in self.vehicles.values() if v.link is not None]
        return super().rejections() + Counter({"bad_data": sum(link.bad_data for link in links),
                                               "foreign_system": sum(link.foreign for link in links),
                                               "unknown_message": sum(link.unknown for link in links)})

    def close(self) -> None:
        self.counts["boot_text"] = sum(v.link.boot_text for v in self.vehicles.values() if v.link is not None)
        self.counts += Counter()
        self.publish_stats()
        for sub in self.subscribers:
            sub.undeclare()
        self.token.undeclare()
