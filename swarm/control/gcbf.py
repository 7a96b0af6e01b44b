"""Rows of the QP-GCBF constraint on the reference model, linear in Delta.

The constraint dh/dz^T z' >= -alpha_0 h(z) + upsilon with z' = d - B Theta Delta becomes

    (dh/dz^T B Theta) Delta <= dh/dz^T d + alpha_0 h(z) - upsilon

and keeps {h(z) >= upsilon / alpha_0} forward invariant in continuous time.
"""

from __future__ import annotations

import numpy as np


def obstacle_rows(
    h_z: np.ndarray,
    grad_z: np.ndarray,
    drift_without_delta: np.ndarray,
    b_theta: np.ndarray,
    alpha0: float,
    upsilon: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Constraint rows G Delta <= g for K barriers.

    Parameters
    ----------
    h_z : ndarray, shape (K,)
        Barrier values at z.
    grad_z : ndarray, shape (K, n)
        Barrier gradients at z.
    drift_without_delta : ndarray, shape (n,)
        z' at Delta = 0 (m/s).
    b_theta : ndarray, shape (n, n)
        B Theta.
    alpha0 : float
        Class-K gain (1/s).
    upsilon : ndarray, shape (K,)
        Safety buffer per barrier (units of h per second).

    Returns
    -------
    g_mat : ndarray, shape (K, n)
    g_vec : ndarray, shape (K,)
    """
    g_mat = grad_z @ b_theta
    g_vec = grad_z @ drift_without_delta + alpha0 * h_z - upsilon
    return g_mat, g_vec
