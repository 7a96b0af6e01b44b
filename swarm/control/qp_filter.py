"""QP-GCBF safety filter (eq. ZCBF_i) solved with PIQP.

    minimise    ||Delta - Delta*||^2
    subject to  G Delta <= g            (one row per barrier, each row normalised)

The unconstrained minimiser Delta* is returned without a solve when it already satisfies every
row (it is then the exact optimum).  An infeasible QP falls back to the least-violation problem

    minimise    ||Delta - Delta*||^2 + sum_c rho_c (s_c^2 + s_c),
    subject to  G_c Delta - s_c 1 <= g_c,  s_c >= 0     for each priority class c

which always has a solution.  Rows carry a priority class (obstacles, other agents, input limits)
whose weights rho_c differ by two orders of magnitude each, so a violation is pushed onto the
lowest class first: safety against obstacles keeps priority over inter-agent spacing, and both over
the speed and command-rate limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
import piqp

ROW_NORM_FLOOR = 1e-12
OBSTACLE, OTHER_AGENT, INPUT_LIMIT = 0, 1, 2
SLACK_WEIGHTS = {OBSTACLE: 1e8, OTHER_AGENT: 1e6, INPUT_LIMIT: 1e4}


class FilterStatus(Enum):
    """How the filter produced its answer."""

    INACTIVE = "inactive"
    SOLVED = "solved"
    INFEASIBLE = "infeasible"


@dataclass(slots=True)
class FilterResult:
    """Filtered reference input.

    Attributes
    ----------
    delta : ndarray, shape (n,)
        Delta^psi.
    status : FilterStatus
    violation : float
        Largest normalised constraint violation of ``delta`` (0 when feasible).
    """

    delta: np.ndarray
    status: FilterStatus
    violation: float


def normalise_rows(g_mat: np.ndarray, g_vec: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scale each constraint row to unit norm.

    Returns
    -------
    g_mat, g_vec : ndarray
        The normalised rows; rows of zero norm are returned as they came.
    degenerate : ndarray of bool, shape (K,)
        Rows whose norm was below ``ROW_NORM_FLOOR`` (constant constraints 0 <= g).
    """
    norms = np.sqrt(np.einsum("ij,ij->i", g_mat, g_mat))
    degenerate = norms < ROW_NORM_FLOOR
    scale = np.where(degenerate, 1.0, norms)
    return g_mat / scale[:, None], g_vec / scale, degenerate


def _new_solver() -> piqp.DenseSolver:
    solver = piqp.DenseSolver()
    solver.settings.verbose = False
    solver.settings.eps_abs = 1e-10
    solver.settings.eps_rel = 1e-10
    return solver


class GcbfFilter:
    """Per-agent QP-GCBF filter that keeps its PIQP workspace between steps.

    PIQP's ``update`` silently solves the old problem when the number of rows changes, so the
    solver is set up again whenever it does.

    Parameters
    ----------
    n : int
        Dimension of Delta.
    """

    def __init__(self, n: int):
        self.n = n
        self._hess = 2.0 * np.eye(n)
        self._solver: piqp.DenseSolver | None = None
        self._rows = -1
        self.solves = 0
        self.infeasible = 0

    def solve(self, delta_star: np.ndarray, g_mat: np.ndarray, g_vec: np.ndarray,
              classes: np.ndarray | None = None) -> FilterResult:
        """Project ``delta_star`` onto {Delta : G Delta <= g}.

        Parameters
        ----------
        delta_star : ndarray, shape (n,)
            Nominal reference input Delta*.
        g_mat : ndarray, shape (K, n)
        g_vec : ndarray, shape (K,)
        classes : ndarray of int, shape (K,), optional
            Priority class of each row (OBSTACLE, OTHER_AGENT, INPUT_LIMIT); all OBSTACLE if omitted.
        """
        g_mat, g_vec, degenerate = normalise_rows(g_mat, g_vec)
        if classes is None:
            classes = np.zeros(g_vec.size, dtype=int)
        if (degenerate & (g_vec < 0)).any():
            return self._fallback(delta_star, g_mat, g_vec, classes)
        if (g_mat @ delta_star <= g_vec).all():
            return FilterResult(delta_star.copy(), FilterStatus.INACTIVE, 0.0)
        self.solves += 1
        cost = -2.0 * delta_star
        if self._solver is None or g_mat.shape[0] != self._rows:
            self._solver = _new_solver()
            self._rows = g_mat.shape[0]
            self._solver.setup(P=self._hess, c=cost, G=g_mat, h_u=g_vec)
        else:
            self._solver.update(c=cost, G=g_mat, h_u=g_vec)
        status = self._solver.solve()
        if status == piqp.PIQP_SOLVED:
            delta = np.array(self._solver.result.x)
            return FilterResult(delta, FilterStatus.SOLVED, _violation(g_mat, g_vec, delta))
        return self._fallback(delta_star, g_mat, g_vec, classes)

    def _fallback(self, delta_star: np.ndarray, g_mat: np.ndarray, g_vec: np.ndarray, classes: np.ndarray) -> FilterResult:
        """Least-violation input, by priority class, when the constraints cannot all hold."""
        self.infeasible += 1
        n = self.n
        present = sorted(set(int(c) for c in classes))
        slots = {c: k for k, c in enumerate(present)}
        weights = np.array([SLACK_WEIGHTS[c] for c in present])
        size = n + len(present)
        hess = np.zeros((size, size))
        hess[:n, :n] = self._hess
        hess[n:, n:] = np.diag(2.0 * weights)
        cost = np.concatenate([-2.0 * delta_star, weights])
        g_ext = np.zeros((g_mat.shape[0], size))
        g_ext[:, :n] = g_mat
        g_ext[np.arange(g_mat.shape[0]), n + np.array([slots[int(c)] for c in classes], dtype=int)] = -1.0
        x_lb = np.concatenate([np.full(n, -np.inf), np.zeros(len(present))])
        solver = _new_solver()
        solver.setup(P=hess, c=cost, G=g_ext, h_u=g_vec, x_l=x_lb)
        solver.solve()
        delta = np.array(solver.result.x[:n])
        return FilterResult(delta, FilterStatus.INFEASIBLE, _violation(g_mat, g_vec, delta))


def _violation(g_mat: np.ndarray, g_vec: np.ndarray, delta: np.ndarray) -> float:
    if g_mat.shape[0] == 0:
        return 0.0
    return float(max(0.0, np.max(g_mat @ delta - g_vec)))


def halfspace_projection(delta_star: np.ndarray, row: np.ndarray, bound: float) -> np.ndarray:
    """Closed-form projection of ``delta_star`` onto {Delta : row . Delta <= bound}, shape (n,)."""
    excess = float(row @ delta_star - bound)
    if excess <= 0:
        return delta_star.copy()
    return delta_star - excess * row / float(row @ row)
