"""``swarm plant`` for vehicles flown through an autopilot: the bundled plant behind emulated autopilots.

Each vehicle's endpoint speaks its firmware's protocol (:mod:`sim_plant.autopilot_emulation`) and
answers the address the latest datagram came from, as an autopilot answers its ground station. The
plant runs in real time until it is stopped, as a vehicle does: every control period it takes in
the datagrams that arrived, integrates the period with each vehicle's velocity held (a vehicle on
the ground stays where it is) and sends each vehicle's messages of the period. plant.json (written
when it stops) holds the truth as for the paper's plant: minima over every integration step.
"""

from __future__ import annotations

import time

import numpy as np

from sim_plant.autopilot_emulation import FIRMWARES, EmulatedAutopilot, EmulationFaults
from sim_plant.integrator import integrate_held
from sim_plant.server import VehicleServer
from swarm.assembly import Assembly, agents_in_order
from swarm.mavlink_udp import DRAIN_PASSES, MavlinkUdp

BOOT_AGE_S = 60.0  # vehicle k (0-based, id order) booted (k + 1) times this long before the plant started


class EmulatedVehicleServer(VehicleServer):
    """The scenario's plant, each vehicle behind an emulated ArduPilot or PX4."""

    def __init__(self, asm: Assembly, ports: list[int]):
        s = asm.scenario
        v = s.vehicles
        emu = v.emulation
        faults = EmulationFaults(frozenset(emu.refuse_arming), frozenset(emu.refuse_mode), frozenset(emu.wrong_sysid),
                                 frozenset(emu.garbage), {int(k): after for k, after in emu.silent_after.items()})
        self.garbage = frozenset(emu.garbage)
        self.rng = np.random.default_rng(0)
        self.pilots = {a.id: EmulatedAutopilot(a.id, FIRMWARES[v.autopilot_of(a)], np.asarray(a.x0, dtype=float),
                                               v.origin.point(), BOOT_AGE_S * (k + 1), v.estimator_delay, faults,
                                               s.control_period)
                       for k, a in enumerate(agents_in_order(s))}
        super().__init__(asm, ports)

    def _open_endpoint(self, vid: int, port: int) -> MavlinkUdp:
        return MavlinkUdp(self.pilots[vid].system_id, 1, bind=("127.0.0.1", port), follow_sender=True)

    def run(self) -> None:
        """Serve until stopped."""
        start = time.monotonic()
        index = {i: a for a, i in enumerate(self.ids)}
        while not self.stop.is_set():
            time.sleep(max(0.0, start + (self.k + 1) * self.period - time.monotonic()))
            now = time.monotonic() - start
            for vid, _, msg in self.poller.receive(0.0, passes=DRAIN_PASSES):
                ep = self.endpoints[vid]
                for reply in self.pilots[vid].handle(msg, now, ep.mav):
                    ep.send(reply)
            for vid, pilot in self.pilots.items():
                self.u[index[vid]] = pilot.horizontal_command(now, self.x[index[vid]])
            self._integrate_period()
            velocity = (self.x - self.x_prev) / self.period
            for vid, pilot in self.pilots.items():
                pilot.step_vertical(self.period, now)
                ep, a = self.endpoints[vid], index[vid]
                for msg in pilot.telemetry(now, self.x[a], velocity[a], ep.mav):
                    ep.send(msg)
                if vid in self.garbage and ep.peer is not None:  # the garbage fault: random bytes on the link
                    ep.sock.sendto(self.rng.integers(0, 256, int(self.rng.integers(1, 300)), dtype=np.uint8).tobytes(),
                                   ep.peer)
            self.report_lateness_s.append(time.monotonic() - (start + self.k * self.period))

    def _integrate_period(self) -> None:
        """One period of the plant with the held velocities; a vehicle on the ground keeps its position."""
        grounded = np.array([self.pilots[i].grounded for i in self.ids])
        self.x_prev = self.x.copy()
        self.state, path = integrate_held(self.asm.plant, self.t, self.state, self.u, self.dt, self.substeps)
        if grounded.any():
            path[:, grounded] = self.x_prev[grounded]
            self.state[grounded] = self.asm.plant.initial_state(self.x_prev[grounded])
        self.monitor.observe(path)
        self.x = path[-1]
        self.k += 1
        self.t = self.k * self.period

    def truth(self) -> dict:
        out = super().truth()
        out["bad_setpoints"] = sum(p.rejected_setpoints for p in self.pilots.values())
        return out
