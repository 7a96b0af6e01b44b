"""Run metrics (``metrics.json``): the same schema for every run command."""

from __future__ import annotations

from typing import Any

import numpy as np

from swarm.sim.timeseries import TimeSeries

SETTLED_WINDOW = 5.0  # s: the end of the run over which the settled formation error averages the positions


def settled_error(t: np.ndarray, x: np.ndarray, targets: np.ndarray, window: float = SETTLED_WINDOW) -> float:
    """max_i ||mean(x_i) - x*_i|| over the samples of the last ``window`` seconds (m).

    The formation's hold accuracy apart from zero-mean noise in the positions: a vehicle whose
    reported position jitters by +-a around its target has a final error up to a and a settled error
    near 0, one that holds an offset d has d for both.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Sample times (s), ascending; the last is the end of the run.
    x : ndarray, shape (K, N, n)
        Positions (m).
    targets : ndarray, shape (N, n)
        x* (m).
    window : float
        Length of the end of the run averaged over (s), > 0; a shorter run is averaged whole.
    """
    recent = x[t >= t[-1] - window]
    return float(np.linalg.norm(recent.mean(axis=0) - targets, axis=-1).max())


def settle_time(t: np.ndarray, error: np.ndarray, fraction: float) -> float | None:
    """Earliest time after which ``error`` stays within ``fraction`` of its initial value.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Times (s), ascending, including the final time.
    error : ndarray, shape (K,)
        Formation error (m).
    fraction : float
        e.g. 0.05 for the 5 % settling time.

    Returns
    -------
    float or None
        None when the error is outside the band at the end.
    """
    return time_within(t, error, fraction * error[0])


def time_within(t: np.ndarray, error: np.ndarray, band: float) -> float | None:
    """Earliest time after which ``error`` (K,) stays within ``band`` (m) to the end of ``t`` (K,) (s);
    None when it ends outside."""
    outside = np.nonzero(error > band)[0]
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    return None if last == len(t) - 1 else float(t[last + 1])


def compute_metrics(
    series: TimeSeries,
    final_t: float,
    final_x: np.ndarray,
    min_h: np.ndarray,
    min_distance: float,
    qp_solves: dict[int, int],
    qp_infeasible: dict[int, int],
    diverged: bool,
    reference_equilibrium: np.ndarray,
    input_matrix: np.ndarray,
    safety_radius: float | None,
) -> dict[str, Any]:
    """The metrics dictionary.

    Parameters
    ----------
    series : TimeSeries
    final_t : float
        Time of ``final_x`` (s).
    final_x : ndarray, shape (N, n)
        Plant state at the end (m).
    min_h : ndarray, shape (N, L)
        Minimum over the run of each physical barrier per agent.
    min_distance : float
        Minimum inter-agent distance over the run (m); inf for a single agent.
    qp_solves, qp_infeasible : dict
        Per-agent counts of QPs solved (by PIQP, or in closed form with one active row) and of infeasible QPs.
    diverged : bool
    reference_equilibrium : ndarray, shape (N, n)
        Equilibrium of the unfiltered reference model (x* for the default law).
    input_matrix : ndarray, shape (n, m)
        B, so that the commanded velocity is B u.
    safety_radius : float or None
        Inter-agent safety radius (m); when given, ``safe`` also needs every distance above it.
    """
    ids = [int(i) for i in series.ids]
    t = np.append(series.t, final_t)
    err = np.append(series.formation_error(), np.linalg.norm(final_x - series.targets, axis=-1).max())
    has_obstacles = min_h.shape[1] > 0
    per_agent = {str(i): (float(min_h[a].min()) if has_obstacles else None) for a, i in enumerate(ids)}
    min_all = float(min_h.min()) if has_obstacles else None
    collided = [i for a, i in enumerate(ids) if has_obstacles and min_h[a].min() < 0]
    spacing_ok = safety_radius is None or not np.isfinite(min_distance) or min_distance >= safety_radius
    speeds = np.linalg.norm(series.u @ input_matrix.T, axis=-1)
    return {
        "safe": bool(not diverged and not collided and spacing_ok),
        "min_h": min_all,
        "min_h_per_agent": per_agent,
        "collided_agents": collided,
        "final_formation_error": float(err[-1]),
        "settled_formation_error": settled_error(t, np.append(series.x, final_x[None], axis=0), series.targets),
        "final_equilibrium_error": float(np.linalg.norm(final_x - reference_equilibrium, axis=-1).max()),
        "settle_time_5pct": settle_time(t, err, 0.05),
        "settle_time_1pct": settle_time(t, err, 0.01),
        "min_interagent_distance": float(min_distance) if np.isfinite(min_distance) else None,
        "safety_radius": safety_radius,
        "max_tracking_error": float(np.linalg.norm(series.x - series.z, axis=-1).max()) if series.x.size else 0.0,
        "max_abs_u": float(np.abs(series.u).max()) if series.u.size else 0.0,
        "max_command_speed": float(speeds.max()) if speeds.size else 0.0,
        "qp_solves": int(sum(qp_solves.values())),
        "qp_infeasible": int(sum(qp_infeasible.values())),
        "diverged": bool(diverged),
        "final_positions": {str(i): [float(v) for v in final_x[a]] for a, i in enumerate(ids)},
        "final_time": float(final_t),
    }
