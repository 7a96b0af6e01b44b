"""A velocity setpoint anchored in position: the target an autopilot's position loop flies to.

A velocity-only setpoint is flown on the autopilot's velocity estimate alone, and nothing pulls
the vehicle back when that estimate drifts from its position estimate. PX4 SITL (SIH) does this:
over 5 s windows its vehicle flew up to 0.5 m/s off the setpoint that its own velocity estimate
said it was holding, and its position drifted with that. ArduCopter avoids it by design: in GUIDED
it integrates a velocity setpoint into a position target and flies its position loop with the
velocity as feed-forward. :class:`PositionAnchor` does the same for a firmware that does not, so
that the vehicle's reported position moves by the integral of the agent's commands:

    p(t + dt) = p(t) + u dt,          then |p - x| <= leash
    I(t + dt) = I(t) + K_i (p - x) dt, then |I| <= leash
    target    = p + I,                then |target - x| <= leash

where ``x`` is the vehicle's reported position and ``u`` the commanded velocity. The firmware flies
``u + K_p (target - x)`` (PX4: ``MPC_XY_P``): a proportional-integral position loop around it, whose
integral ``I`` takes up a velocity estimate that stays off for seconds (in steady state
``I = d / K_p`` for a velocity error ``d``, and ``x = p``). The leash bounds the catch-up speed to
``K_p * leash`` above the command and keeps a vehicle that cannot follow (braking, a wall of wind)
from being pulled back later over the distance it fell behind.
"""

from __future__ import annotations

import numpy as np


class PositionAnchor:
    """Integrates horizontal velocity setpoints into a leashed position target.

    Parameters
    ----------
    leash : float
        Largest distance of the target from the vehicle's reported position (m), > 0.
    integral_gain : float
        K_i (1/s), >= 0: the rate at which the distance from ``p`` to the vehicle is integrated.
    """

    def __init__(self, leash: float, integral_gain: float = 0.0):
        if not leash > 0.0:
            raise ValueError(f"leash must be > 0 m, not {leash!r}")
        if not integral_gain >= 0.0:
            raise ValueError(f"integral_gain must be >= 0 1/s, not {integral_gain!r}")
        self.leash, self.integral_gain = leash, integral_gain
        self._commanded: np.ndarray | None = None  # p: the integral of the commands (m)
        self._integral = np.zeros(2)  # I (m)
        self._velocity = np.zeros(2)
        self._at = 0.0

    def target(self, now: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """The position target for a setpoint of ``velocity`` sent at ``now``.

        Parameters
        ----------
        now : float
            Send time (s, monotonic).
        position : ndarray, shape (2,)
            The vehicle's newest reported position, in the frame of the setpoints (m).
        velocity : ndarray, shape (2,)
            The commanded velocity (m/s), flown from now until the next setpoint.

        Returns
        -------
        ndarray, shape (2,)
            The target p + I (m), where p is the previous p advanced by the previous setpoint's
            velocity over the time since it was sent, or ``position`` after :meth:`reset` and at the
            first call.
        """
        position = np.asarray(position, dtype=float)
        if self._commanded is None:
            commanded = position.copy()
        else:
            dt = max(0.0, now - self._at)
            commanded = self._leashed(self._commanded + self._velocity * dt, position)
            self._integral = self._leashed(self._integral + self.integral_gain * (commanded - position) * dt,
                                           np.zeros(2))
        self._commanded, self._velocity, self._at = commanded, np.asarray(velocity, dtype=float).copy(), now
        return self._leashed(commanded + self._integral, position)

    def _leashed(self, point: np.ndarray, centre: np.ndarray) -> np.ndarray:
        """``point`` moved toward ``centre`` until it is within ``leash`` of it."""
        offset = point - centre
        distance = float(np.linalg.norm(offset))
        return point if distance <= self.leash else centre + offset * (self.leash / distance)

    def reset(self) -> None:
        """Anchor the next target at the vehicle's position (a hold stops where the vehicle is); the
        integral, the vehicle's own velocity error, is kept."""
        self._commanded = None
