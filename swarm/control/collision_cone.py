"""The collision-cone condition for circles in the plane: a row that lets an agent fly past an
obstacle at any speed on a line that stays clear of it, in place of the barrier condition's limit on
its closing speed.

Why: the barrier condition dh/dt >= -alpha0 h (h the distance to the tube's edge) holds the speed
at which an agent closes on an obstacle to alpha0 h, whatever its heading. An agent that passes a
circle of radius R at a clearance c on a straight line closes on it at v s / sqrt(R'^2 + s^2)
(R' = R + c, s the distance to the point abeam), which at alpha0 = 0.3 1/s and c = 1.2 m caps v at
1.2-1.4 m/s over the last 3-5 m before that point: the condition turns it aside or slows it where it
would miss the obstacle anyway.

The condition kept instead is what alpha0 stands for (a time to contact of tau = 1 / alpha0 s, which
covers a vehicle that flies its last setpoint until its autopilot's timeout): the straight line the
agent's motion takes stays out of the circle for tau seconds. With p = c_k - z the circle's centre
seen from the reference z and R_k its radius (grown to the buffer's level set), the velocities that
break it form the truncated cone

    VO = { v : ||t v - p|| <= R_k for some t in (0, tau] },

convex, bounded near the apex by the circle of centre p / tau and radius R_k / tau. Its complement
is not convex; the row is the half-plane tangent to VO at the point of its boundary nearest to the
agent's own last velocity v_0 (the reciprocal-velocity-obstacle construction, van den Berg et al.
2011, for an obstacle that does not move): n^T v >= n^T q, with q that point and n the normal out of
VO. Every velocity it allows is outside VO, so each held step z_{k+1} = z_k + T v (T <= tau) ends
outside the circle: h >= 0 holds at any sampling rate, as with the barrier condition.

What it gives and what it does not: at v_0 = 0 the row is the barrier condition's (closing speed at
most alpha0 h); every velocity that condition allows is outside VO, so a v_0 it allows the row
allows too, and an agent may keep a heading that misses the circle at any speed; a heading into
the circle is cut back to the nearest that misses it, which can be a turn rather than a slow-down. It does not bound the lateral acceleration of an
agent that grazes the edge at speed (v^2 / R_k, as the barrier condition does not): the planned
transit's clearance keeps the plan off the edge. Circles only, in the plane; ellipses and walls keep
the barrier condition.
"""

from __future__ import annotations

import numpy as np


def cone_halfplane(offset: np.ndarray, radius: float, horizon: float,
                   velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The half-plane {v : n^T (v - q) >= 0} of the module for one circle, as (n, q), each shape (2,);
    None when the agent is inside the circle (the barrier condition's row then stands).

    Parameters
    ----------
    offset : ndarray, shape (2,)
        p = centre - z (m).
    radius : float
        R_k (m).
    horizon : float
        tau (s).
    velocity : ndarray, shape (2,)
        v_0, the velocity the half-plane is tangent for (m/s).
    """
    dist2, r2 = float(offset @ offset), radius * radius
    if dist2 <= r2:
        return None
    w = velocity - offset / horizon  # from the centre of the cut-off circle to v_0
    w2, along = float(w @ w), float(w @ offset)
    if along < 0.0 and along * along > r2 * w2:  # nearest on the cut-off circle
        normal = w / np.sqrt(w2)
        return normal, offset / horizon + radius / horizon * normal
    leg = np.sqrt(dist2 - r2)
    if offset[0] * w[1] - offset[1] * w[0] > 0.0:  # nearest on the left leg (seen from z)
        direction = np.array([offset[0] * leg - offset[1] * radius, offset[0] * radius + offset[1] * leg]) / dist2
        normal = np.array([-direction[1], direction[0]])
    else:  # on the right leg
        direction = np.array([offset[0] * leg + offset[1] * radius, -offset[0] * radius + offset[1] * leg]) / dist2
        normal = np.array([direction[1], -direction[0]])
    return normal, float(velocity @ direction) * direction


def cone_bounds(z: np.ndarray, centers: np.ndarray, radii: np.ndarray, horizon: float,
                velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows of every circle as n_k^T v >= b_k: (normals (K, 2), b (K,) in m/s, usable (K,) bool;
    False where z is inside circle k)."""
    count = len(radii)
    normals, bounds, usable = np.zeros((count, 2)), np.zeros(count), np.zeros(count, dtype=bool)
    for k in range(count):
        half = cone_halfplane(centers[k] - z, float(radii[k]), horizon, velocity)
        if half is not None:
            normals[k], bounds[k], usable[k] = half[0], float(half[0] @ half[1]), True
    return normals, bounds, usable
