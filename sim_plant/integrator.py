"""Classical fourth-order Runge-Kutta step with the input held."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Dynamics(Protocol):
    """Anything with x' = f(t, x, u)."""

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray: ...


def rk4_step(plant: Dynamics, t: float, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """x(t + dt) for x' = f(t, x, u) with u held over the step (same shape as x)."""
    k1 = plant.derivative(t, x, u)
    k2 = plant.derivative(t + 0.5 * dt, x + 0.5 * dt * k1, u)
    k3 = plant.derivative(t + 0.5 * dt, x + 0.5 * dt * k2, u)
    k4 = plant.derivative(t + dt, x + dt * k3, u)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
