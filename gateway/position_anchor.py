"""A velocity setpoint anchored in position: the target an autopilot's position loop flies to.

A velocity-only setpoint is flown on the autopilot's velocity estimate alone, and nothing pulls
the vehicle back when that estimate drifts from its position estimate. PX4 SITL (SIH) does this:
over 5 s windows its vehicle flew up to 0.5 m/s off the setpoint that its own velocity estimate
said it was holding, and its position drifted with that. ArduCopter avoids it by design: in GUIDED
it integrates a velocity setpoint into a position target and flies its position loop with the
velocity as feed-forward. :class:`PositionAnchor` does the same for a firmware that does not, so
that the vehicle's reported position moves by the integral of the agent's commands:

    p(t + dt) = p(t) + u dt,          then |p - x| <= leash
    I(t + dt) = I(t) + K_i (p - x) dt, then |I| <= I_max
    target    = p + I

where ``x`` is the vehicle's reported position and ``u`` the commanded velocity. The firmware flies
``u + K_p (target - x)`` (PX4: ``MPC_XY_P``): a proportional-integral position loop around it, whose
integral ``I`` takes up a velocity estimate that stays off for seconds (in steady state
``I = -d / K_p`` for a velocity error ``d``, and ``x = p``), up to ``|d| = K_p I_max``. The leash
bounds the catch-up speed to ``K_p * leash`` above that and keeps a vehicle that cannot follow
(braking, a wall of wind) from being pulled back later over the distance it fell behind; it does not
bound ``I``, which a lasting error larger than ``K_p * leash`` (wind, a bias) needs.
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
    integral_limit : float
        I_max (m), >= 0: the largest the integral grows.
    """

    def __init__(self, leash: float, integral_gain: float = 0.0, integral_limit: float = 0.0):
        if not leash > 0.0:
            raise ValueError(f"leash must be > 0 m, not {leash!r}")
        if not (integral_gain >= 0.0 and integral_limit >= 0.0):
            raise ValueError(f"integral_gain (1/s) and integral_limit (m) must be >= 0, not {integral_gain!r}, "
                             f"{integral_limit!r}")
        self.leash, self.integral_gain, self.integral_limit = leash, integral_gain, integral_limit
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
            commanded = _within(self._commanded + self._velocity * dt, position, self.leash)
            self._integral = _within(self._integral + self.integral_gain * (commanded - position) * dt,
                                     np.zeros(2), self.integral_limit)
        self._commanded, self._velocity, self._at = commanded, np.asarray(velocity, dtype=float).copy(), now
        return commanded + self._integral

    def reset(self) -> None:
        """Anchor the next target at the vehicle's position (a hold stops where the vehicle is); the
        integral, the vehicle's own velocity error, is kept."""
        self._commanded = None


def _within(point: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """``point`` moved toward ``centre`` until it is within ``radius`` of it."""
    offset = point - centre
    distance = float(np.linalg.norm(offset))
    return point if distance <= radius else centre + offset * (radius / max(distance, 1e-300))
