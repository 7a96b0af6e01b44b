"""The sampled QP-GCBF rows hold on the exact (nonlinear) barriers: obstacles, other agents, speed."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from swarm.assembly import Assembly, assemble
from swarm.control.agent_controller import NeighbourData
from swarm.control.qp_filter import FilterStatus
from swarm.control.sensed import SensedAgents
from swarm.scenario import load_scenario

from conftest import SCENARIOS

ASM = {name: assemble(load_scenario(SCENARIOS / f"{name}.toml")) for name in ("rates/ring_50hz", "copter_4")}


def checked_step(asm: Assembly, z, x, neighbours, sensed, theta_scale, t=3.0):
    """One control step of agent 2 from (z, x); asserts every guarantee; returns the filter status."""
    ctrl = asm.controller(2)
    s = ctrl.settings
    ctrl.z = np.array(z, dtype=float)
    ctrl.theta = ctrl.theta * theta_scale
    out = ctrl.step(t, np.asarray(x, dtype=float), neighbours, sensed)
    z0, z1, period = np.asarray(z, dtype=float), ctrl.z, s.reference.period
    speed = np.linalg.norm(s.reference.b @ out.u)
    assert speed <= s.limits.speed * (1 + 1e-9)  # backstop: always
    if out.status is FilterStatus.INFEASIBLE:
        return out.status
    upsilon = s.buffer.after if t >= s.buffer.t_hat else s.buffer.before
    # Convex h: the linear row implies the discrete barrier condition on the exact h (for the pairs,
    # with the decay of the class-K function in use: linear, or the braking one at the gap left).
    assert np.all(s.barriers.value(z1) >= (1 - s.alpha0 * period) * s.barriers.value(z0) + upsilon * period - 1e-7)
    pairs = s.pairs
    for other in sensed.x:
        d = np.linalg.norm(other - z0)
        if d <= pairs.sensing_radius:
            rate = pairs.alpha
            if pairs.braking is not None:
                rate = max(2 * d / (d + pairs.distance) * float(pairs.braking.rate(d - pairs.distance)), pairs.alpha)
            before = np.sum((z0 - other) ** 2) - pairs.distance**2
            after = np.sum((z1 - other) ** 2) - pairs.distance**2
            assert after >= (1 - pairs.responsibility * rate * period) * before - 1e-7
    return out.status


def vec(lo, hi):
    return st.tuples(st.floats(lo, hi), st.floats(lo, hi)).map(np.array)


@settings(max_examples=200)
@given(st.sampled_from(sorted(ASM)), vec(-12, 12), vec(-0.5, 0.5), st.lists(vec(-4, 4), min_size=0, max_size=3),
       st.integers(0, 2**31 - 1))
def test_every_row_holds_on_the_true_barriers_when_feasible(name, z, offset, others, seed):
    asm = ASM[name]
    rng = np.random.default_rng(seed)
    barriers = asm.controller(2).settings.barriers
    distance = asm.controller(2).settings.pairs.distance
    assume(np.all(barriers.value(z) > 0))
    positions = np.array([z + o for o in others]).reshape(-1, 2)
    sensed = SensedAgents(np.arange(10, 10 + len(others)), positions, np.zeros_like(positions))
    assume(all(np.linalg.norm(p - z) > distance for p in positions))
    neighbours = {j: NeighbourData(z + rng.normal(size=2) * 2, z + rng.normal(size=2) * 2) for j in asm.graph.neighbours(2)}
    checked_step(asm, z, z + offset, neighbours, sensed, rng.uniform(0.5, 1.5, size=(2, 1)))


def test_active_obstacle_pair_and_speed_rows_together():
    # Agent 2 just outside the tube of obstacle 0, another agent close by, its neighbours far ahead:
    # the nominal input would drive it into both; the solved QP keeps every condition.
    asm = ASM["rates/ring_50hz"]
    z = np.array([-4.9, -1.25])
    neighbours = {j: NeighbourData(np.array([4.0, 3.0]), np.array([4.0, 3.0])) for j in asm.graph.neighbours(2)}
    sensed = SensedAgents(np.array([7]), np.array([[-4.3, -2.0]]), np.zeros((1, 2)))
    status = checked_step(asm, z, z, neighbours, sensed, 1.0)
    assert status is FilterStatus.SOLVED


def test_backstop_clip_is_counted():
    asm = ASM["rates/ring_50hz"]
    ctrl = asm.controller(1)
    ctrl.theta = ctrl.theta * 50.0
    ctrl.theta[:, 2:4] = 0.0  # theta_2 = 0: Delta has no authority over u, the speed rows cannot hold
    out = ctrl.step(0.0, np.array([-10.0, -1.0]), {})
    assert np.linalg.norm(ctrl.settings.reference.b @ out.u) == pytest.approx(5.0)
    assert ctrl.clipped_commands == 1
