"""Search for P in the LMI of Remark 3 when the Lyapunov solution for the given Q fails eq. (P b)."""

from __future__ import annotations

import numpy as np

from swarm.control.linalg import min_eig


def _unpack(params: np.ndarray, n: int) -> np.ndarray:
    """Symmetric P with trace 1 from n(n+1)/2 - 1 free parameters."""
    p = np.zeros((n, n))
    iu = np.triu_indices(n)
    full = np.append(params, 0.0)
    p[iu] = full
    p = p + np.triu(p, 1).T
    diag = np.diag(p).copy()
    diag[-1] = 1.0 - diag[:-1].sum()
    p[np.diag_indices(n)] = diag
    return p


def _margin(p: np.ndarray, a_m: np.ndarray, m_mat: np.ndarray) -> float:
    """Smallest eigenvalue over the three LMI blocks (concave in P)."""
    return min(min_eig(p), min_eig(-(a_m.T @ p + p @ a_m)), min_eig(m_mat @ p + p @ m_mat.T))


def search_p_lmi(a_m: np.ndarray, m_mat: np.ndarray) -> np.ndarray | None:
    """Find P > 0 with A_m^T P + P A_m < 0 and M P + P M^T >= 0.

    Maximises the concave margin min(eig P, eig -(A_m^T P + P A_m), eig(M P + P M^T)) over
    symmetric P with trace 1 (a convex problem in the entries of P).

    Parameters
    ----------
    a_m : ndarray, shape (n, n)
        Hurwitz reference-model matrix.
    m_mat : ndarray, shape (n, n)
        M = R^-1 B B^T.

    Returns
    -------
    ndarray, shape (n, n) or None
        A feasible P (trace 1), or None when the best margin found is not positive for the
        first two blocks and non-negative for the third.
    """
    from scipy.optimize import minimize  # heavy to load, and only designs that fail eq. (P b) need it

    n = a_m.shape[0]
    p0 = np.eye(n) / n
    x0 = p0[np.triu_indices(n)][:-1]
    res = minimize(lambda v: -_margin(_unpack(v, n), a_m, m_mat), x0, method="Nelder-Mead",
                   options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000 * max(1, x0.size)})
    p = _unpack(res.x, n)
    ok = min_eig(p) > 0 and min_eig(-(a_m.T @ p + p @ a_m)) > 0 and min_eig(m_mat @ p + p @ m_mat.T) >= -1e-9
    return p if ok else None
