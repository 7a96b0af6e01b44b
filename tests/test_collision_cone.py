"""The collision-cone row for circles: checked against the straight lines it stands for, against the
barrier condition it replaces, and in a flight past an obstacle."""

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.control.collision_cone import cone_halfplane
from swarm.scenario import ScenarioError, load_scenario
from swarm.sim.run import metrics_of
from swarm.sim.simulator import simulate

from conftest import SCENARIOS

pytestmark = pytest.mark.timeout(120)

RADIUS, HORIZON = 4.0, 1.0 / 0.3


def hits_within(z: np.ndarray, v: np.ndarray, centre: np.ndarray, radius: float, horizon: float) -> bool:
    """Whether z + t v enters the circle for some t in [0, horizon] (closed form of the nearest approach)."""
    p = centre - z
    t = 0.0 if v @ v == 0.0 else float(np.clip(p @ v / (v @ v), 0.0, horizon))
    return bool(np.linalg.norm(t * v - p) < radius - 1e-9)


def test_every_velocity_the_row_allows_misses_the_circle_for_the_horizon():
    rng = np.random.default_rng(7)
    allowed = 0
    for _ in range(2000):
        z = rng.uniform(-15.0, 15.0, 2)
        if np.linalg.norm(z) <= RADIUS:
            continue
        v0 = rng.uniform(-6.0, 6.0, 2)
        normal, point = cone_halfplane(-z, RADIUS, HORIZON, v0)
        assert np.linalg.norm(normal) == pytest.approx(1.0)
        for v in rng.uniform(-8.0, 8.0, (20, 2)):
            if normal @ (v - point) >= 0.0:
                allowed += 1
                assert not hits_within(z, v, np.zeros(2), RADIUS, HORIZON), (z, v0, v)
        # the boundary point is on the cone's edge: a hair inside it hits, a hair outside does not
        assert hits_within(z, point - 1e-6 * normal, np.zeros(2), RADIUS, HORIZON + 1e-6) or np.linalg.norm(point) < 1e-6
    assert allowed > 10000


def test_at_rest_the_row_is_the_barrier_condition():
    """v_0 = 0: closing speed at most h / tau = alpha0 h, h the distance to the circle."""
    z = np.array([-9.0, 2.0])
    normal, point = cone_halfplane(-z, RADIUS, HORIZON, np.zeros(2))
    h = np.linalg.norm(z) - RADIUS
    towards = -z / np.linalg.norm(z)
    assert normal == pytest.approx(-towards)
    assert float(normal @ point) == pytest.approx(-h / HORIZON)


@pytest.mark.parametrize("speed", [1.0, 4.0, 20.0])
def test_a_line_that_misses_the_circle_is_free_at_any_speed(speed):
    """Abeam in 3 m, 0.5 m outside the circle: the barrier condition allows 0.3 h d / s = 0.64 m/s
    along that line; the row allows it at any speed (the row is tangent for the agent's own velocity
    and leaves it where it is)."""
    clearance, ahead = 0.5, 3.0
    z = np.array([-ahead, RADIUS + clearance])
    v = speed * np.array([1.0, 0.0])
    normal, point = cone_halfplane(-z, RADIUS, HORIZON, v)
    assert normal @ (v - point) >= -1e-9
    d = np.linalg.norm(z)
    closing = float(v @ (-z / d))
    assert closing > 0.3 * (d - RADIUS) or speed < 1.5  # the barrier condition would not allow it


def test_a_copter_passes_an_obstacle_without_slowing_on_the_cone():
    """copter_4's agent 2 with a partner 45 m away (out of sensing range), its route past obstacle 1
    at the transit's clearance: on the barrier condition it falls behind its plan as it nears the
    tangent (4.5 m); on the cone it keeps to the plan (0.7 m), and on both its vehicle stays out of the
    tube."""
    lag = {}
    for condition in ("barrier", "cone"):
        s = load_scenario(SCENARIOS / "copter_4.toml", [f'filter.obstacle_condition="{condition}"', "graph.edges=[[2, 9]]",
                                                         "agents=[{id=2, x0=[-30.0, 5.0], target=[15.0, 5.0]}, "
                                                         "{id=9, x0=[-30.0, -40.0], target=[15.0, -40.0]}]",
                                                         "simulation.duration=25.0"])
        asm = assemble(s)
        result = simulate(asm)
        m = metrics_of(asm, result)
        assert m["safe"] and m["min_h"] > 0.0
        route, profile = asm.transit_routes[2], asm.transit_profile
        plan = np.array([route.at(profile.progress(t)[0])[0] for t in result.series.t])
        passing = (result.series.t > 5.0) & (result.series.t < 12.0)  # from the approach to past the tangent
        lag[condition] = float(np.max(np.linalg.norm(result.series.z[passing, 0] - plan[passing], axis=1)))
    assert lag["cone"] < 1.0 < 3.0 < lag["barrier"], lag


def test_the_cone_needs_the_plane_and_a_horizon_of_a_period_or_more():
    with pytest.raises(ScenarioError) as err:
        load_scenario(SCENARIOS / "copter_4.toml", ["filter.alpha0=25.0", "filter.upsilon.before=0.0"])
    assert "filter.obstacle_condition" in str(err.value) and "horizon" in str(err.value)
