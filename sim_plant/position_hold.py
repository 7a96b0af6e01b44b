"""A proportional-integral position hold: the velocity a vehicle flies to stay where it is told.

What an autopilot's position loop does when its commands stop, and what the bundled plant does for
the paper's vehicles, which have none of their own: for a hold point ``p`` and the vehicle at ``x``,

    e = p - x,    I(t + dt) = I(t) + e dt,    v = K_p e + K_i I

On a plant x' = A x + Lambda v + d (the paper's plant with B u = v; A, Lambda unknown to the hold,
d a bounded disturbance) the error obeys e'' + (Lambda K_p - A) e' + Lambda K_i e = -d' per axis
(A, Lambda scalar on each axis): the hold is stable when Lambda K_p > A and K_i > 0, and takes up a
constant disturbance and the A p that zero velocity cannot (e = 0, I = -(A p + d) / (Lambda K_i)).
The paper's plant (A = 0.25/s, Lambda = 0.7) under K_p = 15/s, K_i = 20/s^2: roots -1.62 and -8.63.
Flown with the velocity held over each control period T, as the plant flies it, the proportional
part also needs Lambda K_p T < 2 (here: control rates above 5.3 Hz; the shipped scenarios' are 20 Hz
and up).

A hold starts from zero integral, so it stops a vehicle in motion at once (the paper's vehicles are
first order: their velocity is their input): it must not carry on the velocity the vehicle was
flying, which had it travel on by v / sqrt(Lambda K_i)-ish before turning back (2 m from 5 m/s under
K_p = 3/s, K_i = 1/s^2, into an obstacle). What it gives up is the first moments' fall-off by
(A p + d) / (Lambda K_p - A) while the integral builds up; stiff gains keep that small.
"""

from __future__ import annotations

import numpy as np


class PositionHold:
    """Holds one vehicle at a point.

    Parameters
    ----------
    gain : float
        K_p (1/s), > 0.
    integral_gain : float
        K_i (1/s^2), >= 0.
    """

    def __init__(self, gain: float, integral_gain: float):
        if not (gain > 0.0 and integral_gain >= 0.0):
            raise ValueError(f"gain must be > 0 (1/s) and integral_gain >= 0 (1/s^2), not {gain!r}, {integral_gain!r}")
        self.gain, self.integral_gain = gain, integral_gain
        self.point: np.ndarray | None = None  # p (m); None: not holding
        self._integral: np.ndarray | None = None  # I (m s)

    @property
    def holding(self) -> bool:
        return self.point is not None

    def hold(self, point: np.ndarray) -> None:
        """Hold at ``point`` (m) from now on, the integral from zero."""
        self.point = np.array(point, dtype=float)
        self._integral = np.zeros_like(self.point)

    def release(self) -> None:
        """Stop holding (the vehicle flies its setpoints again)."""
        self.point = self._integral = None

    def velocity(self, x: np.ndarray, dt: float) -> np.ndarray:
        """The velocity to fly for the next ``dt`` s (m/s) with the vehicle at ``x`` (m); when it was not
        holding yet, it holds at ``x`` from now."""
        if self.point is None or self._integral is None:
            self.hold(x)
        assert self.point is not None and self._integral is not None
        error = self.point - x
        self._integral = self._integral + error * dt
        return self.gain * error + self.integral_gain * self._integral
