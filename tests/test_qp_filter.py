"""QP-GCBF filter: feasibility, optimality against an exact active-set oracle, closed-form case."""

from itertools import combinations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from swarm.control.qp_filter import FilterStatus, GcbfFilter, halfspace_projection, normalise_rows


def oracle(delta_star, g_mat, g_vec):
    """Exact projection onto {G d <= g} by enumerating active sets (small problems only)."""
    n = delta_star.size
    best, best_cost = None, np.inf
    rows = range(len(g_vec))
    for k in range(0, min(n, len(g_vec)) + 1):
        for active in combinations(rows, k):
            a = g_mat[list(active)]
            if k:
                if np.linalg.matrix_rank(a) < k:
                    continue
                lam = np.linalg.solve(a @ a.T, a @ delta_star - g_vec[list(active)])
                cand = delta_star - a.T @ lam
            else:
                cand = delta_star
            if np.all(g_mat @ cand <= g_vec + 1e-9):
                cost = float(np.sum((cand - delta_star) ** 2))
                if cost < best_cost:
                    best, best_cost = cand, cost
    return best


problems = st.integers(0, 2**31 - 1).flatmap(
    lambda seed: st.tuples(st.just(seed), st.integers(1, 3), st.integers(1, 5), st.floats(1e-3, 1e3))
)


@given(problems)
def test_solution_satisfies_constraints_and_is_optimal(case):
    seed, n, rows, scale = case
    rng = np.random.default_rng(seed)
    g_mat = rng.normal(size=(rows, n)) * scale  # unnormalised on purpose
    g_vec = rng.normal(size=rows) * scale
    delta_star = rng.normal(size=n) * 3
    filt = GcbfFilter(n)
    res = filt.solve(delta_star, g_mat, g_vec)
    exact = oracle(delta_star, *normalise_rows(g_mat, g_vec)[:2])
    if exact is None:
        assert res.status is FilterStatus.INFEASIBLE
        return
    assert res.status in (FilterStatus.SOLVED, FilterStatus.INACTIVE)
    nm, nv, _ = normalise_rows(g_mat, g_vec)
    assert np.all(nm @ res.delta - nv <= 1e-6)
    assert np.allclose(res.delta, exact, atol=1e-6)


@given(st.integers(0, 2**31 - 1), st.integers(1, 4))
def test_one_active_constraint_equals_halfspace_projection(seed, n):
    rng = np.random.default_rng(seed)
    row = rng.normal(size=n)
    delta_star = rng.normal(size=n)
    bound = float(row @ delta_star) - abs(rng.normal()) - 0.01  # Delta* violates the row
    res = GcbfFilter(n).solve(delta_star, row[None, :], np.array([bound]))
    assert res.status is FilterStatus.SOLVED
    assert np.allclose(res.delta, halfspace_projection(delta_star, row, bound), atol=1e-7)


def test_feasible_nominal_needs_no_solve():
    filt = GcbfFilter(2)
    res = filt.solve(np.array([1.0, 1.0]), np.array([[1.0, 0.0]]), np.array([5.0]))
    assert res.status is FilterStatus.INACTIVE and filt.solves == 0
    assert np.array_equal(res.delta, [1.0, 1.0])


def test_infeasible_falls_back_to_least_violation_and_counts():
    filt = GcbfFilter(1)
    # d <= -1 and -d <= -1 (d >= 1) cannot both hold: the least worst violation is d = 0 (1 each).
    res = filt.solve(np.array([3.0]), np.array([[1.0], [-1.0]]), np.array([-1.0, -1.0]))
    assert res.status is FilterStatus.INFEASIBLE
    assert filt.infeasible == 1
    assert res.delta[0] == pytest.approx(0.0, abs=1e-4)
    assert res.violation == pytest.approx(1.0, abs=1e-4)


def test_changing_number_of_rows_sets_up_again():
    filt = GcbfFilter(2)
    a = filt.solve(np.array([2.0, 0.0]), np.array([[1.0, 0.0]]), np.array([1.0]))
    b = filt.solve(np.array([2.0, 2.0]), np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([1.0, 0.5]))
    assert np.allclose(a.delta, [1.0, 0.0], atol=1e-7)
    assert np.allclose(b.delta, [1.0, 0.5], atol=1e-7)
