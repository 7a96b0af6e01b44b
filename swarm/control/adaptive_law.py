"""Gradient adaptive laws theta_k' = -Gamma_k Omega phi_k^T (eqs. adaptation, theta_dot_2_mod)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class AdaptiveLaw:
    """Gradient law for the stacked parameter matrix theta = [theta_1 ... theta_k] (m, q).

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
    _stacked: np.ndarray = field(init=False, repr=False)
    _column_block: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_stacked", np.vstack(self.gains))
        object.__setattr__(self, "_column_block", np.repeat(np.arange(len(self.gains)), self.block_sizes))

    def rate(self, error: np.ndarray, regressor: np.ndarray) -> np.ndarray:
        """theta' for tracking error e = x - z (n,) and regressor phi (q,), shape (m, q)."""
        omega = self.omega_map @ error
        m = omega.size
        scaled = (self._stacked @ omega).reshape(len(self.gains), m)
        return -scaled[self._column_block].T * regressor
