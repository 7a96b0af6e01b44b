"""``plant.json``: the bundled plant's truth about a run, written by the plant and read by the reports.

It holds the true final state, the minima of every barrier and of the inter-agent distance over
every integration step, the chain latencies the plant timed and, in wall clock, how late its
reports went out (:meth:`sim_plant.server.VehicleServer.truth` lists the fields).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

TRUTH_FILE = "plant.json"


def write_truth(run_dir: Path, truth: dict[str, Any]) -> None:
    """Write ``truth`` to ``run_dir/plant.json``, making the directory if needed."""
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / TRUTH_FILE).write_text(json.dumps(truth, indent=1))


def read_truth(run_dir: Path) -> dict[str, Any] | None:
    """The plant's truth of the run in ``run_dir``, or None when the run has none (no bundled plant)."""
    path = run_dir / TRUTH_FILE
    return json.loads(path.read_text()) if path.exists() else None
