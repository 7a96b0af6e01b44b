"""Deadlock resolution, the authority radius and the flight's outcome, against closed forms."""

import numpy as np
import pytest

from swarm.control.authority import authority_radius, omega_bound
from swarm.control.circulation import circulate
from swarm.control.regressors import Omega
from swarm.outcome import STALL_WINDOW, flight_outcome

pytestmark = pytest.mark.timeout(10)

EAST = np.array([1.0, 0.0])


def test_a_head_on_motion_is_turned_to_the_agents_right_and_a_far_or_glancing_one_is_not():
    wall = np.array([[-1.0, 0.0]])  # an obstacle ahead (east): its outward normal points west
    turned = circulate(EAST, np.array([0.0]), wall, reach=1.0, gain=1.0)
    assert turned == pytest.approx([1.0, -1.0])  # heading east, right is south; the filter removes the east part
    assert circulate(EAST, np.array([2.0]), wall, reach=1.0, gain=1.0) == pytest.approx(EAST)  # 2 m off: beyond reach
    half = circulate(EAST, np.array([0.5]), wall, reach=1.0, gain=1.0)
    assert half == pytest.approx([1.0, -0.5])  # halfway into the reach: half the turn
    glancing = np.array([np.cos(np.radians(65.0)), np.sin(np.radians(65.0))])  # 65 deg off head-on
    assert circulate(glancing, np.array([0.0]), wall, reach=1.0, gain=1.0) == pytest.approx(glancing)


def test_two_agents_that_meet_head_on_turn_apart_and_pass():
    a, b = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    turn_a = circulate(EAST, np.array([0.0]), (2.0 * (a - b))[None], 1.0, 1.0) - EAST
    turn_b = circulate(-EAST, np.array([0.0]), (2.0 * (b - a))[None], 1.0, 1.0) + EAST
    assert turn_a[1] < 0.0 < turn_b[1]  # a goes south, b north: each keeps to its right


def test_the_authority_radius_of_the_papers_plant_by_hand():
    n = 2
    a = np.repeat((0.25 * np.eye(n))[None], 3, axis=0)
    b = np.repeat((1.5 * np.eye(n))[None], 3, axis=0)
    lam = np.repeat((0.7 * np.eye(n))[None], 3, axis=0)
    xi = np.repeat(np.array([[0.25, -0.1], [-0.1, 0.25]])[None], 3, axis=0)
    omega = Omega("sign_trig", 5.0)
    assert omega_bound(omega, 2) == pytest.approx(1.0)  # (+-cos, +-sin)
    # (0.7 * 5 - ||1.5 Xi|| * 1) / 0.25, ||Xi|| = 0.35 (eigenvalues 0.35, 0.15)
    assert authority_radius(a, b, lam, xi, omega, 5.0) == pytest.approx((3.5 - 1.5 * 0.35) / 0.25)
    weak = lam.copy()
    weak[1] = 0.5 * np.eye(n)  # the weakest agent sets the swarm's radius
    assert authority_radius(a, b, weak, xi, omega, 5.0) == pytest.approx((2.5 - 0.525) / 0.25)
    assert authority_radius(a, b, lam, xi, omega, None) is None  # no limit: the drift can always be beaten
    assert authority_radius(0.0 * a, b, lam, xi, omega, 5.0) is None  # no drift
    assert authority_radius(a, b, lam, xi, omega, 0.5) == 0.0  # 0.35 m/s of authority, 0.525 m/s of disturbance


