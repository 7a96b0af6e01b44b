"""Barrier values and gradients against finite differences, and their Lipschitz constants."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from swarm.control.barriers import BarrierField, Circles, Ellipses, HalfPlanes, KeepIn

ROT30 = np.array([[np.cos(0.5), -np.sin(0.5)], [np.sin(0.5), np.cos(0.5)]])
FIELD = BarrierField(
    (
        Circles(np.array([[-4.0, -0.8], [0.0, 0.0]]), np.array([0.6, 0.5])),
        Circles(np.array([[3.0, 3.0]]), np.array([1.0]), "distance"),
        HalfPlanes(np.array([[0.0, 2.0]]), np.array([-14.0])),
        Ellipses(np.array([[5.0, -3.0]]), np.array([[2.0, 0.5]]), ROT30[None]),
        KeepIn(np.array([1.0, -1.0]), 10.0),
    ),
    2,
)

points = st.lists(st.floats(-9, 9), min_size=2, max_size=2).map(np.array)


def test_paper_circle_values():
    h = FIELD.value(np.array([-4.0, -0.8]))
    assert h[0] == pytest.approx(-0.36)
    assert FIELD.value(np.array([-4.0, -0.2]))[0] == pytest.approx(0.0, abs=1e-12)
    assert FIELD.value(np.array([0.0, -7.0]))[3] == pytest.approx(0.0)  # wall y >= -7 after normalising


def test_the_keep_in_ball_is_positive_inside_zero_on_its_edge_and_points_inwards():
    ball = FIELD.groups[-1]
    assert FIELD.value(np.array([1.0, -1.0]))[5] == pytest.approx(100.0)  # R^2 at the centre
    assert FIELD.value(np.array([7.0, 7.0]))[5] == pytest.approx(0.0)  # 6-8-10: on the edge
    assert FIELD.value(np.array([11.0, 1.0]))[5] < 0.0  # outside
    assert FIELD.gradient(np.array([7.0, 7.0]))[5] == pytest.approx([-12.0, -16.0])  # -2 (p - c): inwards
    assert ball.inflated(0.5).value(np.array([1.0, 8.5]))[0] == pytest.approx(0.0)  # a margin shrinks it


@given(points)
def test_gradients_match_finite_differences(p):
    if np.linalg.norm(p - np.array([3.0, 3.0])) < 0.05:
        return
    grad = FIELD.gradient(p)
    eps = 1e-6
    for axis in range(2):
        e = np.zeros(2)
        e[axis] = eps
        fd = (FIELD.value(p + e) - FIELD.value(p - e)) / (2 * eps)
        assert np.allclose(grad[:, axis], fd, atol=1e-5)


@given(points, st.lists(st.floats(-1, 1), min_size=2, max_size=2).map(np.array), st.floats(0.01, 1.0))
def test_lipschitz_constants_bound_the_change(p, direction, radius):
    if np.linalg.norm(p - np.array([3.0, 3.0])) < radius + 0.05 or np.linalg.norm(direction) < 1e-9:
        return
    q = p + radius * direction / max(1.0, np.linalg.norm(direction))
    k1, k2 = FIELD.kappa1(p, radius), FIELD.kappa2(p, radius)
    dist = np.linalg.norm(q - p)
    assert np.all(np.abs(FIELD.value(q) - FIELD.value(p)) <= k1 * dist + 1e-9)
    assert np.all(np.linalg.norm(FIELD.gradient(q) - FIELD.gradient(p), axis=1) <= k2 * dist + 1e-9)


def test_batches_and_inflation():
    pts = np.array([[0.0, 1.0], [1.0, 0.0], [-4.0, 0.5]])
    assert FIELD.value(pts).shape == (3, len(FIELD))
    assert FIELD.gradient(pts).shape == (3, len(FIELD), 2)
    grown = FIELD.inflated(0.2)
    assert grown.value(np.array([0.0, 0.7]))[1] == pytest.approx(0.0, abs=1e-12)
    assert grown.value(np.array([0.0, -6.8]))[3] == pytest.approx(0.0, abs=1e-12)
    assert len(BarrierField((), 2).value(pts)[0]) == 0
