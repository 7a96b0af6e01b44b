"""A braking class-K function for the pair condition, between vehicles that cannot stop at once.

The linear pair condition dh/dt >= -responsibility alpha h, h = d^2 - D^2, lets an agent close on
another at responsibility alpha (d^2 - D^2) / (2 d): at alpha = 0.3 1/s, which a copter's 2.5 m/s^2
needs (the braking it asks for is alpha times the speed), an agent 1.7 m outside the pair distance
D = 3 m may close by 0.2 m/s, and one 8 m behind another may follow it at 0.7 m/s (the other's motion
is not in the condition) - a swarm flying in file falls apart. What vehicles need is to be able to
stop in the gap they have: with a reaction time tau (s) before they brake at a (m/s^2), a closing
speed v stops within

    s = v tau + v^2 / (2 a),     so     v_max(s) = a (sqrt(tau^2 + 2 s / a) - tau).

With this function each agent keeps its share of the closing speed on the gap s = d - D,

    dd/dt >= -responsibility alpha_b(s),     alpha_b(s) = max(alpha (d^2 - D^2) / (2 d), v_max(s)),

that is dh/dt >= -responsibility max(alpha, 2 d / (d + D) v_max(s) / s) h. alpha_b is a class-K
function of the gap (continuous, increasing, zero at zero: the condition keeps h >= 0 as the linear
one does), never below the linear one, linear near contact with slope 1/tau and growing as
sqrt(2 a s) far from it. Along v_max the deceleration it asks for is a (1 - tau / sqrt(tau^2 +
2 s / a)) < a: every braking the condition asks for is within a, where the linear condition asks
for alpha times the speed.

Why not for the obstacles: a vehicle whose link is lost flies its last setpoint until the
autopilot's timeout (3 s on ArduCopter), then brakes. Against another agent the controlled one still
steers clear of where the lost one is reckoned to be; against an obstacle nothing does. The linear
alpha0 = 0.3 1/s is a time to contact of 1 / alpha0 = 3.3 s at the closing speed it allows, longer
than the timeout; v_max with tau = 1 s is not (a copter of ``copter_4`` that went silent passing an
obstacle at the speed v_max allows grazed it, h = -0.008 m), and with tau = 3 s it is no faster than
the linear condition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Braking:
    """The braking class-K function of the module.

    Attributes
    ----------
    accel : float
        a, the deceleration the vehicles can hold (m/s^2).
    reaction : float
        tau, the time before they brake (s): their lag, the control period and the network's age.
    """

    accel: float
    reaction: float

    def slope(self, alpha: float) -> float:
        """alpha_b'(0) = max(alpha, 1/tau) (1/s): the Lipschitz constant of alpha_b, for the safety buffer."""
        return max(alpha, 1.0 / self.reaction)

    def rate(self, s: np.ndarray) -> np.ndarray:
        """v_max(s) / s (1/s) at distances s (m), any shape; 1/tau, its limit at 0, where s <= 0."""
        a, tau = self.accel, self.reaction
        s = np.asarray(s, dtype=float)
        ahead = s > 1e-9
        gap = np.where(ahead, s, 1.0)
        return np.where(ahead, a * (np.sqrt(tau * tau + 2.0 * gap / a) - tau) / gap, 1.0 / tau)
