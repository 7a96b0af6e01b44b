"""Rows of the QP-GCBF constraints on the reference model, linear in Delta.

Every barrier condition has the form dh/dz^T (motion of z) >= -a h(z) + b with the motion affine
in Delta, motion = f - M Delta, so that it becomes the row

    (dh/dz^T M) Delta <= dh/dz^T f + a h(z) - b.

Continuous form (the paper's): motion = z' = d - B Theta Delta, a = alpha_0, b = upsilon; it keeps
{h(z) >= upsilon / alpha_0} forward invariant in continuous time.

Sampled form: motion = z_{k+1}(Delta) - z_k over one held period T (exact for the held reference
model), a = alpha_0 T, b = upsilon T.  For a convex h, h(z_{k+1}) >= h(z_k) + dh^T (z_{k+1} - z_k),
so the row guarantees h(z_{k+1}) >= (1 - alpha_0 T) h(z_k) + upsilon T: a discrete-time barrier
condition that holds at any sampling rate with alpha_0 T < 1 (every obstacle shape here is convex).
"""

from __future__ import annotations

import numpy as np


def barrier_rows(
    h: np.ndarray,
    grad: np.ndarray,
    free_motion: np.ndarray,
    motion_map: np.ndarray,
    decay: float | np.ndarray,
    offset: float | np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Rows G Delta <= g of dh^T (free_motion - motion_map Delta) >= -decay h + offset.

    Parameters
    ----------
    h : ndarray, shape (K,)
        Barrier values at z.
    grad : ndarray, shape (K, n)
        Barrier gradients at z.
    free_motion : ndarray, shape (n,)
        Motion of z at Delta = 0 (m/s continuous, m sampled).
    motion_map : ndarray, shape (n, n)
        M with motion = free_motion - M Delta.
    decay : float or ndarray, shape (K,)
        alpha_0 (continuous, 1/s) or alpha_0 T (sampled, dimensionless).
    offset : float or ndarray, shape (K,)
        Buffer term b (units of h per second continuous, of h sampled).

    Returns
    -------
    g_mat : ndarray, shape (K, n)
    g_vec : ndarray, shape (K,)
    """
    return grad @ motion_map, grad @ free_motion + decay * h - offset
