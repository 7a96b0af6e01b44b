"""``swarm compare``: every scenario flown with its own law and with the paper's law, as a table."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

from swarm.assembly import assemble
from swarm.scenario import load_scenario
from swarm.sim.run import metrics_of
from swarm.sim.simulator import simulate


def compare(paths: list[Path], progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Metrics of each scenario under its own law and under :meth:`Scenario.as_paper_law`;
    ``progress`` gets a line before each flight and after it (what, and how long it took)."""
    scenarios = [load_scenario(path) for path in paths]  # every file checked before the first flight
    rows = []
    total = 2 * len(scenarios)
    for scenario in scenarios:
        for label, variant in (("paper", scenario.as_paper_law()), (scenario.controller.law, scenario)):
            if progress is not None:
                progress(f"[{len(rows) + 1}/{total}] {scenario.name}, {label} law: flying "
                         f"{variant.simulation.duration:g} s ...")
            start = time.perf_counter()
            asm = assemble(variant)
            rows.append({"scenario": scenario.name, "law": label, **metrics_of(asm, simulate(asm))})
            if progress is not None:
                progress(f"[{len(rows)}/{total}] {scenario.name}, {label} law: done in {time.perf_counter() - start:.1f} s")
    return rows


def _fmt(value: float | None, digits: int) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """One line per run: safe, the formation reached (or who stalled), min h, min inter-agent distance,
    final error, max command speed."""
    lines = ["| scenario | law | safe | formation | min h | min distance (m) | final error (m) | max command speed (m/s) "
             "| infeasible QPs |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        safe = "diverged" if r["diverged"] else ("yes" if r["safe"] else "**no**")
        stalled = ", ".join(str(s["id"]) for s in r["stalled"])
        formation = "reached" if r["converged"] else (f"**stalled** ({stalled})" if stalled else "not reached")
        lines.append(f"| {r['scenario']} | {r['law']} | {safe} | {formation} | {_fmt(r['min_h'], 3)} "
                     f"| {_fmt(r['min_interagent_distance'], 2)} | {r['final_formation_error']:.3g} "
                     f"| {r['max_command_speed']:.3g} | {r['qp_infeasible']} |")
    return "\n".join(lines)
