"""One control tick of the whole swarm, as the view shows it."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from swarm.sim.timeseries import TimeSeries

STATUS_NAMES = {-1: "off", 0: "inactive", 1: "solved", 2: "infeasible"}


@dataclass(frozen=True)
class ViewFrame:
    """Every agent at tick ``k`` (agent axis in the scenario's id order).

    Attributes
    ----------
    k : int
        Control tick.
    t : float
        Flight time (s).
    x, z : ndarray, shape (N, n)
        Plant and reference states (m).
    u : ndarray, shape (N, m)
        Plant inputs.
    theta_norm : ndarray, shape (N,)
        Frobenius norm of each agent's parameter estimates.
    status : ndarray of int, shape (N,)
        Filter outcome codes (:data:`STATUS_NAMES`).
    missed : ndarray of int, shape (N,)
        Missed control ticks so far.
    """

    k: int
    t: float
    x: np.ndarray
    z: np.ndarray
    u: np.ndarray
    theta_norm: np.ndarray
    status: np.ndarray
    missed: np.ndarray


def frames_of_series(series: TimeSeries, period: float, stride: int = 1) -> Iterator[ViewFrame]:
    """The frames of a simulated flight (``swarm sim``), one per ``stride`` ticks (a simulation
    misses no tick)."""
    theta_norm = np.linalg.norm(series.theta.reshape(*series.theta.shape[:2], -1), axis=-1)
    missed = np.zeros(len(series.ids), dtype=int)
    for row in range(0, len(series.t), stride):
        t = series.t[row]
        yield ViewFrame(int(round(t / period)), float(t), series.x[row], series.z[row], series.u[row], theta_norm[row],
                        series.status[row].astype(int), missed)
