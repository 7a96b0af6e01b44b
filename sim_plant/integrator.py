"""Classical fourth-order Runge-Kutta with the input held, step by step over a control period."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Dynamics(Protocol):
    """A plant x' = f(t, x, d(u)) whose input enters through a term d(u) that is fixed while u is held."""

    def drive(self, u: np.ndarray) -> np.ndarray:
        """d(u) for inputs u (N, m): computed once per held input."""
        ...

    def derivative(self, t: float, x: np.ndarray, drive: np.ndarray) -> np.ndarray:
        """x' at time t (s), same shape as x."""
        ...

    def measured(self, state: np.ndarray) -> np.ndarray:
        """Positions (N, n) of a plant state (m)."""
        ...


def rk4_step(plant: Dynamics, t: float, x: np.ndarray, drive: np.ndarray, dt: float) -> np.ndarray:
    """x(t + dt) with the input held (``drive`` = ``plant.drive(u)``), same shape as x."""
    k1 = plant.derivative(t, x, drive)
    k2 = plant.derivative(t + 0.5 * dt, x + 0.5 * dt * k1, drive)
    k3 = plant.derivative(t + 0.5 * dt, x + 0.5 * dt * k2, drive)
    k4 = plant.derivative(t + dt, x + dt * k3, drive)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate_held(plant: Dynamics, t: float, state: np.ndarray, u: np.ndarray, dt: float,
                   steps: int) -> tuple[np.ndarray, np.ndarray]:
    """``steps`` RK4 steps of ``dt`` (s) from time ``t`` (s) with inputs u (N, m) held.

    Returns
    -------
    state : ndarray
        The plant state at t + steps dt.
    path : ndarray, shape (steps, N, n)
        The measured positions after each step (m).
    """
    drive = plant.drive(u)
    path = []
    for step in range(steps):
        state = rk4_step(plant, t + step * dt, state, drive, dt)
        path.append(plant.measured(state))
    return state, np.stack(path)
