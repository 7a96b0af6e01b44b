"""Gradient adaptive laws theta_k' = -Gamma_k Omega phi_k^T (eqs. adaptation, theta_dot_2_mod).

Two optional robustifications make the law usable at real sampling rates (docs/real_rates.md):

- normalisation: theta' = -Gamma Omega phi^T / max(floor, 1 + phi^T phi / m0^2), which bounds the
  step the law can take in one control period whatever the size of the regressor (absolute
  positions of ~10 m make the unnormalised law diverge when stepped at 20-50 Hz); the floor caps
  each block's rate at Gamma_k / floor where the regressor is small (near the frame's origin),
  which a vehicle's lag needs when Gamma is sized for large regressors. Per block, theta_k' =
  -Gamma_k Omega phi_k^T / max(floor, 1 + phi_k^T phi_k / m0^2): each block's step is bounded by its
  own regressor, so that a block whose regressor is bounded by construction (omega: a constant
  bias, a wave) learns at the same rate wherever the positions in the other blocks are (normalised
  together, theta_3 of a copter 16 m from the origin and 13 m behind its reference command learns
  at under a tenth of its rate at the origin);
- box projection: after each step every entry of theta_k is kept in [lo_k, hi_k], assumed bounds
  on the ideal parameters (Remark 5), so that theta stays bounded whatever the data.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class AdaptiveLaw:
    """Euler-stepped gradient law for the stacked parameter matrix theta = [theta_1 ... theta_k] (m, q).

    Attributes
    ----------
    gains : tuple of ndarray
        Gamma_k, each shape (m, m), symmetric positive definite.
    block_sizes : tuple of int
        Columns of each theta_k (n, n, p[, n]).
    omega_map : ndarray, shape (m, n)
        sign(Lambda) B^T P, so that Omega = omega_map (x - z).
    normaliser : float or None
        m0 of the normalised law (units of the regressor); None for the plain gradient law.
    per_block : bool
        Normalise each block by its own regressor phi_k rather than all by phi.
    floor : float
        Least value of the normalising factor (>= 1; 1 leaves the law as without it).
    bounds : tuple of (float, float) or None
        Per-block element bounds (lo, hi) of the box projection, or None for no projection.
    """

    gains: tuple[np.ndarray, ...]
    block_sizes: tuple[int, ...]
    omega_map: np.ndarray
    normaliser: float | None = None
    floor: float = 1.0
    bounds: tuple[tuple[float, float], ...] | None = None
    per_block: bool = False
    _stacked: np.ndarray = field(init=False, repr=False)
    _column_block: np.ndarray = field(init=False, repr=False)
    _lower: np.ndarray | None = field(init=False, repr=False)
    _upper: np.ndarray | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_stacked", np.vstack(self.gains))
        object.__setattr__(self, "_column_block", np.repeat(np.arange(len(self.gains)), self.block_sizes))
        lower = upper = None
        if self.bounds is not None:
            lower = np.array([self.bounds[b][0] for b in self._column_block])
            upper = np.array([self.bounds[b][1] for b in self._column_block])
        object.__setattr__(self, "_lower", lower)
        object.__setattr__(self, "_upper", upper)

    def rate(self, error: np.ndarray, regressor: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """theta' for tracking error e = x - z (n,) and regressor phi (q,), shape (m, q), times ``scale``."""
        omega = self.omega_map @ error
        m = omega.size
        scaled = (self._stacked @ omega).reshape(len(self.gains), m)
        factor: float | np.ndarray = -scale
        if self.normaliser is not None and self.per_block:
            sizes = np.bincount(self._column_block, weights=regressor * regressor, minlength=len(self.gains))
            factor = -scale / np.maximum(self.floor, 1.0 + sizes / self.normaliser**2)[self._column_block]
        elif self.normaliser is not None:
            factor = -scale / max(self.floor, 1.0 + float(regressor @ regressor) / self.normaliser**2)
        return scaled[self._column_block].T * (factor * regressor)  # the factor on the (q,) vector, not on (m, q)

    def step(self, theta: np.ndarray, error: np.ndarray, regressor: np.ndarray, period: float) -> tuple[np.ndarray, bool]:
        """theta after one Euler step of ``period`` seconds, projected; and whether projection acted."""
        new = theta + self.rate(error, regressor, period)
        if self._lower is None or self._upper is None:
            return new, False
        clipped = np.minimum(np.maximum(new, self._lower), self._upper)
        return clipped, bool((clipped != new).any())
