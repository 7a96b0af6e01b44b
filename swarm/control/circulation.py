"""Deadlock resolution: a right-hand circulation of the nominal motion around what blocks it.

A barrier filter stops an agent where its nominal motion points straight into an active constraint
(an obstacle's tube, or another agent whose barrier pushes back): the filter removes the part of
the motion that goes in, nothing is left, and the agent rests short of its goal - a stationary point
of the filtered dynamics that is not the goal. Here, before the filter, the part of the nominal
motion m that goes into each nearby constraint is turned to the agent's right, along the tangent
t = R(+90 deg) g / ||g|| of the constraint's outward normal g, in proportion to how near it is:

    m' = m + gain ||m|| sum_c w_c a_c t_c,   w_c = clip(1 - d_c / reach, 0, 1),
                                            a_c = clip((cos_c - 1/2) / (1/2), 0, 1),

with d_c = h_c / ||g_c|| the first-order distance to the constraint's boundary and cos_c the cosine
of the angle between m and the way in (-g_c): only a motion within 60 degrees of head-on is turned
(a glancing one the filter slides along by itself), fully when head-on. At another agent what
counts is the closing motion, m less the other's: an agent that follows one moving the same way is
not turned, one that closes on an agent at rest is. The filter then
takes out the part that still goes in, and the rest slides the agent along the constraint. Two
agents that meet head on both turn to their right and pass each other, as in traffic; an agent
pressed against an obstacle by a neighbour slides round it. The filter keeps the last word: the
circulation only changes the nominal input, so every barrier condition holds as before.

What it guarantees: no stationary point where a single constraint is active and the nominal motion
is not tangent to it (the turned motion has a tangential part there). What it does not: a gap too
narrow for the agents, or a ring of constraints that encloses an agent, still stops it (reported
``stalled``); and the turn may lengthen a path that the filter alone would have slid along anyway.
Defined in the plane (n = 2).
"""

from __future__ import annotations

import numpy as np

HEAD_ON = 0.5  # the turn starts where the motion heads within 60 degrees of straight in, full when straight in
TURN = np.array([[0.0, -1.0], [1.0, 0.0]])  # R(+90 deg): (g_x, g_y) -> (-g_y, g_x), right of a heading -g


def circulate(motion: np.ndarray, values: np.ndarray, gradients: np.ndarray, reach: float, gain: float,
              others: np.ndarray | None = None) -> np.ndarray:
    """The nominal motion turned to the agent's right at every constraint within ``reach``.

    Parameters
    ----------
    motion : ndarray, shape (2,)
        Nominal motion m (m/s, or m per step).
    values : ndarray, shape (K,)
        Barrier values h_c at the agent (>= 0 outside the constraint).
    gradients : ndarray, shape (K, 2)
        Their gradients g_c (the outward normals).
    reach : float
        Distance (m) from a constraint's boundary at which the turn starts.
    gain : float
        Share of the blocked motion turned tangential (1: all of it).
    others : ndarray, shape (K, 2), optional
        The motion of each constraint in the units of ``motion`` (another agent's; zero for an
        obstacle, the default): what counts is how the agent closes on it, m - others_c.

    Returns
    -------
    ndarray, shape (2,)
        m', the same length units as ``motion``.
    """
    norms = np.linalg.norm(gradients, axis=1)
    speed = float(np.linalg.norm(motion))
    usable = norms > 1e-12
    if speed < 1e-12 or not usable.any():
        return motion
    g = gradients[usable] / norms[usable, None]
    distance = np.maximum(values[usable], 0.0) / norms[usable]
    weight = np.clip(1.0 - distance / reach, 0.0, 1.0)
    closing = motion if others is None else motion - others[usable]
    into = -(g * closing).sum(axis=-1) / speed  # the cosine of the way in, for an obstacle
    head_on = np.clip((into - HEAD_ON) / (1.0 - HEAD_ON), 0.0, 1.0)
    return motion + gain * speed * ((weight * head_on)[:, None] * (g @ TURN.T)).sum(axis=0)
