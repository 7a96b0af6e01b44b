"""QP-GCBF safety filter (eq. ZCBF_i) solved with PIQP.

    minimise    ||Delta - Delta*||^2
    subject to  G Delta <= g            (one row per barrier, each row normalised)

The unconstrained minimiser Delta* is returned without a solve when it already satisfies every
row (it is then the exact optimum).  When it does not, the projection of Delta* onto each violated
row's boundary is tried first: one that satisfies every other row is the exact optimum (the KKT
conditions hold with that row alone active, its multiplier 2 * excess > 0; the objective is strictly
convex, so the optimum is unique).  Otherwise PIQP solves the QP.  An infeasible QP falls back to the
least-violation problem

    minimise    ||Delta - Delta*||^2 + sum_c rho_c (s_c^2 + s_c),
    subject to  G_c Delta - s_c 1 <= g_c,  s_c >= 0     for each priority class c

which always has a solution.  Rows carry a priority class (obstacles, other agents, the keep-in
ball, input limits) whose weights rho_c differ by two orders of magnitude (one between the keep-in
and the limits), so a violation is pushed onto the lowest class first: safety against obstacles
keeps priority over inter-agent spacing, both over staying within the authority radius, and all
over the speed and command-rate limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
import piqp

ROW_NORM_FLOOR = 1e-12
ACTIVE_ROW_TOL = 1e-10  # a projection may exceed another row by this much (PIQP's own tolerance)
OBSTACLE, OTHER_AGENT, KEEP_IN, INPUT_LIMIT = 0, 1, 2, 3
SLACK_WEIGHTS = {OBSTACLE: 1e8, OTHER_AGENT: 1e6, KEEP_IN: 1e5, INPUT_LIMIT: 1e4}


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
    scale = np.where(degenerate, 1.0, norms) if degenerate.any() else norms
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
              classes: Sequence[tuple[int, int]] | None = None) -> FilterResult:
        """Project ``delta_star`` onto {Delta : G Delta <= g}.

        Parameters
        ----------
        delta_star : ndarray, shape (n,)
            Nominal reference input Delta*.
        g_mat : ndarray, shape (K, n)
        g_vec : ndarray, shape (K,)
        classes : sequence of (int, int), optional
            Priority class (OBSTACLE, OTHER_AGENT, KEEP_IN, INPUT_LIMIT) and row count of each block of
            consecutive rows, counts adding up to K; all rows OBSTACLE if omitted.

        Delta* is checked against the rows as given (a positive row scale does not change which
        rows hold); they are normalised only when a QP is left to solve.
        """
        if (g_mat @ delta_star <= g_vec).all():
            return FilterResult(delta_star.copy(), FilterStatus.INACTIVE, 0.0)
        g_mat, g_vec, degenerate = normalise_rows(g_mat, g_vec)
        if classes is None:
            classes = [(OBSTACLE, g_vec.size)]
        if degenerate.any() and (g_vec[degenerate] < 0).any():
            return self._fallback(delta_star, g_mat, g_vec, classes)
        excess = g_mat @ delta_star - g_vec
        self.solves += 1
        one_active = _one_active_row(delta_star, g_mat, g_vec, excess)
        if one_active is not None:
            return one_active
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

    def _fallback(self, delta_star: np.ndarray, g_mat: np.ndarray, g_vec: np.ndarray,
                  blocks: Sequence[tuple[int, int]]) -> FilterResult:
        """Least-violation input, by priority class, when the constraints cannot all hold."""
        self.infeasible += 1
        classes = np.repeat([c for c, _ in blocks], [count for _, count in blocks])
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


def _one_active_row(delta_star: np.ndarray, g_mat: np.ndarray, g_vec: np.ndarray, excess: np.ndarray) -> FilterResult | None:
    """The optimum when it has exactly one active row, or None (see the module docstring).

    ``g_mat`` has unit rows (or zero rows, never violated); ``excess`` = G Delta* - g, shape (K,).
    Every violated row's projection is checked against every row at once.
    """
    violated = np.flatnonzero(excess > 0)
    candidates = delta_star - excess[violated, None] * g_mat[violated]  # shape (V, n)
    worst = (g_mat @ candidates.T - g_vec[:, None]).max(axis=0)  # largest row excess of each, shape (V,)
    fits = np.flatnonzero(worst <= ACTIVE_ROW_TOL)
    if not fits.size:
        return None
    best = fits[0]
    return FilterResult(candidates[best], FilterStatus.SOLVED, max(0.0, float(worst[best])))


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
