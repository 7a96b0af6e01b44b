"""Small linear-algebra helpers used by the gain design."""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_lyapunov


def solve_lyapunov(a_m: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``A_m^T X + X A_m = rhs`` for symmetric X.

    Parameters
    ----------
    a_m : ndarray, shape (n, n)
        A Hurwitz matrix (the solution is unique when it is).
    rhs : ndarray, shape (n, n)
        Symmetric right-hand side.

    Returns
    -------
    ndarray, shape (n, n)
        The symmetrised solution.
    """
    x = solve_continuous_lyapunov(a_m.T, rhs)
    return 0.5 * (x + x.T)


def min_eig(sym: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part of ``sym``."""
    return float(np.linalg.eigvalsh(0.5 * (sym + sym.T))[0])


def max_real_eig(mat: np.ndarray) -> float:
    """Largest real part of the eigenvalues of ``mat`` (negative when Hurwitz)."""
    return float(np.max(np.linalg.eigvals(mat).real))


def as_matrix(value: float | np.ndarray, rows: int, cols: int | None = None) -> np.ndarray:
    """Turn a scalar into ``value * I`` (rows x cols) and pass matrices through as float arrays."""
    cols = rows if cols is None else cols
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr) * np.eye(rows, cols)
    return arr.reshape(rows, cols).astype(float)