def straight_flight(duration: float = 10.0, rate: float = 20.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Agent 1 flies straight from (0, 0) to (5, 0) in 5 s and holds; agent 2 stops halfway, at (0, 2.5)."""
    t = np.arange(int(duration * rate) + 1) / rate
    x = np.zeros((t.size, 2, 2))
    x[:, 0, 0] = np.minimum(t, 5.0)
    x[:, 1, 1] = np.minimum(t, 2.5)
    return t, x, np.array([[5.0, 0.0], [0.0, 5.0]])


def test_a_straight_flight_is_converged_and_an_agent_that_stops_short_is_stalled_where_it_stands():
    t, x, targets = straight_flight()
    out = flight_outcome(t, x, targets, [1, 2], tolerance=0.1, bound=None)
    assert not out["converged"]
    assert out["stalled"] == [{"id": 2, "at": [0.0, 2.5], "error": 2.5, "agent": 1, "distance": pytest.approx(np.hypot(5.0, 2.5))}]
    assert out["path_ratio"]["1"] == pytest.approx(1.0) and out["reversals"]["1"] == 0
    assert out["time_to_formation"]["1"] == pytest.approx(4.9) and out["time_to_formation"]["2"] is None
    moving = flight_outcome(t[t <= 2.0 + STALL_WINDOW / 2], x[t <= 2.0 + STALL_WINDOW / 2], targets, [1, 2], 0.1, None)
    assert moving["stalled"] == []  # both still on their way


def test_a_zig_zag_counts_its_reversals_and_an_agent_beyond_the_bound_is_out():
    t = np.arange(81) / 20.0  # 4 s
    x = np.zeros((t.size, 1, 2))
    x[:, 0, 0] = np.where((t // 1.0) % 2 == 0, t % 1.0, 1.0 - t % 1.0)  # 1 m out and back, four times
    out = flight_outcome(t, x, np.array([[1.0, 0.0]]), [7], 0.1, bound=0.5)
    assert out["reversals"]["7"] == 3 and out["loops"]["7"] == 0  # back over its own track, not round a loop
    assert out["out_of_bounds"] == [7] and out["bound"] == 0.5


def test_a_path_that_circles_once_on_its_way_counts_one_loop_and_jitter_at_the_target_none():
    """Along x at 1 m/s for 4 s, once round a circle of radius 1 m (2 pi s), on to x = 8 m, then a
    hover within the tolerance with a 4 cm jitter that crosses its own track many times."""
    t = np.arange(0.0, 20.0, 0.01)
    theta = np.clip(t - 4.0, 0.0, 2.0 * np.pi)
    x = np.zeros((t.size, 1, 2))
    x[:, 0, 0] = np.minimum(t, 4.0) + np.sin(theta) + np.clip(t - 4.0 - 2.0 * np.pi, 0.0, 4.0)
    x[:, 0, 1] = 1.0 - np.cos(theta)
    hover = t > 4.0 + 2.0 * np.pi + 4.0
    x[hover, 0] += 0.04 * np.stack([np.sin(7.0 * t[hover]), np.cos(11.0 * t[hover])], axis=-1)
    target = np.array([[8.0, 0.0]])
    out = flight_outcome(t, x, target, [3], 0.1, None)
    assert out["loops"]["3"] == 1
    assert out["reversals"]["3"] >= 1  # the far side of the circle runs back
    straight = flight_outcome(t, x * np.array([1.0, 0.0]), target, [3], 0.1, None)  # the loop pressed flat
    assert straight["loops"]["3"] == 0
    on_a_line = flight_outcome(t, x[:, :, :1], target[:, :1], [3], 0.1, None)
    assert on_a_line["loops"]["3"] == 0


def test_a_stall_is_detected_after_a_window_without_progress_and_the_remedy_lasts_its_hold():
    from swarm.control.stall import StallMonitor, StallResolution

    monitor = StallMonitor(StallResolution(window=1.0, progress=0.1, distance=0.3, hold=2.0), period=0.1)
    target = np.array([5.0, 0.0])
    t = 0.0
    for k in range(30):  # 0.5 m/s towards the target: progress, no stall
        t = 0.1 * k
        assert not monitor.update(t, np.array([0.05 * k, 0.0]), target)
    held = np.array([1.5, 0.0])
    started, active = [], []
    for k in range(30, 60):
        if monitor.update(0.1 * k, held, target):
            started.append(k)
        active.append(monitor.active(0.1 * k))
    assert len(started) == 1 and monitor.stalls == 1
    first = started[0]
    assert 30 < first <= 41  # a full window (1 s) of no progress once it stops at 3.0 s
    assert sum(active) == 20  # the hold: 2 s of steps, then detection starts over with an empty window
    # settling near the target is not a stall
    near = StallMonitor(StallResolution(window=1.0, distance=0.3), period=0.1)
    assert not any(near.update(0.1 * k, np.array([4.8, 0.0]), target) for k in range(50))


def test_the_detour_waypoint_follows_the_tangent_away_from_the_other_blocker_and_towards_the_target():
    from swarm.control.stall import detour_waypoint

    z = np.array([0.0, 0.0])
    obstacle_east = np.array([-1.0, 0.0])  # outward normal of an obstacle just east of z
    target = np.array([5.0, 0.0])  # straight behind it: a tie, right-hand (south)
    w = detour_waypoint(z, target, np.array([0.0]), obstacle_east[None], 1.5, 1.0)
    assert w == pytest.approx([0.0, -1.5])
    w = detour_waypoint(z, np.array([5.0, 3.0]), np.array([0.0]), obstacle_east[None], 1.5, 1.0)
    assert w == pytest.approx([0.0, 1.5])  # the target is north-east: north
    # a neighbour just south pushes north (its normal at z points north): away from it, north
    both = detour_waypoint(z, target, np.array([0.0, 0.1]), np.array([[-1.0, 0.0], [0.0, 1.0]]), 1.5, 1.0)
    assert both == pytest.approx([0.0, 1.5])
    assert detour_waypoint(z, target, np.array([3.0]), obstacle_east[None], 1.5, 1.0) is None  # nothing within reach


def test_the_stall_mode_is_validated():
    from pydantic import ValidationError

    from swarm.scenario import ResolutionSpec

    with pytest.raises(ValidationError, match="decouple = true or detour > 0"):
        ResolutionSpec(mode="stall", decouple=False)
    with pytest.raises(ValidationError):
        ResolutionSpec(mode="stall", window=0.0)
    with pytest.raises(ValidationError):
        ResolutionSpec(mode="stall", detour=-1.0)
    assert ResolutionSpec(mode="stall", decouple=False, detour=1.5).detour == 1.5
