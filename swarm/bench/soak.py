"""``swarm bench soak``: a long wall-clock run with a fault every so often, and whether it lasts.

The paper's ring at 50 Hz (``rates/ring_50hz.toml``, four agents on the bundled plant) flies for
``minutes``, with a fault every ``every`` seconds from the first one on, cycling through
:data:`CYCLE` (every kind that acts on a link, a process or a vehicle). From the run:

- per fault, **recovered**: from the fault's end until the formation error (max over the agents of
  ||x_i - x*_i||) is back below ``ON_TARGET_M`` (s; none when it is not before the next fault);
- per process, **RSS growth**: the resident memory over the last minute against the first minute
  after its warm-up (the longest-lived incarnation of each name; a restarted process starts anew);
- the recording's size against its cap, and the run's safety and final error (``metrics.json``).
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from swarm.assembly import assemble
from swarm.bench.machine import machine_speed
from swarm.fault_spec import describe, fault_end
from swarm.recording import segment_paths
from swarm.runtime.launcher import run_swarm
from swarm.runtime.report import series_from_recording
from swarm.scenario import load_scenario

BASE = Path(__file__).resolve().parents[2] / "deploy" / "scenarios" / "rates" / "ring_50hz.toml"
ON_TARGET_M = 0.05
WARM_UP_S = 30.0
CYCLE: tuple[dict[str, Any], ...] = (
    {"kind": "agent_kill", "agent": 3, "restart_after": 2.0},
    {"kind": "link_drop", "edge": [2, 3], "duration": 5.0},
    {"kind": "agent_freeze", "agent": 2, "duration": 2.0},
    {"kind": "vehicle_silent", "vehicle": 4, "duration": 2.0},
    {"kind": "router_restart", "gap": 2.0},
    {"kind": "gateway_kill", "restart_after": 2.0},
    {"kind": "link_loss", "edge": [1, 2], "fraction": 0.5, "duration": 5.0},
    {"kind": "link_delay", "edge": [3, 4], "delay": 0.1, "duration": 5.0},
)


def _toml(value: Any) -> str:
    return json.dumps(value) if not isinstance(value, bool) else str(value).lower()


def soak_scenario(path: Path, minutes: float, every: float) -> Path:
    """Write the soak's scenario to ``path``: the base ring, ``minutes`` long, a fault every ``every`` s."""
    starts = np.arange(every, minutes * 60.0 - every / 2, every)
    lines = [f"extends = {json.dumps(str(BASE))}", 'name = "bench/soak"',
             f'description = "Ring graph, 50 Hz, {minutes:g} min, a fault every {every:g} s"', "",
             "[simulation]", f"duration = {minutes * 60.0}", ""]
    for k, start in enumerate(starts):
        fault = {**CYCLE[k % len(CYCLE)], "start": float(start)}
        lines += ["[[faults]]", *(f"{key} = {_toml(v)}" for key, v in fault.items()), ""]
    path.write_text("\n".join(lines))
    return path


