"""``swarm sim``: simulate a scenario and write metrics.json, timeseries.npz and the plots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

import numpy as np

from swarm.assembly import Assembly
from swarm.control.design import reference_equilibrium
from swarm.metrics import compute_metrics
from swarm.outcome import outcome_metrics
from swarm.view.flight_mcap import write_flight_mcap
from swarm.plots import plot_run
from swarm.sim.simulator import SimResult, simulate


def metrics_of(asm: Assembly, result: SimResult) -> dict[str, Any]:
    """metrics.json content for a finished simulation."""
    metrics = compute_metrics(
        result.series, result.final_t, result.final_x, result.monitor.min_h, result.monitor.min_distance,
        {i: c.filter.solves for i, c in result.controllers.items()},
        {i: c.filter.infeasible for i, c in result.controllers.items()},
        result.diverged, reference_equilibrium(asm.design, asm.graph, asm.targets), asm.design.b,
        None if asm.scenario.interagent is None else asm.scenario.interagent.safety_radius,
    )
    series = result.series
    outcome_metrics(asm, np.append(series.t, result.final_t), np.append(series.x, result.final_x[None], axis=0), metrics)
    metrics["commands_clipped"] = sum(c.clipped_commands for c in result.controllers.values())
    metrics["parameter_projections"] = sum(c.projections for c in result.controllers.values())
    metrics["stall_remedies"] = {i: c.stall.stalls for i, c in result.controllers.items() if c.stall is not None}
    links = result.links
    metrics["neighbour_messages"] = {"sent": links.sent, "lost": links.lost, "blocked": links.blocked,
                                     "stale_uses": links.stale_uses}
    metrics["scenario"] = asm.scenario.name
    metrics["law"] = asm.scenario.controller.law
    metrics["wall_time_s"] = result.wall_s
    return metrics


def run_simulation(asm: Assembly, out_dir: Path, progress: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
                   plots: bool = True, mcap: bool = False) -> dict[str, Any]:
    """Simulate and write every artefact into ``out_dir`` (created if needed); returns the metrics.
    ``mcap``: the view of the flight too (``recording.mcap``, :mod:`swarm.view.flight_mcap`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    result = simulate(asm, progress)
    metrics = metrics_of(asm, result)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    result.series.save(out_dir / "timeseries.npz")
    if mcap:
        write_flight_mcap(asm, result.series, out_dir / "recording.mcap")
    if plots:
        plot_run(result.series, asm.barriers, list(asm.graph.edges), out_dir, asm.scenario.name, asm.scenario.controller.law)
    return metrics
