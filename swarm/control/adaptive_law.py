"""Gradient adaptive laws theta_k' = -Gamma_k Omega phi_k^T (eqs. adaptation, theta_dot_2_mod)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AdaptiveLaw:
    """Euler-stepped gradient law for the stacked parameter matrix theta = [theta_1 ... theta_k].

    Attributes
    ----------
    gains : tuple of ndarray
        Gamma_k, each shape (m, m), symmetric positive definite.
    block_sizes : tuple of int
        Columns of each theta_k (n, n, p[, n]).
    omega_map : ndarray, shape (m, n)
        sign(Lambda) B^T P, so that Omega = omega_map (x - z).
    """

    gains: tuple[np.ndarray, ...]
    block_sizes: tuple[int, ...]
    omega_map: np.ndarray

    def rate(self, error: np.ndarray, regressor: np.ndarray) -> np.ndarray:
        """theta' for tracking error e = x - z (n,) and regressor phi (q,), shape (m, q)."""
        omega = self.omega_map @ error
        out = np.empty((omega.size, regressor.size))
        start = 0
        for gain, size in zip(self.gains, self.block_sizes):
            stop = start + size
            out[:, start:stop] = -np.outer(gain @ omega, regressor[start:stop])
            start = stop
        return out
