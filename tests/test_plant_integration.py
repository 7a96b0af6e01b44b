"""The plant's held-input integration and the safety monitor, against closed forms and brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.linalg import expm

from swarm.control.barriers import BarrierField, Circles
from swarm.control.regressors import Omega
from swarm.sim.safety_monitor import SafetyMonitor
from sim_plant.integrator import integrate_held
from sim_plant.uncertain_plant import UncertainLinearPlant


def _linear_plant(rng: np.random.Generator, agents: int, n: int, m: int) -> UncertainLinearPlant:
    return UncertainLinearPlant(a=rng.normal(size=(agents, n, n)), b=rng.normal(size=(agents, n, m)),
                                lam=np.stack([np.diag(rng.uniform(0.5, 1.5, m)) for _ in range(agents)]),
                                xi=np.zeros((agents, m, 0)), omega=Omega("none"))


@pytest.mark.timeout(30)
@pytest.mark.parametrize("n, m", [(2, 2), (3, 2)])
def test_held_input_path_matches_the_exact_solution(n: int, m: int):
    """x' = A x + B Lambda u with u held: x(t) = e^{At} x0 + A^{-1}(e^{At} - I) B Lambda u at every step."""
    rng = np.random.default_rng(7)
    plant = _linear_plant(rng, 3, n, m)
    x0, u, dt, steps = rng.normal(size=(3, n)), rng.normal(size=(3, m)), 1e-3, 20
    state, path = integrate_held(plant, 0.0, x0, u, dt, steps)
    assert path.shape == (steps, 3, n)
    for step in range(steps):
        t = (step + 1) * dt
        for i in range(3):
            phi = expm(plant.a[i] * t)
            exact = phi @ x0[i] + np.linalg.solve(plant.a[i], (phi - np.eye(n)) @ plant.b[i] @ plant.lam[i] @ u[i])
            np.testing.assert_allclose(path[step, i], exact, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(state, path[-1])


@pytest.mark.timeout(30)
@pytest.mark.parametrize("agents, n", [(1, 2), (2, 2), (5, 2), (6, 3)])
def test_monitor_minima_are_those_of_every_step_and_pair(agents: int, n: int):
    rng = np.random.default_rng(agents * 10 + n)
    circles = Circles(rng.normal(size=(2, n)), np.array([0.3, 0.5]))
    monitor = SafetyMonitor(BarrierField((circles,), n), agents)
    paths = [rng.normal(size=(steps, agents, n)) for steps in (1, 7, 20)]
    for path in paths:
        h_last = monitor.observe(path)
        np.testing.assert_array_equal(h_last, circles.value(path[-1]))
    steps = np.concatenate(paths)
    for i in range(agents):
        for k in range(2):
            expected = min(float(np.sum((x[i] - circles.centers[k]) ** 2) - circles.radii[k] ** 2) for x in steps)
            assert monitor.min_h[i, k] == pytest.approx(expected, abs=1e-12)
    pairs = [math.dist(x[i], x[j]) for x in steps for i, j in itertools.combinations(range(agents), 2)]
    if pairs:
        assert monitor.min_distance == pytest.approx(min(pairs), abs=1e-12)
    else:
        assert monitor.min_distance == math.inf
