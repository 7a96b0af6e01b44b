"""Multicopter velocity tracking, fitted to ArduCopter SITL in GUIDED (DESIGN.md section 4).

Horizontal motion only (n = 2 in the scenarios; the model is dimension-generic); altitude is held
by the autopilot and not modelled.  Per vehicle the state is position p, velocity v and
acceleration a; the commanded velocity u becomes the target v_t = Lambda u + Xi omega (an
actuation error and a velocity bias), tracked as an acceleration- and jerk-limited ramp:

    a_des = sat(k_v (v_t - v), a_max),   a' = sat(k_a (a_des - a), j_max),   v' = a,   p' = v + w(t)

with w(t) = wind + gust_amplitude sin(2 pi t / gust_period).  With k_v = 1.4/s, k_a = 4/s,
a_max = 2.5 m/s^2 and j_max = 5 m/s^3 a 0 -> 2 m/s step reaches 50 % at 0.73 s and 90 % at 1.42 s
(SITL: ~0.8 s and ~1.4 s) with 0.7 % overshoot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swarm.control.regressors import Omega


def _saturate(vec: np.ndarray, limit: float) -> np.ndarray:
    """Scale each row of ``vec`` (N, n) to norm <= limit."""
    norm = np.linalg.norm(vec, axis=-1, keepdims=True)
    return vec * np.minimum(1.0, limit / np.maximum(norm, 1e-12))


@dataclass(frozen=True)
class CopterPlant:
    """N velocity-commanded copters.

    Attributes
    ----------
    lam : ndarray, shape (N, n, n)
        Velocity-command effectiveness Lambda.
    xi : ndarray, shape (N, n, p)
        Weights of omega (with omega = constant, a velocity bias in m/s).
    omega : Omega
    accel_limit, jerk_limit : float
        a_max (m/s^2) and j_max (m/s^3).
    velocity_gain, accel_gain : float
        k_v and k_a (1/s).
    wind : ndarray, shape (n,)
        Constant wind (m/s).
    gust_amplitude : ndarray, shape (n,)
    gust_period : float
        Period of the sinusoidal gust (s).
    """

    lam: np.ndarray
    xi: np.ndarray
    omega: Omega
    accel_limit: float
    jerk_limit: float
    velocity_gain: float
    accel_gain: float
    wind: np.ndarray
    gust_amplitude: np.ndarray
    gust_period: float
    dim: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "dim", self.lam.shape[-1])

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """At rest at positions x0 (N, n): state [p, v, a], shape (N, 3n)."""
        return np.hstack([x0, np.zeros_like(x0), np.zeros_like(x0)])

    def measured(self, state: np.ndarray) -> np.ndarray:
        """Positions p, shape (N, n) (m)."""
        return state[:, : self.dim]

    def drive(self, u: np.ndarray) -> np.ndarray:
        """Lambda u, the velocity target of held commands u (N, n) before the bias, shape (N, n) (m/s)."""
        return (self.lam @ u[..., None])[..., 0]

    def derivative(self, t: float, state: np.ndarray, drive: np.ndarray) -> np.ndarray:
        """d/dt [p, v, a] for the held commands' ``drive`` (N, n), shape (N, 3n)."""
        n = self.dim
        p, v, a = state[:, :n], state[:, n:2 * n], state[:, 2 * n:]
        target = drive + (self.xi @ self.omega(p, t)[..., None])[..., 0] if self.xi.shape[-1] else drive
        a_des = _saturate(self.velocity_gain * (target - v), self.accel_limit)
        jerk = _saturate(self.accel_gain * (a_des - a), self.jerk_limit)
        air = self.wind + self.gust_amplitude * math.sin(2.0 * math.pi * t / self.gust_period)
        return np.hstack([v + air, a, jerk])
