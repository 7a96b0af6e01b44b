"""Gain design against the closed-form example and the theory's conditions."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from swarm.control.design import DesignError, design_gains, reference_equilibrium
from swarm.control.linalg import max_real_eig, min_eig
from swarm.graph import Graph

RING = Graph.from_edges([1, 2, 3, 4], [[1, 2], [2, 3], [3, 4], [4, 1]])
LINE = Graph.from_edges([1, 2, 3, 4], [[1, 2], [2, 3], [3, 4]])
I2 = np.eye(2)
SQUARE = np.array([[-2, 2], [2, 2], [2, -2], [-2, -2.0]])


def test_paper_example_closed_form():
    d = design_gains(-2 * I2, 1.5 * I2, 5 * I2, I2, RING, None, "paper")
    # -4R - 4.5I + 5I = 0  ->  R = 0.125 I;  Theta = c B^T R^-1 = 0.5 * 1.5 * 8 = 6;  P = Q/4
    assert np.allclose(d.r_mat, 0.125 * I2)
    assert np.allclose(d.theta, 6 * I2)
    assert np.allclose(d.p_mat, 0.25 * I2)
    assert d.lambda2 == pytest.approx(2.0)
    d_line = design_gains(-2 * I2, 1.5 * I2, 5 * I2, I2, LINE, None, "paper")
    assert np.allclose(d_line.theta, 12 / (2 - np.sqrt(2)) * I2)
    assert np.allclose(d_line.theta, 20.4853 * I2, atol=1e-4)


def test_paper_law_equilibrium_is_shrunken_formation():
    # Every Laplacian mode k settles at beta lambda_k / (beta lambda_k + 2) x*, beta = 9 on the ring.
    d = design_gains(-2 * I2, 1.5 * I2, 5 * I2, I2, RING, None, "paper")
    assert np.allclose(reference_equilibrium(d, RING, SQUARE), 0.9 * SQUARE)
    d_def = design_gains(-2 * I2, 1.5 * I2, 5 * I2, I2, RING, None, "default")
    offset = SQUARE + np.array([3.0, 1.0])
    assert np.allclose(reference_equilibrium(d_def, RING, offset), offset)


def _failed(err: DesignError) -> list[str]:
    return [c.name for c in err.checks if c.required and not c.passed]


def test_not_hurwitz_is_reported():
    with pytest.raises(DesignError, match="Hurwitz") as info:
        design_gains(0.1 * I2, 1.5 * I2, 5 * I2, I2, RING, None, "paper")
    assert "0.1" in str(info.value)


def test_small_q0_makes_r_indefinite():
    with pytest.raises(DesignError, match="R of A_m") as info:
        design_gains(-2 * I2, 1.5 * I2, 4.0 * I2, I2, RING, None, "paper")
    assert any("R of" in name for name in _failed(info.value))
    note = [c for c in info.value.checks if c.name.startswith("Q0 - 2 B B^T")][0]
    assert note.value == pytest.approx(-0.5)


def test_disconnected_graph_and_rank():
    with pytest.raises(DesignError, match="connected"):
        design_gains(-2 * I2, 1.5 * I2, 5 * I2, I2, Graph.from_edges([1, 2, 3], [[1, 2]]), None, "paper")
    with pytest.raises(DesignError, match="rank"):
        design_gains(-2 * I2, np.array([[1.0, 2.0], [2.0, 4.0]]), 5 * I2, I2, RING, None, "paper")


def test_c_below_one_over_lambda2():
    with pytest.raises(DesignError, match="1/lambda2"):
        design_gains(-2 * I2, 1.5 * I2, 5 * I2, I2, RING, 0.3, "paper")
    d = design_gains(-2 * I2, 1.5 * I2, 5 * I2, I2, RING, 0.3, "default")
    note = [c for c in d.checks if "1/lambda2" in c.name][0]
    assert not note.passed and not note.required


def test_reference_command_needs_range_of_b():
    a_m = -np.diag([1.0, 2.0])
    b = np.array([[1.0], [0.0]])
    with pytest.raises(DesignError, match="range"):
        design_gains(a_m, b, 5 * I2, I2, RING, None, "default")


def test_lmi_fallback_when_lyapunov_p_fails_condition_b():
    # Non-normal A_m and a skewed B: P from Q = I fails (P b), the LMI of Remark 3 finds another P.
    a_m = np.array([[-1.0, 4.0], [0.0, -1.0]])
    b = np.array([[1.0], [0.2]])
    q0 = 2 * b @ b.T + np.eye(2)
    d = design_gains(a_m, b, q0, np.eye(2), Graph.from_edges([1, 2], [[1, 2]]), None, "paper")
    m_mat = np.linalg.inv(d.r_mat) @ b @ b.T
    assert d.p_from_lmi
    assert min_eig(d.p_mat) > 0
    assert min_eig(-(a_m.T @ d.p_mat + d.p_mat @ a_m)) > 0
    assert min_eig(m_mat @ d.p_mat + d.p_mat @ m_mat.T) >= -1e-9


@st.composite
def design_case(draw):
    n = draw(st.integers(1, 3))
    m = draw(st.integers(1, n))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    raw = rng.normal(size=(n, n))
    if draw(st.booleans()):
        a_m = -(raw @ raw.T) - 0.2 * np.eye(n)  # symmetric: the LMI is always feasible (P = R^-1)
    else:
        a_m = raw - (max_real_eig(raw) + 0.3 + rng.uniform()) * np.eye(n)
    b = rng.normal(size=(n, m))
    w = rng.normal(size=(n, n))
    q0 = 2 * b @ b.T + w @ w.T + 0.1 * np.eye(n)
    agents = draw(st.integers(2, 6))
    edges = [(k + 2, int(rng.integers(1, k + 2))) for k in range(agents - 1)]  # random spanning tree
    edges += [tuple(sorted(rng.choice(agents, 2, replace=False) + 1)) for _ in range(draw(st.integers(0, 4)))]
    graph = Graph.from_edges(list(range(1, agents + 1)), edges)
    return a_m, b, q0, graph, np.allclose(a_m, a_m.T)


@given(design_case())
def test_design_conditions_hold_for_random_valid_data(case):
    a_m, b, q0, graph, symmetric = case
    n = a_m.shape[0]
    try:
        d = design_gains(a_m, b, q0, np.eye(n), graph, None, "paper")
    except DesignError as err:
        # Only eq. (P b) may fail (no P found), and then possibly the reference model's stability,
        # which the theory derives from it; for symmetric A_m, P = R^-1 always satisfies the LMI.
        assert not symmetric, "the LMI is feasible for symmetric A_m"
        failed = _failed(err)
        assert any("(P b)" in name for name in failed)
        assert all("(P b)" in name or "Hurwitz: max Re eig" in name for name in failed)
        return
    # Independent checks of every equation the design claims.
    assert np.allclose(a_m.T @ d.r_mat + d.r_mat @ a_m - 2 * b @ b.T + q0, 0, atol=1e-8)
    assert min_eig(d.r_mat) > 0
    assert np.allclose(d.theta, d.c * b.T @ np.linalg.inv(d.r_mat))
    assert np.allclose(a_m.T @ d.p_mat + d.p_mat @ a_m + d.q_mat, 0, atol=1e-8)
    assert min_eig(d.p_mat) > 0 and min_eig(d.q_mat) > 0
    m_mat = np.linalg.inv(d.r_mat) @ b @ b.T
    assert min_eig(m_mat @ d.p_mat + d.p_mat @ m_mat.T) >= -1e-9
    assert d.c * d.lambda2 >= 1 - 1e-12
    # Theorem 2's Lyapunov argument: the networked reference model is then Hurwitz.
    lap = graph.laplacian()
    assert max_real_eig(np.kron(np.eye(len(lap)), a_m) - np.kron(lap, b @ d.theta)) < 0
