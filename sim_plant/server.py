"""``swarm plant``: the bundled plant served as MAVLink vehicles, one UDP endpoint per vehicle.

Each vehicle sends HEARTBEAT (1 Hz) and LOCAL_POSITION_NED (float32 NED position and velocity,
``time_boot_ms`` = its time) to the address the latest valid datagram came from (a restarted gateway
is heard) and accepts velocity-only SET_POSITION_TARGET_LOCAL_NED (finite ones: a NaN or infinite
component drops the setpoint, counted as ``bad_setpoints`` in plant.json).

The paper's vehicles are unstable with zero input (x' = A x + ... with A > 0), so in wall clock the
plant holds a vehicle in position itself, as an autopilot would (:class:`PositionHold`, its velocity
flown as u = B^+ v): at a position-only setpoint (type_mask ``POSITION_ONLY_MASK``: the gateway's
hold when a vehicle's commands stop) and when no setpoint has come for ``SETPOINT_TIMEOUT_PERIODS``
control periods (the gateway is gone). The next velocity setpoint ends the hold. plant.json lists
when each hold began, of which vehicle and why (``hold_starts``: flight time, id, "gateway" or
"timeout").

Two clocks:

``lockstep``
    Simulated time. At tick k every vehicle reports its state of time t_k; the plant then waits
    until it holds a setpoint stamped t_k for every vehicle and integrates one control period.
    Deterministic, and as fast as the swarm computes.
``wallclock``
    Real time. The plant reports at every control period (as a real or SITL vehicle would) and
    integrates each period at its end with the last setpoint of each vehicle that arrived by then,
    held over the period (the zero-order hold of ``swarm sim``).

At the end it writes ``plant.json`` with the true final state and the minima of every barrier and
of the inter-agent distance over every integration step (the truth the run's metrics use), and in
wall clock whether the plant kept real time (:func:`lateness_summary`): a report sent late leaves
the agents less of the period, and one sent more than a period late arrives with the next, so every
agent misses a tick at once. Of the chain latencies and the report lateness it keeps the latest
``HISTORY`` samples, so that a long run's memory stays bounded.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Sequence

import numpy as np

from swarm.assembly import Assembly
from swarm.mavlink_udp import (DRAIN_PASSES, POSITION_ONLY_MASK, VELOCITY_ONLY_MASK, EndpointPoller, MavlinkUdp,
                               heartbeat, three)
from swarm.sim.safety_monitor import SafetyMonitor
from sim_plant.integrator import integrate_held
from sim_plant.position_hold import PositionHold
from sim_plant.telemetry import measure

HEARTBEAT_PERIOD = 1.0
LOCKSTEP_TIMEOUT = 30.0
STARTUP_TIMEOUT = 180.0
RESEND_AFTER = 1.0
HISTORY = 30_000  # latest samples of chain latency and report lateness kept: a long run's memory is bounded
SETPOINT_TIMEOUT_PERIODS = 5  # control periods without a setpoint after which a wall-clock vehicle holds
HOLD_GAIN, HOLD_INTEGRAL_GAIN = 15.0, 20.0  # 1/s, 1/s^2: stiff and stable for the paper's plant (sim_plant.position_hold)


def lateness_summary(lateness_s: Sequence[float], period: float) -> dict[str, float | int] | None:
    """How late the wall-clock reports went out, or None when there were none (lockstep).

    Parameters
    ----------
    lateness_s : sequence of float
        For each period (the latest ``HISTORY``), the time from its scheduled end to the moment its last vehicle's report
        was sent (s): the plant's wake-up delay plus its own integration and sending.
    period : float
        Control period (s).

    Returns
    -------
    dict
        ``p50``, ``p99`` and ``max`` (ms), ``behind`` (the periods whose reports went out more than
        one period late) and ``periods`` (how many it covers).
    """
    if not lateness_s:
        return None
    ms = np.asarray(lateness_s) * 1e3
    return {"p50": round(float(np.percentile(ms, 50)), 3), "p99": round(float(np.percentile(ms, 99)), 3),
            "max": round(float(ms.max()), 3), "behind": int((ms > period * 1e3).sum()), "periods": int(ms.size)}


class VehicleServer:
    """The plant of a whole scenario behind one MAVLink endpoint per vehicle."""

    def __init__(self, asm: Assembly, ports: list[int]):
        s = asm.scenario
        if s.n > 3 or s.m > 3:
            raise ValueError("MAVLink vehicles carry at most 3 axes: n and m must be <= 3")
        self.asm = asm
        self.ids = asm.ids
        self.period = s.control_period
        self.period_ms = int(round(self.period * 1000))
        if abs(self.period_ms / 1000 - self.period) > 1e-12 or self.period_ms < 1:
            raise ValueError("a networked run needs a control period that is a whole number of milliseconds")
        self.dt = s.simulation.dt
        self.substeps = int(round(self.period / self.dt))
        self.ticks = int(round(s.simulation.duration / self.period))
        self.endpoints = {i: self._open_endpoint(i, p) for i, p in zip(self.ids, ports)}
        self.poller = EndpointPoller(self.endpoints)
        self.state = asm.plant.initial_state(asm.x0)
        self.x = asm.plant.measured(self.state).copy()
        self.x_prev = self.x.copy()
        self.monitor = SafetyMonitor(asm.barriers, len(self.ids))
        self.monitor.observe(self.x[None])
        self.u = np.zeros((len(self.ids), s.m))
        self.t = 0.0
        self.k = 0
        self.stop = threading.Event()
        self._last_heartbeat = -HEARTBEAT_PERIOD
        self._sent_at: dict[int, float] = {}
        self.chain_latency_s: deque[float] = deque(maxlen=HISTORY)
        self.bad_setpoints = 0  # velocity setpoints with a NaN or infinite component, dropped
        self.holds = {i: PositionHold(HOLD_GAIN, HOLD_INTEGRAL_GAIN) for i in self.ids}
        self.held_periods = 0  # vehicle-periods flown on a position hold
        self.hold_starts: deque[tuple[float, int, str]] = deque(maxlen=HISTORY)  # (t, vehicle, "gateway" | "timeout")
        self.b = asm.design.b  # v = B u
        self.b_pinv = np.linalg.pinv(self.b)  # u = B^+ v for a hold's velocity v
        self.index = {i: a for a, i in enumerate(self.ids)}
        self.report_lateness_s: deque[float] = deque(maxlen=HISTORY)

    def _open_endpoint(self, vid: int, port: int) -> MavlinkUdp:
        """Vehicle vid's endpoint, bound to ``port`` on loopback (answers the latest sender it hears)."""
        return MavlinkUdp(vid, 1, bind=("127.0.0.1", port), follow_sender=True)

    def _heartbeats(self) -> None:
        now = time.monotonic()
        if now - self._last_heartbeat >= HEARTBEAT_PERIOD:
            self._last_heartbeat = now
            for ep in self.endpoints.values():
                heartbeat(ep, vehicle=True)

    def _report(self) -> None:
        reported, velocity = measure(self.x, self.x_prev, self.period)
        stamp = self.k * self.period_ms
        self._sent_at.setdefault(stamp, time.time())
        for old in [s for s in self._sent_at if s < stamp - 50 * self.period_ms]:
            del self._sent_at[old]
        for a, i in enumerate(self.ids):
            ep = self.endpoints[i]
            ep.send(ep.mav.local_position_ned_encode(stamp, *three(reported[a]), *three(velocity[a])))

    def _setpoints(self, timeout: float) -> dict[int, tuple[int, np.ndarray]]:
        """Velocity setpoints received within ``timeout``: id -> (time_boot_ms, u), the last of each vehicle
        (up to ``DRAIN_PASSES`` datagrams each: the newest wins even after a long stall)."""
        got: dict[int, tuple[int, np.ndarray]] = {}
        m = self.asm.scenario.m
        for vid, arrival, msg in self.poller.receive(timeout, passes=DRAIN_PASSES):
            if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and msg.type_mask == POSITION_ONLY_MASK:
                point = np.array([msg.x, msg.y, msg.z][:m], dtype=float)
                if np.isfinite(point).all():
                    if not self.holds[vid].holding:
                        self.hold_starts.append((round(self.t, 3), vid, "gateway"))
                    self.holds[vid].hold(point)
                    got.pop(vid, None)  # the hold came after any velocity setpoint of the period
                else:
                    self.bad_setpoints += 1
            elif msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and msg.type_mask == VELOCITY_ONLY_MASK:
                u = np.array([msg.vx, msg.vy, msg.vz][:m], dtype=float)
                if not np.isfinite(u).all():  # MAVLink floats can be NaN: it must not reach the integrator
                    self.bad_setpoints += 1
                    continue
                stamp = int(msg.time_boot_ms)
                got[vid] = (stamp, u)
                if stamp in self._sent_at:  # telemetry out -> this vehicle's command in (kernel arrival time)
                    self.chain_latency_s.append(arrival - self._sent_at[stamp])
        return got

    def _integrate_period(self) -> None:
        self.x_prev = self.x.copy()
        self.state, path = integrate_held(self.asm.plant, self.t, self.state, self.u, self.dt, self.substeps)
        self.monitor.observe(path)
        self.x = path[-1]  # the measured positions at the period's end (path is a fresh array)
        self.k += 1
        self.t = self.k * self.period

    def wait_for_controllers(self) -> None:
        """Until every endpoint has heard from its controlling component (so it knows where to send)."""
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while any(ep.peer is None for ep in self.endpoints.values()):
            if self.stop.is_set() or time.monotonic() > deadline:
                raise TimeoutError("no gateway connected to every vehicle")
            self._heartbeats()
            for _, ep in self.poller.wait(0.05):
                ep.receive()
        print("plant: every vehicle has its gateway: flying", flush=True)

    def run_lockstep(self) -> None:
        """Report, wait for every setpoint of this tick, integrate; until the duration."""
        self.wait_for_controllers()
        while self.k < self.ticks and not self.stop.is_set():
            self._report()
            stamp = self.k * self.period_ms
            pending = set(self.ids)
            deadline = time.monotonic() + LOCKSTEP_TIMEOUT
            resend = time.monotonic() + RESEND_AFTER
            while pending:
                if self.stop.is_set():
                    return
                now = time.monotonic()
                if now > deadline:
                    raise TimeoutError(f"tick {self.k}: no setpoint from vehicles {sorted(pending)}")
                if now > resend:  # a report may have been lost: send this tick's again
                    self._report()
                    resend = now + RESEND_AFTER
                self._heartbeats()
                for vid, (ms, u) in self._setpoints(0.1).items():
                    if ms == stamp:
                        self.u[self.index[vid]] = u
                        pending.discard(vid)
            self._integrate_period()
        self._report()

    def run_wallclock(self) -> None:
        """Integrate in real time, reporting every period.

        Each period is integrated at its end with the setpoints that arrived during it (the last of
        each vehicle, held from the period's start - the zero-order hold of ``swarm sim``), so the
        plant sleeps until then and reads every socket once per period.
        """
        self.wait_for_controllers()
        start = time.monotonic()
        last_setpoint = {i: start for i in self.ids}
        self._report()
        while self.k < self.ticks and not self.stop.is_set():
            self._heartbeats()
            time.sleep(max(0.0, start + (self.k + 1) * self.period - time.monotonic()))
            now = time.monotonic()
            got = self._setpoints(0.0)
            for a, vid in enumerate(self.ids):
                hold = self.holds[vid]
                if vid in got:
                    hold.release()
                    self.u[a] = got[vid][1]
                    last_setpoint[vid] = now
                elif hold.holding or now - last_setpoint[vid] > SETPOINT_TIMEOUT_PERIODS * self.period:
                    if not hold.holding:
                        self.hold_starts.append((round(self.t, 3), vid, "timeout"))
                    self.u[a] = self.b_pinv @ hold.velocity(self.x[a], self.period)
                    self.held_periods += 1
            self._integrate_period()
            self._report()
            self.report_lateness_s.append(time.monotonic() - (start + self.k * self.period))

    def truth(self) -> dict:
        """plant.json content."""
        ids = [str(i) for i in self.ids]
        return {
            "final_t": self.t, "ticks": self.k,
            "final_x": {i: [float(v) for v in self.x[a]] for a, i in enumerate(ids)},
            "min_h": {i: [float(v) for v in self.monitor.min_h[a]] for a, i in enumerate(ids)},
            "min_distance": float(self.monitor.min_distance) if np.isfinite(self.monitor.min_distance) else None,
            "bad_datagrams": sum(ep.bad_datagrams for ep in self.endpoints.values()),
            "bad_setpoints": self.bad_setpoints,
            "held_periods": self.held_periods,
            "hold_starts": [list(h) for h in self.hold_starts],
            "chain_latency_ms": [round(v * 1e3, 4) for v in self.chain_latency_s],
            "report_lateness_ms": lateness_summary(self.report_lateness_s, self.period),
        }

    def close(self) -> None:
        self.poller.close()
        for ep in self.endpoints.values():
            ep.close()
