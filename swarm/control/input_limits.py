"""Speed and command-rate limits as linear rows on the commanded velocity B u(Delta).

u(Delta) = u0 - theta_2 Delta is affine in Delta, so a polytope inside the ball ||B u|| <= v becomes
rows of the QP: the limit is part of the solution the reference model also sees, instead of a clip
after it (a clip alone makes the plant lag its reference and winds the adaptive law up).
"""

from __future__ import annotations

import math

import numpy as np


def inner_polytope(n: int) -> tuple[np.ndarray, float]:
    """Directions D (rows, unit) and scale c with {v : D v <= c r} inside the ball ||v|| <= r.

    2-D: the regular octagon inscribed in the circle (c = cos(pi/8)); other n: the cube
    inscribed in the ball (D = +-e_k, c = 1/sqrt(n)).
    """
    if n == 2:
        angles = np.arange(8) * (np.pi / 4)
        return np.stack([np.cos(angles), np.sin(angles)], axis=1), math.cos(math.pi / 8)
    eye = np.eye(n)
    return np.vstack([eye, -eye]), 1.0 / math.sqrt(n)


def velocity_rows(d_b: np.ndarray, theta2: np.ndarray, offset: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows keeping the commanded velocity B u(Delta) = B u0 - B theta_2 Delta in a polytope.

    The polytope {v : D (v - centre) <= c r} (directions D and scale c from :func:`inner_polytope`)
    becomes the rows (-D B theta_2) Delta <= c r - D (B u0 - centre).

    Parameters
    ----------
    d_b : ndarray, shape (R, m)
        D B.
    theta2 : ndarray, shape (m, n)
        theta_2.
    offset : ndarray, shape (R,)
        D (B u0 - centre) (m/s): the centre is zero for a speed limit and the previous command for
        a rate limit.
    bound : float
        c v_max (m/s), or c a_max T for a rate limit.

    Returns
    -------
    g_mat : ndarray, shape (R, n)
    g_vec : ndarray, shape (R,)
    """
    return -d_b @ theta2, bound - offset
