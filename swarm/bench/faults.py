"""``swarm bench faults``: every fault scenario flown in wall clock, and what the swarm made of it.

For each scenario of ``deploy/scenarios/faults/`` (the router restart once with peers, once with
clients) one ``swarm run`` on the bundled plant, and from its recording and ``plant.json``:

- **detected**: from the fault to the first vehicle hold the plant saw (s; the gateway's hold of a
  vehicle whose commands stopped, or the plant's own after a silent gateway); none for a link fault,
  whose data is simply not used once it is older than ``network.age_limit``;
- **recovered**: from the fault's end (the link back, the restart, the SIGCONT, the router back,
  the vehicle heard again) until every vehicle is back within ``ON_TRACK_M`` of where the
  fault-free flight (``swarm sim`` of the scenario without its faults) has it at the same tick, for
  the rest of the run (s; none when it never is: a fault for good);
- **off track**: how far the vehicles no fault of the scenario touched got from the fault-free flight
  (m; none where every vehicle is touched, as by the gateway's and the router's faults);
- min h, min distance between vehicles, final formation error (``metrics.json``).

The machine's speed probe is printed beside them: detection and recovery are wall-clock figures.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from swarm.assembly import assemble
from swarm.bench.machine import machine_speed
from swarm.fault_spec import AgentFreezeSpec, AgentKillSpec, FaultSpec, VehicleSilentSpec, describe, fault_end
from swarm.runtime.launcher import run_swarm
from swarm.runtime.report import series_from_recording
from swarm.scenario import Scenario, load_scenario
from swarm.sim.simulator import simulate

FAULTS_DIR = Path(__file__).resolve().parents[2] / "deploy" / "scenarios" / "faults"
ON_TRACK_M = 0.05
RUNS = (("ring_link_drop", "peer"), ("lossy_links", "peer"), ("line_split", "peer"), ("agent_kill", "peer"),
        ("agent_lost", "peer"), ("agent_freeze", "peer"), ("gateway_kill", "peer"), ("router_restart", "peer"),
        ("router_restart", "client"), ("vehicle_silent", "peer"))


def touched(fault: FaultSpec, ids: tuple[int, ...]) -> set[int]:
    """The agents of ``ids`` a fault acts on directly (all of them for the gateway and the router)."""
    if isinstance(fault, (AgentKillSpec, AgentFreezeSpec)):
        return {fault.agent}
    if isinstance(fault, VehicleSilentSpec):
        return {fault.vehicle}
    edge = getattr(fault, "edge", None)
    return set(edge) if edge is not None else set(ids)


def track_deviation(scenario: Scenario, run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """Tick times (s) and each vehicle's distance from where the fault-free flight of ``scenario`` has
    it at the same tick, shape (K, N) (m; NaN at a tick the recording does not hold)."""
    free_asm = assemble(scenario.model_copy(update={"faults": []}))
    free = simulate(free_asm).series
    run, _ = series_from_recording(assemble(scenario), run_dir / "recording.mcap")
    ticks = min(len(run.t), len(free.t))
    return free.t[:ticks], np.linalg.norm(run.x[:ticks] - free.x[:ticks], axis=-1)


def fault_row(name: str, mode: str, workdir: Path) -> dict[str, Any]:
    """One run of ``faults/<name>.toml`` with sessions in ``mode``; its row of the table."""
    path = FAULTS_DIR / f"{name}.toml"
    scenario = load_scenario(path)
    fault = scenario.faults[0]  # detection and recovery are of the first; every fault counts as touching
    run_dir = workdir / f"{name}-{mode}"
    status = run_swarm(scenario, path, [], run_dir, "wallclock", quiet=True, session_mode=mode)
    row: dict[str, Any] = {"scenario": f"faults/{name}", "mode": mode, "status": status,
                           "fault": ", ".join(describe(f) for f in scenario.faults)}
    if status != 0:
        return row
    metrics = json.loads((run_dir / "metrics.json").read_text())
    plant = json.loads((run_dir / "plant.json").read_text())
    holds = [t for t, _, _ in plant["hold_starts"] if t >= fault.start - 1e-9]
    t, off = track_deviation(scenario, run_dir)
    end = fault_end(fault)
    away = np.where(np.nanmax(off, axis=1) >= ON_TRACK_M)[0]
    last_away = t[away[-1]] if len(away) else -math.inf
    ids = assemble(scenario).ids
    hit = set().union(*(touched(f, ids) for f in scenario.faults))
    others = [a for a, i in enumerate(ids) if i not in hit]
    row.update({
        "detected_s": None if fault.kind.startswith("link_") or not holds else round(holds[0] - fault.start, 3),
        "recovered_s": None if math.isinf(end) or last_away >= t[-1] else round(float(max(0.0, last_away - end)), 3),
        "off_track_m": round(float(np.nanmax(off[:, others])), 3) if others else None,
        "min_h": round(metrics["min_h"], 3), "min_distance_m": round(metrics["min_interagent_distance"], 3),
        "final_error_m": round(metrics["final_formation_error"], 4), "safe": metrics["safe"],
    })
    return row


def bench_faults(workdir: Path | None = None) -> dict[str, Any]:
    """Every run of ``RUNS``, with the machine's speed before and after."""
    with tempfile.TemporaryDirectory(prefix="swarm-bench-faults-") as scratch:
        where = workdir or Path(scratch)
        before = machine_speed()
        rows = [fault_row(name, mode, where) for name, mode in RUNS]
        return {"machine_before": before, "rows": rows, "machine_after": machine_speed()}


def _cell(value: Any) -> str:
    return "—" if value is None else str(value)


def format_report(fig: dict[str, Any]) -> str:
    """The table in markdown, with the machine probes."""
    lines = [f"machine before: {fig['machine_before']}", "",
             "| scenario | sessions | fault | detected (s) | recovered (s) | off track (m) | min h | min distance (m) "
             "| final error (m) |", "|---|---|---|---|---|---|---|---|---|"]
    for row in fig["rows"]:
        if row["status"] != 0:
            lines.append(f"| {row['scenario']} | {row['mode']} | {row['fault']} | run failed (status {row['status']}) "
                         "| | | | | |")
            continue
        lines.append(f"| {row['scenario']} | {row['mode']} | {row['fault']} | {_cell(row['detected_s'])} | "
                     f"{_cell(row['recovered_s'])} | {_cell(row['off_track_m'])} | {row['min_h']} | "
                     f"{row['min_distance_m']} | {row['final_error_m']} |")
    lines += ["", f"machine after: {fig['machine_after']}"]
    return "\n".join(lines)
