"""Single-process simulation: RK4 plant at dt, every agent's controller at its period with zero-order hold.

Own telemetry (x_i) is sampled at each control tick and the command u_i is held until the next;
both pass through the MAVLink rounding of :mod:`sim_plant.telemetry` (float32), as in a networked run.
Neighbour data goes through :class:`~swarm.sim.network.NeighbourNetwork` (default: one control
period late, no loss, as in the networked runtime).  Other agents' reported positions and velocities
(every agent, not only neighbours) are sensed at the same tick, for the inter-agent barrier.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from swarm.assembly import Assembly
from swarm.control.agent_controller import AgentController, NeighbourData
from swarm.control.sensed import SensedAgents
from swarm.control.qp_filter import FilterStatus
from swarm.sim.network import LinkCounters
from swarm.sim.safety_monitor import SafetyMonitor
from swarm.sim.timeseries import STATUS_CODES, TimeSeries
from sim_plant.integrator import integrate_held
from sim_plant.telemetry import measure, setpoint

DIVERGENCE_LIMIT = 1e4


@dataclass
class SimResult:
    """Outcome of a simulation.

    Attributes
    ----------
    series : TimeSeries
    final_x : ndarray, shape (N, n)
        Measured state at the end (m).
    final_t : float
        Time reached (s); less than the duration when the run diverged.
    monitor : SafetyMonitor
        Minima over every plant step.
    diverged : bool
    controllers : dict[int, AgentController]
    links : LinkCounters
    wall_s : float
        Wall-clock time of the loop (s).
    """

    series: TimeSeries
    final_x: np.ndarray
    final_t: float
    monitor: SafetyMonitor
    diverged: bool
    controllers: dict[int, AgentController]
    links: LinkCounters
    wall_s: float


def simulate(asm: Assembly, progress: Callable[[float, np.ndarray, np.ndarray], None] | None = None) -> SimResult:
    """Run the scenario to its duration (or until the state diverges).

    Parameters
    ----------
    asm : Assembly
    progress : callable, optional
        Called as ``progress(t, x, min_h)`` once per simulated second, with the agents' states x (N, n)
        and ``min_h``, each agent's lowest barrier value so far over every plant step (N, L).
    """
    s = asm.scenario
    period, dt = s.control_period, s.simulation.dt
    substeps = int(round(period / dt))
    ticks = int(round(s.simulation.duration / period))
    ids = asm.ids
    controllers = {i: asm.controller(i) for i in ids}
    network = asm.network()
    sensing = s.interagent is not None and s.interagent.enabled
    id_array = np.array(ids, dtype=int)
    q = asm.parameter_columns
    series = TimeSeries.allocate(ids, ticks, s.n, s.m, q, len(asm.barriers), asm.targets)
    monitor = SafetyMonitor(asm.barriers, len(ids))
    plant = asm.plant
    state = plant.initial_state(asm.x0)
    x = plant.measured(state).copy()
    h = monitor.observe(x[None])
    x_prev = x.copy()
    u = np.zeros((len(ids), s.m))
    diverged = False
    next_report = 1.0
    start = time.perf_counter()
    t = 0.0
    k = 0
    for k in range(ticks):
        t = k * period
        reported, velocity = measure(x, x_prev, period)
        sensed = SensedAgents(id_array, reported, velocity) if sensing else None
        outputs = []
        for a, i in enumerate(ids):
            series.theta[k, a] = controllers[i].theta
            out = controllers[i].step(t, reported[a], network.view(t, i), None if sensed is None else sensed.without(i))
            outputs.append(out)
            u[a] = setpoint(out.u)
            series.z[k, a] = out.z
            series.delta[k, a] = out.delta
            series.status[k, a] = STATUS_CODES[out.status.value if isinstance(out.status, FilterStatus) else None]
        for a, i in enumerate(ids):
            network.publish(k, t, i, NeighbourData(reported[a], outputs[a].z, outputs[a].tracking))
        series.t[k], series.x[k], series.u[k], series.h[k] = t, reported, u, h
        x_prev = x.copy()
        state, path = integrate_held(plant, t, state, u, dt, substeps)
        h = monitor.observe(path)
        x = path[-1]  # the measured positions at the period's end (path is a fresh array)
        t = (k + 1) * period
        if not np.all(np.isfinite(x)) or np.abs(x).max() > DIVERGENCE_LIMIT:
            diverged = True
            break
        if progress is not None and t >= next_report:
            progress(t, x, monitor.min_h)
            next_report += 1.0
    wall = time.perf_counter() - start
    return SimResult(series.truncated(k + 1), x, t, monitor, diverged, controllers, network.counters, wall)
