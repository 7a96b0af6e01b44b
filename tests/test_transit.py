"""The planned transit: its time profile, its routes round the obstacles, the reference it gives, its keys."""

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.control.transit import ARC_STEP, Route, TransitProfile, rounded, route
from swarm.scenario import LimitsSpec, ScenarioError, load_scenario

from conftest import SCENARIOS

pytestmark = pytest.mark.timeout(60)

COPTER_4 = SCENARIOS / "copter_4.toml"


@pytest.mark.parametrize("length, speed, accel", [(45.0, 4.0, 1.5), (10.0, 5.0, 1.0), (0.5, 3.0, 2.0)])
def test_the_profile_takes_the_longest_leg_at_its_speed_with_its_ramps(length, speed, accel):
    profile = TransitProfile.for_longest(length, speed, accel)
    t = np.linspace(-1.0, profile.duration + 1.0, 20001)
    sigma, rate = np.array([profile.progress(v) for v in t]).T
    assert sigma[0] == 0.0 and sigma[-1] == 1.0 and np.all(np.diff(sigma) >= 0.0)
    assert np.allclose(np.gradient(sigma, t)[1:-1], rate[1:-1], atol=2e-3 / profile.ramp)  # sigma' is its rate
    peak = float(rate.max()) * length
    reached = length > speed**2 / accel  # else a triangle with a lower peak
    assert peak == pytest.approx(speed if reached else np.sqrt(length * accel), rel=1e-3)
    assert np.max(np.abs(np.diff(rate) / np.diff(t))) * length == pytest.approx(accel, rel=1e-3)  # its ramps
    assert profile.duration == pytest.approx(length / speed + speed / accel if reached else 2 * np.sqrt(length / accel))


def clears(points, circles) -> bool:
    for a, b in zip(points[:-1], points[1:]):
        for c, r in circles:
            f = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
            if np.linalg.norm(c - (a + f * (b - a))) < r - 1e-9:
                return False
    return True


def test_a_route_is_straight_without_an_obstacle_in_the_way_and_clears_every_one_otherwise():
    start, goal = np.array([-30.0, 0.0]), np.array([30.0, 0.0])
    aside = [(np.array([0.0, 8.0]), 5.0)]
    assert route(start, goal, aside).tolist() == [start.tolist(), goal.tolist()]
    crowd = [(np.array([-10.0, 1.0]), 5.0), (np.array([4.0, -2.0]), 4.0), (np.array([15.0, 0.5]), 3.0)]
    points = route(start, goal, crowd)
    assert len(points) > 2 and clears(points, crowd)
    assert Route(points).length < 1.2 * np.linalg.norm(goal - start)


def test_a_route_passes_on_the_right_unless_the_left_is_much_shorter():
    start, goal = np.array([-30.0, 0.0]), np.array([30.0, 0.0])  # heading +x: the right is -y
    head_on = route(start, goal, [(np.array([0.0, 0.0]), 5.0)])
    assert head_on[1][1] < 0.0
    grazing = route(start, goal, [(np.array([0.0, -4.0]), 5.0)])  # the line passes 4 m above: the left is the short way
    assert grazing[1][1] > 0.0


def test_a_route_from_beside_a_circle_goes_round_its_near_side():
    """The start is outside the circle but beside it: no waypoint on the far side clears the circle
    (that search gives up), the near side does."""
    start, goal, circle = np.array([-3.0, -4.5]), np.array([30.0, -4.5]), (np.array([0.0, 0.0]), 5.0)
    points = route(start, goal, [circle])
    assert len(points) == 3 and points[1][1] < -4.5 and clears(points, [circle])


def headings(points: np.ndarray) -> np.ndarray:
    legs = np.diff(points, axis=0)
    return np.arctan2(legs[:, 1], legs[:, 0])


def test_rounded_corners_are_arcs_tangent_to_both_legs_that_keep_out_of_the_circles():
    """copter_4's routes rounded to 8 m: every turn between two legs is at most one arc step (the
    heading is continuous along the route up to the sampling of the arc), the arcs keep the radius
    asked for where it fits, and the route still clears every circle by half the clearance; an arc
    that would cut into a circle is made tighter, down to a sharp corner."""
    asm = assemble(load_scenario(COPTER_4, ["reference.transit.turn_radius=8.0"]))
    sharp = assemble(load_scenario(COPTER_4, ["reference.transit.turn_radius=0.0"])).transit_routes
    tube, clearance = asm.scenario.filter.tube, asm.scenario.reference.transit.clearance
    circles = [(np.array(o.center), o.radius + tube + 0.5 * clearance) for o in asm.scenario.obstacles]
    for i, r in asm.transit_routes.items():
        turns = np.abs(np.angle(np.exp(1j * np.diff(headings(r.points)))))
        assert turns.max() <= ARC_STEP + 1e-9, (i, np.degrees(turns.max()))
        assert clears(r.points, circles)
        assert r.points[0] == pytest.approx(sharp[i].points[0]) and r.points[-1] == pytest.approx(sharp[i].points[-1])
        assert r.length <= sharp[i].length  # an arc is shorter than the two legs it replaces
        assert np.abs(np.degrees(np.diff(headings(sharp[i].points)))).max() > 5.0  # every route had a corner
    corner = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0]])  # a right angle: at r = 8 the arc's centre is (12, 8)
    assert np.linalg.norm(rounded(corner, 8.0, [])[1:-1] - [12.0, 8.0], axis=1) == pytest.approx(8.0)
    assert np.linalg.norm(rounded(corner, 16.0, [])[1:-1] - [12.0, 8.0], axis=1) == pytest.approx(8.0)  # 16 needs 16 m of leg
    inside = [(np.array([17.0, 3.0]), 1.0)]  # 0.9 m from the 8 m arc, 2.6 m from the 4 m one (centre (16, 4))
    assert np.linalg.norm(rounded(corner, 8.0, inside)[1:-1] - [16.0, 4.0], axis=1) == pytest.approx(4.0)
    assert rounded(corner, 8.0, [(np.array([20.0, 0.0]), 4.0)]).tolist() == corner.tolist()  # every arc cuts it: sharp


