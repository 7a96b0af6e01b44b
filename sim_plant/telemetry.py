"""What a vehicle reports and accepts over MAVLink, as numbers: float32 positions, velocities, setpoints.

LOCAL_POSITION_NED carries float32 x, y, z, vx, vy, vz and SET_POSITION_TARGET_LOCAL_NED float32
velocities; the single-process simulator applies the same rounding so that a networked run in
lockstep reproduces it exactly.
"""

from __future__ import annotations

import numpy as np


def measure(x: np.ndarray, x_prev: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Reported position and velocity, rounded to float32 and returned as float64.

    Parameters
    ----------
    x, x_prev : ndarray, shape (..., n)
        True position at this and at the previous report (m).
    period : float
        Time between the two reports (s); the velocity is their difference quotient.
    """
    return (np.asarray(x, dtype=np.float32).astype(float),
            np.asarray((x - x_prev) / period, dtype=np.float32).astype(float))


def setpoint(u: np.ndarray) -> np.ndarray:
    """A commanded velocity as the vehicle receives it: rounded to float32, as float64."""
    return np.asarray(u, dtype=np.float32).astype(float)