def rss_kib(pid: int) -> int | None:
    """The resident set of process ``pid`` (KiB), or None once it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def rss_growth(samples: dict[tuple[str, int], list[tuple[float, int]]]) -> dict[str, dict[str, Any]]:
    """Per process name, its longest-lived incarnation's RSS: the median of its first minute after
    ``WARM_UP_S`` and of its last minute (MiB), and the growth between them (%)."""
    longest: dict[str, list[tuple[float, int]]] = {}
    for (name, _), series in samples.items():
        if len(series) > len(longest.get(name, [])):
            longest[name] = series
    out = {}
    for name, series in sorted(longest.items()):
        t0 = series[0][0]
        first = [rss for t, rss in series if WARM_UP_S <= t - t0 < WARM_UP_S + 60.0]
        last = [rss for t, rss in series if t >= series[-1][0] - 60.0]
        if not first or not last or series[-1][0] - t0 < WARM_UP_S + 120.0:
            continue
        a, b = float(np.median(first)), float(np.median(last))
        out[name] = {"rss_first_mib": round(a / 1024, 1), "rss_last_mib": round(b / 1024, 1),
                     "growth_pct": round(100.0 * (b - a) / a, 1)}
    return out


def recoveries(scenario_path: Path, run_dir: Path) -> list[dict[str, Any]]:
    """Each fault of the run, and how long after its end the formation was back on target."""
    scenario = load_scenario(scenario_path)
    asm = assemble(scenario)
    series, _ = series_from_recording(asm, run_dir / "recording.mcap")
    error = np.linalg.norm(series.x - asm.targets, axis=-1).max(axis=1)
    rows = []
    faults = list(scenario.faults)
    for k, fault in enumerate(faults):
        end = fault_end(fault)
        until = faults[k + 1].start if k + 1 < len(faults) else float(series.t[-1])
        window = (series.t >= end) & (series.t < until)
        back = np.where(window & (error < ON_TARGET_M))[0]
        rows.append({"t": fault.start, "fault": describe(fault),
                     "recovered_s": None if math.isinf(end) or not len(back) else round(float(series.t[back[0]] - end), 2),
                     "worst_error_m": round(float(error[(series.t >= fault.start) & (series.t < until)].max()), 3)})
    return rows


def bench_soak(minutes: float, every: float, cap_mb: float, workdir: Path | None = None) -> dict[str, Any]:
    """One soak run; its figures, with the machine's speed before and after."""
    with tempfile.TemporaryDirectory(prefix="swarm-bench-soak-") as scratch:
        where = workdir or Path(scratch)
        where.mkdir(parents=True, exist_ok=True)
        path = soak_scenario(where / "soak.toml", minutes, every)
        run_dir = where / "run"
        samples: dict[tuple[str, int], list[tuple[float, int]]] = defaultdict(list)
        start = time.monotonic()

        def sample(pids: dict[str, int]) -> None:
            now = time.monotonic() - start
            for name, pid in pids.items():
                rss = rss_kib(pid)
                if rss is not None:
                    samples[(name, pid)].append((now, rss))

        before = machine_speed()
        cap = int(cap_mb * 2**20)
        status = run_swarm(load_scenario(path), path, [], run_dir, "wallclock", quiet=True, every_second=sample,
                           recording_cap=cap)
        out: dict[str, Any] = {"machine_before": before, "minutes": minutes, "every_s": every, "status": status}
        if status == 0:
            metrics = json.loads((run_dir / "metrics.json").read_text())
            size = sum(p.stat().st_size for p in [*segment_paths(run_dir / "recording.mcap"),
                                                  run_dir / "recording.mcap"])
            out.update({"faults": recoveries(path, run_dir), "rss": rss_growth(samples),
                        "recording_mib": round(size / 2**20, 1), "cap_mib": round(cap / 2**20, 1),
                        "safe": metrics["safe"], "min_h": round(metrics["min_h"], 3),
                        "min_distance_m": round(metrics["min_interagent_distance"], 3),
                        "final_error_m": round(metrics["final_formation_error"], 4),
                        "restarts": metrics["run"]["restarts"]})
        out["machine_after"] = machine_speed()
        return out


def format_report(fig: dict[str, Any]) -> str:
    """The soak's figures in markdown, with the machine probes."""
    lines = [f"machine before: {fig['machine_before']}", ""]
    if fig["status"] != 0:
        return "\n".join([*lines, f"the run failed (status {fig['status']})", f"machine after: {fig['machine_after']}"])
    recovered = [f for f in fig["faults"] if f["recovered_s"] is not None]
    lines += [f"{fig['minutes']:g} min, a fault every {fig['every_s']:g} s: {len(recovered)} of {len(fig['faults'])} "
              f"recovered; safe {fig['safe']} (min h {fig['min_h']}, min distance {fig['min_distance_m']} m), final "
              f"error {fig['final_error_m']} m; recording {fig['recording_mib']} MiB (cap {fig['cap_mib']} MiB); "
              f"restarts {fig['restarts']}", "",
              "| t (s) | fault | recovered after its end (s) | worst error (m) |", "|---|---|---|---|"]
    lines += [f"| {f['t']:g} | {f['fault']} | {'—' if f['recovered_s'] is None else f['recovered_s']} | "
              f"{f['worst_error_m']} |" for f in fig["faults"]]
    lines += ["", "| process | RSS first minute (MiB) | RSS last minute (MiB) | growth (%) |", "|---|---|---|---|"]
    lines += [f"| {name} | {r['rss_first_mib']} | {r['rss_last_mib']} | {r['growth_pct']} |"
              for name, r in fig["rss"].items()]
    lines += ["", f"machine after: {fig['machine_after']}"]
    return "\n".join(lines)
