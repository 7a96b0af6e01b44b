"""``swarm bench control``: one agent's control step vs a raw PIQP solve, and the full simulation.

The control step is timed by replaying a finished simulation: fresh controllers get exactly the
inputs the simulated ones got (own x at tick k, neighbours' x and z of tick k - 1), so every
step - filter inactive or solving - is timed on realistic data.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import piqp

from swarm.assembly import assemble
from swarm.control.agent_controller import NeighbourData
from swarm.scenario import load_scenario
from swarm.sim.simulator import simulate
from swarm.sim.timeseries import STATUS_CODES

DEFAULT_SCENARIO = Path(__file__).resolve().parents[2] / "deploy" / "scenarios" / "paper" / "ring_adaptive_filter.toml"


def _percentiles(samples_s: list[float] | np.ndarray) -> dict[str, float]:
    arr = np.asarray(samples_s) * 1e6
    return {"p50": float(np.percentile(arr, 50)), "p99": float(np.percentile(arr, 99))}


def bench_piqp(rows: int, n: int, repeats: int, seed: int = 0) -> dict[str, float]:
    """update + solve of a dense PIQP problem the size of one agent's filter (µs)."""
    rng = np.random.default_rng(seed)
    solver = piqp.DenseSolver()
    solver.settings.verbose = False
    g = rng.normal(size=(rows, n))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    solver.setup(P=2.0 * np.eye(n), c=rng.normal(size=n), G=g, h_u=-np.abs(rng.normal(size=rows)))
    samples = []
    for _ in range(repeats):
        c = rng.normal(size=n)
        hu = -0.1 * np.abs(rng.normal(size=rows))
        t0 = time.perf_counter()
        solver.update(c=c, h_u=hu)
        solver.solve()
        samples.append(time.perf_counter() - t0)
    return _percentiles(samples)


def bench_control(scenario: Path = DEFAULT_SCENARIO) -> dict[str, Any]:
    """Run the figures: control step, active-filter steps, PIQP baseline, simulation wall time."""
    asm = assemble(load_scenario(scenario))
    result = simulate(asm)
    series = result.series
    ids = asm.ids
    controllers = {i: asm.controller(i) for i in ids}
    neighbours = {i: asm.graph.neighbours(i) for i in ids}
    index = {i: a for a, i in enumerate(ids)}
    steps, active = [], []
    solved = STATUS_CODES["solved"]
    for k in range(len(series.t)):
        for a, i in enumerate(ids):
            view = {} if k == 0 else {j: NeighbourData(series.x[k - 1, index[j]], series.z[k - 1, index[j]]) for j in neighbours[i]}
            t0 = time.perf_counter()
            controllers[i].step(float(series.t[k]), series.x[k, a], view)
            dt = time.perf_counter() - t0
            steps.append(dt)
            if series.status[k, a] == solved:
                active.append(dt)
    return {
        "control_step_us": _percentiles(steps),
        "control_step_filter_solving_us": _percentiles(active) if active else None,
        "piqp_solve_us": bench_piqp(len(asm.barriers), asm.scenario.n, max(len(active), 2000)),
        "sim_wall_s": result.wall_s,
        "sim_time_s": result.final_t,
        "agents": len(ids),
        "obstacles": len(asm.barriers),
        "control_rate_hz": 1.0 / asm.scenario.control_period,
        "scenario": asm.scenario.name,
    }


def format_report(fig: dict[str, Any]) -> str:
    """Human-readable table of the figures."""
    lines = [f"scenario {fig['scenario']}: {fig['agents']} agents, {fig['obstacles']} obstacles, "
             f"control at {fig['control_rate_hz']:.0f} Hz",
             f"{'':34s}{'p50 (us)':>10s}{'p99 (us)':>10s}"]
    for label, key in (("control step (all)", "control_step_us"), ("control step (filter solving)", "control_step_filter_solving_us"),
                       ("baseline: raw PIQP update+solve", "piqp_solve_us")):
        val = fig[key]
        if val is not None:
            lines.append(f"{label:34s}{val['p50']:10.1f}{val['p99']:10.1f}")
    lines.append(f"simulation: {fig['sim_time_s']:.1f} s simulated in {fig['sim_wall_s']:.2f} s wall "
                 f"({fig['sim_time_s'] / fig['sim_wall_s']:.1f}x real time)")
    return "\n".join(lines)