def test_a_route_is_walked_by_arclength():
    r = Route(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]]))
    assert r.length == pytest.approx(11.0)
    point, direction = r.at(7.5 / 11.0)
    assert point == pytest.approx([3.0, 6.5]) and direction == pytest.approx([0.0, 1.0])
    assert r.at(0.0)[0] == pytest.approx([0.0, 0.0]) and r.at(1.0)[0] == pytest.approx([3.0, 10.0])


def test_the_reference_model_is_held_on_the_plan_and_ends_at_the_target():
    """copter_4's agent 1 with the filter and the limits off (the command-rate rows round the route's
    corners), no neighbours and a plant on its reference (x = z): the sampled r = p + L (p(t + T) -
    p(t)) lands z on the plan point at every step, and z ends at x*."""
    s = load_scenario(COPTER_4, ["filter.enabled=false"])
    asm = assemble(s.model_copy(update={"limits": LimitsSpec()}))
    ctrl, routes, profile = asm.controller(1), asm.transit_routes, asm.transit_profile
    period = s.control_period
    worst = 0.0
    for k in range(int(round((profile.duration + 20.0) / period))):
        t = k * period
        point = routes[1].at(profile.progress(t)[0])[0]
        worst = max(worst, float(np.linalg.norm(ctrl.z - point)))
        ctrl.step(t, ctrl.z.copy(), {})
    assert worst < 1e-9, worst
    assert np.linalg.norm(ctrl.z - asm.targets[0]) < 1e-3


def test_the_coupling_is_on_the_planned_offsets():
    """Delta*_i = sum_j (p_j - p_i) along the routes, and sum_j (x*_j - x*_i) once the plan is over."""
    asm = assemble(load_scenario(COPTER_4))
    ctrl, routes, profile = asm.controller(2), asm.transit_routes, asm.transit_profile
    neighbours = asm.graph.neighbours(2)
    for sigma in (0.0, 0.37, 0.9):
        expected = sum(routes[j].at(sigma)[0] - routes[2].at(sigma)[0] for j in neighbours)
        assert ctrl.settings.transit.offsets(sigma, routes[2].at(sigma)[0], neighbours) == pytest.approx(expected)
    done = sum(asm.targets[asm.ids.index(j)] - asm.targets[asm.ids.index(2)] for j in neighbours)
    assert ctrl._nominal_delta(neighbours) == pytest.approx(done)
    assert profile.progress(profile.duration)[0] == 1.0


def test_a_stalled_agent_on_its_plan_detours_on_the_side_of_its_route():
    """copter_4's agent 1, whose route passes obstacle 1 on the north, stalled against the obstacle's
    tube on its west, a little south of its centre: its detour waypoint (filter.resolution.detour)
    goes north, towards its plan point, where its target (east, a little south) alone would send it
    south."""
    asm = assemble(load_scenario(COPTER_4, ["filter.resolution.detour=1.5"]))
    routes = asm.transit_routes
    z = np.array([-16.0, 5.0])  # 0.12 m outside the tube of the obstacle at (-12, 6)
    plan_point = routes[1].at(0.45)[0]  # on the leg to the waypoint north of the obstacle
    assert plan_point[1] > 10.0
    sides = {}
    for name, anchor in (("plan", plan_point), ("target", asm.targets[0])):
        ctrl = asm.controller(1)
        waypoint = None
        for k in range(100):  # 5 s without progress: longer than the stall window
            target, _ = ctrl._stall_remedy(0.05 * k, z, None, anchor)
            waypoint = ctrl.stall.waypoint if ctrl.stall.waypoint is not None else waypoint
        assert waypoint is not None, name
        sides[name] = waypoint[1] - z[1]
    assert sides["plan"] > 1.0 and sides["target"] < -1.0, sides


@pytest.mark.parametrize("overrides, key", [(["reference.transit.speed=6.0"], "reference.transit.speed"),
                                            (['controller.law="paper"'], "reference.transit")])
def test_a_plan_that_cannot_be_flown_is_refused_naming_the_key(overrides, key):
    with pytest.raises(ScenarioError) as err:
        load_scenario(COPTER_4, overrides)
    assert key in str(err.value)
