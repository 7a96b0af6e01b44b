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


def velocity_rows(
    directions: np.ndarray,
    scale: float,
    b_u0: np.ndarray,
    b_theta2: np.ndarray,
    centre: np.ndarray,
    radius: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Rows keeping B u(Delta) = b_u0 - b_theta2 Delta in the polytope of ``radius`` around ``centre``.

    Parameters
    ----------
    directions : ndarray, shape (R, n)
    scale : float
        Inscribed-polytope scale from :func:`inner_polytope`.
    b_u0 : ndarray, shape (n,)
        B u at Delta = 0 (m/s).
    b_theta2 : ndarray, shape (n, n)
        B theta_2.
    centre : ndarray, shape (n,)
        Zero for a speed limit, the previous command for a rate limit (m/s).
    radius : float
        v_max (m/s), or a_max T for a rate limit.

    Returns
    -------
    g_mat : ndarray, shape (R, n)
    g_vec : ndarray, shape (R,)
    """
    return -directions @ b_theta2, scale * radius - directions @ (b_u0 - centre)
