"""What became of a flight, per agent and for the swarm: converged, stalled, diverged, and how well it flew.

- **converged**: every agent ends within ``tolerance`` of its target.
- **stalled**: an agent that ends farther than ``tolerance`` from its target and moved less than
  :data:`STALL_MOTION` over the last :data:`STALL_WINDOW` of the flight (a stationary point of the
  filtered dynamics that is not the goal: a deadlock or a blocked passage), with where it stands.
- **out of bounds**: an agent farther from the origin than the authority radius
  (:func:`swarm.control.authority.authority_radius`), where the plant's drift beats what the speed
  limit leaves and it cannot come back, or than the scenario's ``simulation.arena``: the run counts
  as diverged (and so not safe).
- **flight quality**: path length over the straight-line distance (``path_ratio``), the time from
  which the agent stays within ``tolerance`` of its target (``time_to_formation``), and the number of
  direction reversals - successive :data:`REVERSAL_WINDOW` displacements, each longer than
  :data:`REVERSAL_MIN`, that point more than 90 degrees apart; and the number of loops
  (``loops``): the times the path, sampled every :data:`LOOP_STEP`, crosses its own earlier track
  after at least :data:`LOOP_MIN` of flight since it was there, outside ``tolerance`` of the target
  (where a settling vehicle's jitter crosses its own track without looping).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from swarm.assembly import Assembly
from swarm.metrics import time_within

STALL_WINDOW = 3.0  # s
STALL_MOTION = 0.1  # m
REVERSAL_WINDOW = 0.5  # s
REVERSAL_MIN = 0.05  # m
DEFAULT_TOLERANCE = 0.1  # m
LOOP_STEP = 0.25  # s
LOOP_MIN = 0.5  # m


def flight_outcome(t: np.ndarray, x: np.ndarray, targets: np.ndarray, ids: list[int], tolerance: float,
                   bound: float | None, h: np.ndarray | None = None) -> dict[str, Any]:
    """Outcome flags and flight quality of one flight.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Sample times (s), increasing, the last one the end of the flight.
    x : ndarray, shape (K, N, n)
        Positions at those times (m).
    targets : ndarray, shape (N, n)
        Formation targets (m).
    ids : list of int
        Agent ids, in the order of the agent axis.
    tolerance : float
        Distance to its target within which an agent is in formation (m).
    bound : float or None
        Radius (m) about the origin beyond which an agent is lost (the authority radius or the arena,
        the smaller); None: none.
    h : ndarray, shape (N, K), optional
        Each obstacle's barrier value at the agents' last positions: a stalled agent's entry names the
        nearest obstacle (and the nearest agent) - what it rests against.
    """
    error = np.linalg.norm(x - targets, axis=-1)  # (K, N)
    steps = np.linalg.norm(np.diff(x, axis=0), axis=-1)  # (K-1, N)
    straight = np.linalg.norm(targets - x[0], axis=-1)
    recent = t >= t[-1] - STALL_WINDOW
    moved = np.linalg.norm(x[recent] - x[-1], axis=-1).max(axis=0)
    radius = np.linalg.norm(x, axis=-1).max(axis=0)
    stalled = [{"id": i, "at": [float(v) for v in x[-1, a]], "error": float(error[-1, a]), **_blocked_by(a, x[-1], ids, h)}
               for a, i in enumerate(ids) if error[-1, a] > tolerance and moved[a] < STALL_MOTION]
    out_of_bounds = [] if bound is None else [i for a, i in enumerate(ids) if radius[a] > bound]
    return {
        "converged": bool((error[-1] <= tolerance).all()),
        "formation_tolerance": tolerance,
        "stalled": stalled,
        "out_of_bounds": out_of_bounds,
        "bound": bound,
        "path_ratio": {str(i): (float(steps[:, a].sum() / straight[a]) if straight[a] > 1e-6 else None)
                       for a, i in enumerate(ids)},
        "time_to_formation": {str(i): time_within(t, error[:, a], tolerance) for a, i in enumerate(ids)},
        "reversals": {str(i): _reversals(t, x[:, a]) for a, i in enumerate(ids)},
        "loops": {str(i): _loops(t, x[:, a], targets[a], tolerance) for a, i in enumerate(ids)},
    }


def _blocked_by(a: int, last: np.ndarray, ids: list[int], h: np.ndarray | None) -> dict[str, Any]:
    """What agent a (row of ``last``, (N, n)) stands against: the obstacle of least h and the nearest agent."""
    out: dict[str, Any] = {}
    if h is not None and h.shape[1]:
        k = int(np.argmin(h[a]))
        out.update(obstacle=k, h=float(h[a, k]))
    if len(ids) > 1:
        distance = np.linalg.norm(last - last[a], axis=-1)
        distance[a] = np.inf
        j = int(np.argmin(distance))
        out.update(agent=ids[j], distance=float(distance[j]))
    return out


def _every(t: np.ndarray, step: float) -> np.ndarray:
    """Indices into the sample times t (K,) of the first sample at or after each multiple of
    ``step`` (s) from t[0] to the end."""
    return np.minimum(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, step)), len(t) - 1)


def _reversals(t: np.ndarray, x: np.ndarray) -> int:
    """Turns of more than 90 degrees between successive REVERSAL_WINDOW displacements of one agent, x (K, n)."""
    moves = np.diff(x[_every(t, REVERSAL_WINDOW)], axis=0)
    moves = moves[np.linalg.norm(moves, axis=-1) > REVERSAL_MIN]
    if len(moves) < 2:
        return 0
    return int(((moves[1:] * moves[:-1]).sum(axis=-1) < 0.0).sum())


def _loops(t: np.ndarray, x: np.ndarray, target: np.ndarray, tolerance: float) -> int:
    """Crossings of one agent's path (x (K, n), the first two axes: the plane) with its own earlier
    track, sampled every LOOP_STEP, where the two crossing legs are more than LOOP_MIN of path apart
    and neither ends within ``tolerance`` of ``target`` (m); none on a line (n = 1: its turns are
    reversals)."""
    if x.shape[-1] < 2:
        return 0
    points = x[_every(t, LOOP_STEP), :2]
    starts, legs = points[:-1], np.diff(points, axis=0)
    along = np.concatenate(([0.0], np.cumsum(np.linalg.norm(legs, axis=-1))))
    away = np.linalg.norm(points - target[:2], axis=-1) > tolerance
    counted = away[:-1] & away[1:]
    count = 0
    for k in np.flatnonzero(counted):
        later = np.flatnonzero(counted & (along[:-1] > along[k + 1] + LOOP_MIN))
        if not later.size:
            break
        gap, other = starts[later] - starts[k], legs[later]
        cross = legs[k, 0] * other[:, 1] - legs[k, 1] * other[:, 0]
        parallel = np.abs(cross) < 1e-12
        cross = np.where(parallel, 1.0, cross)
        mine = (gap[:, 0] * other[:, 1] - gap[:, 1] * other[:, 0]) / cross  # where on leg k
        theirs = (gap[:, 0] * legs[k, 1] - gap[:, 1] * legs[k, 0]) / cross  # where on the later leg
        count += int((~parallel & (mine >= 0.0) & (mine < 1.0) & (theirs >= 0.0) & (theirs < 1.0)).sum())
    return count


def outcome_metrics(asm: Assembly, t: np.ndarray, x: np.ndarray, metrics: dict[str, Any]) -> None:
    """Add the flight's outcome (:func:`flight_outcome`, with the scenario's tolerance, authority
    radius and arena) to ``metrics`` (the :func:`swarm.metrics.compute_metrics` dictionary); an agent
    out of bounds makes the run diverged and not safe. ``t`` (K,) and ``x`` (K, N, n) end at the
    flight's end."""
    s = asm.scenario
    bounds = [r for r in (asm.authority_radius, s.simulation.arena) if r is not None]
    outcome = flight_outcome(t, x, asm.targets, list(asm.ids), s.simulation.formation_tolerance,
                             min(bounds) if bounds else None, asm.barriers.value(x[-1]) if len(asm.barriers) else None)
    metrics.update(outcome)
    if outcome["out_of_bounds"]:
        metrics["diverged"], metrics["safe"] = True, False
