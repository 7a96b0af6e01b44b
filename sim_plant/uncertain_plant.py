"""The paper's uncertain plant x_i' = A_i x_i + B_i (Lambda_i u_i + Xi_i omega(x_i, t)) for a whole swarm."""

from __future__ import annotations

from dataclasses import dataclass, field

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
    _b_lam: np.ndarray = field(init=False, repr=False)
    _b_xi: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_b_lam", self.b @ self.lam)
        object.__setattr__(self, "_b_xi", self.b @ self.xi)

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """The plant state is the agent state itself, shape (N, n)."""
        return x0.copy()

    def measured(self, state: np.ndarray) -> np.ndarray:
        """What telemetry reports: the full state, shape (N, n)."""
        return state

    def drive(self, u: np.ndarray) -> np.ndarray:
        """B Lambda u for held inputs u (N, m), shape (N, n) (m/s)."""
        return (self._b_lam @ u[..., None])[..., 0]

    def derivative(self, t: float, x: np.ndarray, drive: np.ndarray) -> np.ndarray:
        """x' for states x (N, n) and the held input's ``drive`` (N, n), shape (N, n) (m/s)."""
        rate = (self.a @ x[..., None])[..., 0] + drive
        if self._b_xi.shape[-1]:
            rate += (self._b_xi @ self.omega(x, t)[..., None])[..., 0]
        return rate
