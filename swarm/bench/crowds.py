"""``swarm bench crowds``: the success rate of the default law with deadlock resolution on random
crowd scenarios, beside the same scenarios flown with the filter's plain nominal as the baseline.

Each scenario (:mod:`swarm.bench.crowds_scenarios`, fixed by the seed) is simulated once per law
(:data:`DEFAULT_LAWS` unless ``--laws`` picks others), its ``filter.resolution`` set to: on a detected stall, leave the formation
coupling (``stall``), the same and a 1.5 m detour waypoint (``detour``), the detour alone
(``detour-only``); circulation at obstacles and agents (``pairs``), circulation at obstacles only
(``obstacles``); and none (``plain``, the baseline: today's default). Each run is judged by
its metrics: **success** is safe and converged (every agent within the scenario's formation tolerance,
0.1 m, at the end); **unsafe** counts collisions, pairs within the safety radius and divergence (an
agent beyond the authority radius); **stalled** counts runs with an agent stopped short
(``metrics.stalled``). Per size: the success rate, the unsafe and stall counts, the time to formation
(the last agent's ``time_to_formation``; p50 and p90 of the converged runs), the path ratio and the
direction reversals (the worst agent's; p50/p90 over all runs), the runs in which an agent looped
(``metrics.loops``) and the wall time per simulation. The simulations run in parallel, one per core.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from swarm.assembly import assemble
from swarm.bench.crowds_scenarios import crowd_scenario
from swarm.bench.machine import compute_ms
from swarm.scenario import ResolutionSpec
from swarm.sim.run import metrics_of
from swarm.sim.simulator import simulate

LAWS = {"stall": ResolutionSpec(mode="stall"), "detour": ResolutionSpec(mode="stall", detour=1.5),
        "detour-only": ResolutionSpec(mode="stall", decouple=False, detour=1.5),
        "pairs": ResolutionSpec(mode="circulation", pairs=True), "obstacles": ResolutionSpec(mode="circulation"),
        "plain": ResolutionSpec(mode="none")}
DEFAULT_LAWS = ("stall", "plain")  # the default law's resolution beside the baseline


def fly(job: tuple[int, int, int, str]) -> dict[str, Any]:
    """Simulate one scenario ``(seed, size, index)`` with one law's resolution; its judged figures."""
    seed, size, index, law = job
    scenario = crowd_scenario(seed, size, index)
    scenario = scenario.model_copy(update={"filter": scenario.filter.model_copy(update={"resolution": LAWS[law]})})
    asm = assemble(scenario)
    start = time.perf_counter()
    m = metrics_of(asm, simulate(asm))
    formation = list(m["time_to_formation"].values())
    ratios = [v for v in m["path_ratio"].values() if v is not None]
    return {"seed": seed, "size": size, "index": index, "law": law, "name": scenario.name,
            "safe": m["safe"], "converged": m["converged"], "stalled": [s["id"] for s in m["stalled"]],
            "diverged": m["diverged"], "final_error": m["final_formation_error"], "min_h": m["min_h"],
            "min_distance": m["min_interagent_distance"],
            "formation_s": None if None in formation else max(formation),
            "path_ratio": max(ratios) if ratios else None, "reversals": max(m["reversals"].values(), default=0),
            "loops": sum(m["loops"].values()), "remedies": sum(m["stall_remedies"].values()),
            "wall_s": time.perf_counter() - start}


def bench_crowds(seed: int, count: int, sizes: tuple[int, ...], workers: int | None = None,
                 laws: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Fly ``count`` scenarios of each size with every law of ``laws`` (default :data:`DEFAULT_LAWS`;
    any of :data:`LAWS`); the per-run rows and the summary by size and law."""
    laws = DEFAULT_LAWS if laws is None else laws
    unknown = [law for law in laws if law not in LAWS]
    if unknown:
        raise ValueError(f"unknown law(s) {unknown}; known: {', '.join(LAWS)}")
    jobs = [(seed, size, index, law) for size in sizes for index in range(count) for law in laws]
    probe = compute_ms()
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        rows = list(pool.map(fly, jobs))
    summary = {f"{size}/{law}": summarise([r for r in rows if r["size"] == size and r["law"] == law])
               for size in sizes for law in laws}
    return {"seed": seed, "count": count, "sizes": list(sizes), "compute_probe_ms": probe, "summary": summary, "rows": rows}


def _percentiles(values: list[float]) -> list[float | None]:
    return [float(np.percentile(values, q)) for q in (50, 90)] if values else [None, None]


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, counts and percentiles of one size's runs with one law."""
    formation = [r["formation_s"] for r in rows if r["converged"] and r["formation_s"] is not None]
    ratios = [r["path_ratio"] for r in rows if r["path_ratio"] is not None]
    return {"runs": len(rows), "success": sum(r["safe"] and r["converged"] for r in rows) / max(1, len(rows)),
            "unsafe": sum(not r["safe"] for r in rows), "stalled": sum(bool(r["stalled"]) for r in rows),
            "formation_s": _percentiles(formation), "path_ratio": _percentiles(ratios),
            "reversals": _percentiles([r["reversals"] for r in rows]), "looped": sum(r["loops"] > 0 for r in rows),
            "wall_s": float(np.mean([r["wall_s"] for r in rows])) if rows else None}


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def format_report(fig: dict[str, Any]) -> str:
    """The summary as a table, the baseline beside the default law, and the failed runs."""
    lines = [f"swarm bench crowds: seed {fig['seed']}, {fig['count']} scenarios per size "
             f"(the machine's compute probe: {fig['compute_probe_ms']:.1f} ms)",
             "size  resolution  success  unsafe  stalled  formation s p50/p90  path ratio p50/p90  "
             "reversals p50/p90  looped  wall s/sim"]
    for key, row in fig["summary"].items():
        size, law = key.split("/")
        lines.append(f"{size:>4}  {law:<10}  {row['success'] * 100:6.1f}%  {row['unsafe']:6d}  {row['stalled']:7d}  "
                     f"{_fmt(row['formation_s'][0], '9.1f')} / {_fmt(row['formation_s'][1], '5.1f')}  "
                     f"{_fmt(row['path_ratio'][0], '9.2f')} / {_fmt(row['path_ratio'][1], '5.2f')}  "
                     f"{_fmt(row['reversals'][0], '8.0f')} / {_fmt(row['reversals'][1], '5.0f')}  {row['looped']:6d}  "
                     f"{_fmt(row['wall_s'], '9.1f')}")
    failed = [r for r in fig["rows"] if not (r["safe"] and r["converged"])]
    if failed:
        lines.append("not successful:")
        lines += [f"  {r['name']} ({r['law']}): safe {r['safe']}, final error {r['final_error']:.2f} m, "
                  f"stalled {r['stalled'] or '-'}, diverged {r['diverged']}" for r in failed]
    return "\n".join(lines)
