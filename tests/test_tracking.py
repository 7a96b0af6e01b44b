"""Not-tracking neighbours: an agent says whether it tracks its reference, and its neighbours leave it
out while it does not; a rejoining agent says so until it has caught up."""

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.control.agent_controller import REJOIN_SETTLE_STEPS, NeighbourData
from swarm.control.input_limits import inner_polytope
from swarm.scenario import load_scenario

from conftest import SCENARIOS

pytestmark = pytest.mark.timeout(60)
RING = load_scenario(SCENARIOS / "rates" / "ring_50hz.toml")  # tube 0.2 m: tracking bound 0.4 m, speed limit 5 m/s


def controller(agent: int = 2):
    return assemble(RING).controller(agent)


def test_the_bound_is_twice_the_tube_unless_the_scenario_sets_it():
    assert RING.tracking_bound == pytest.approx(0.4)
    assert load_scenario(SCENARIOS / "rates" / "ring_50hz.toml", ["network.tracking_bound=1.5"]).tracking_bound == 1.5
    assert RING.as_paper_law().tracking_bound is None  # no tube, nothing added


def test_a_neighbour_that_is_not_tracking_is_left_out_as_a_dropped_link():
    x = np.array([-8.0, -3.0])
    neighbour = NeighbourData(np.array([-10.0, -1.0]), np.array([-9.0, -1.5]), tracking=False)
    with_it, without = controller(), controller()
    for c in (with_it, without):
        c.start_reference_at(x)
    a = with_it.step(0.0, x, {1: neighbour})
    b = without.step(0.0, x, {})
    assert np.array_equal(a.u, b.u) and np.array_equal(with_it.z, without.z)
    assert with_it.ignored_neighbours == 1 and without.ignored_neighbours == 0
    tracked = controller()
    tracked.start_reference_at(x)
    assert not np.array_equal(tracked.step(0.0, x, {1: NeighbourData(neighbour.x, neighbour.z)}).u, b.u)


def test_an_agent_beyond_its_bound_says_it_is_not_tracking():
    c = controller()
    target = c.settings.target
    c.start_reference_at(target)
    assert c.step(0.0, target, {}).tracking
    c.start_reference_at(target)
    assert not c.step(0.02, target + np.array([0.41, 0.0]), {}).tracking  # ||x - z|| = 0.41 m > 0.4 m
    c.start_reference_at(target)
    assert c.step(0.04, target + np.array([0.39, 0.0]), {}).tracking


def test_a_rejoining_agent_is_not_tracking_until_it_has_caught_up_below_the_speed_limit():
    c = controller()
    target = c.settings.target
    far = target + np.array([-15.0, 0.0])
    c.rejoin()
    c.start_reference_at(far)
    out = c.step(0.0, far, {})
    directions, scale = inner_polytope(2)  # the speed limit's rows: D B u <= c v_max
    assert (directions @ c.settings.reference.b @ out.u).max() == pytest.approx(scale * 5.0, rel=1e-6)
    assert not out.tracking  # saturated: still catching up
    flags = []
    for k in range(REJOIN_SETTLE_STEPS):  # at its target, unsaturated and within the bound
        c.start_reference_at(target)
        flags.append(c.step(0.02 * (k + 1), target, {}).tracking)
    assert flags == [False] * (REJOIN_SETTLE_STEPS - 1) + [True] and not c.rejoining
    c.start_reference_at(far)  # saturated again once caught up: a plain agent in transit, still tracking
    out = c.step(1.0, far, {})
    assert (directions @ c.settings.reference.b @ out.u).max() == pytest.approx(scale * 5.0, rel=1e-6) and out.tracking
