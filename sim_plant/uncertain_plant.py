"""The paper's uncertain plant x_i' = A_i x_i + B_i (Lambda_i u_i + Xi_i omega(x_i, t)) for a whole swarm."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.control.regressors import Omega


@dataclass(frozen=True)
class UncertainLinearPlant:
    """N agents with per-agent (possibly different) true parameters.

    Attributes
    ----------
    a : ndarray, shape (N, n, n)
    b : ndarray, shape (N, n, m)
    lam : ndarray, shape (N, m, m)
        Input effectiveness Lambda (diagonal).
    xi : ndarray, shape (N, m, p)
        Weights Xi of the known nonlinearity.
    omega : Omega
    """

    a: np.ndarray
    b: np.ndarray
    lam: np.ndarray
    xi: np.ndarray
    omega: Omega

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """x' for states x (N, n) and held inputs u (N, m), shape (N, n) (m/s)."""
        w = self.omega(x, t)
        inner = np.einsum("imk,ik->im", self.lam, u) + np.einsum("imp,ip->im", self.xi, w)
        return np.einsum("inj,ij->in", self.a, x) + np.einsum("inm,im->in", self.b, inner)
