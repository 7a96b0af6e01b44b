"""Time series of a run: every x, z, theta, Delta, u and h, at the control ticks."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

STATUS_CODES = {None: -1, "inactive": 0, "solved": 1, "infeasible": 2}


@dataclass
class TimeSeries:
    """Arrays indexed by control tick k (time ``t[k]``); agent axis in id order.

    Attributes
    ----------
    ids : ndarray, shape (N,)
    t : ndarray, shape (K,)
        Tick times (s).
    x, z, delta : ndarray, shape (K, N, n)
        Plant state, reference state, filtered reference input (m).
    u : ndarray, shape (K, N, m)
        Plant input.
    theta : ndarray, shape (K, N, m, q)
        Parameter estimates at the start of each tick.
    h : ndarray, shape (K, N, L)
        Physical barrier values of x for L obstacles.
    status : ndarray of int8, shape (K, N)
        Filter outcome: -1 off, 0 inactive, 1 solved, 2 infeasible.
    targets : ndarray, shape (N, n)
    """

    ids: np.ndarray
    t: np.ndarray
    x: np.ndarray
    z: np.ndarray
    delta: np.ndarray
    u: np.ndarray
    theta: np.ndarray
    h: np.ndarray
    status: np.ndarray
    targets: np.ndarray

    @classmethod
    def allocate(cls, ids: tuple[int, ...], ticks: int, n: int, m: int, q: int, obstacles: int,
                 targets: np.ndarray) -> TimeSeries:
        """Zero-filled series for ``ticks`` control steps."""
        big_n = len(ids)
        return cls(
            ids=np.array(ids), t=np.zeros(ticks), x=np.zeros((ticks, big_n, n)), z=np.zeros((ticks, big_n, n)),
            delta=np.zeros((ticks, big_n, n)), u=np.zeros((ticks, big_n, m)), theta=np.zeros((ticks, big_n, m, q)),
            h=np.zeros((ticks, big_n, obstacles)), status=np.full((ticks, big_n), -1, dtype=np.int8),
            targets=np.asarray(targets, dtype=float),
        )

    def truncated(self, ticks: int) -> TimeSeries:
        """The first ``ticks`` entries (a run that stopped early)."""
        return TimeSeries(self.ids, self.t[:ticks], self.x[:ticks], self.z[:ticks], self.delta[:ticks],
                          self.u[:ticks], self.theta[:ticks], self.h[:ticks], self.status[:ticks], self.targets)

    def formation_error(self) -> np.ndarray:
        """max_i ||x_i - x*_i|| per tick, shape (K,) (m)."""
        return np.linalg.norm(self.x - self.targets[None], axis=-1).max(axis=1)

    def save(self, path: Path) -> None:
        """Write a compressed .npz with one array per attribute."""
        np.savez_compressed(path, **{k: getattr(self, k) for k in self.__dataclass_fields__})

    @classmethod
    def load(cls, path: Path) -> TimeSeries:
        """Read a file written by :meth:`save`."""
        with np.load(path) as data:
            return cls(**{k: data[k] for k in cls.__dataclass_fields__})
