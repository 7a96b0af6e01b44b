"""A planned transit: every agent's reference command moves from its start to its target along a
route around the obstacles, all agents on one common time profile, so that they leave together and
arrive together.

Why: with the anchor at the target from the start (r = x*_i), each agent's reference model heads for
its target at the speed limit, and the formation coupling first reshapes the swarm from its starting
shape into the target shape. Under the limit the two do not add up to straight lines: agents that
start out of the target shape fly back and sideways before they go forward (path ratio 1.31 on
``copter_4`` with no obstacle and no other agent in the way), agents with short legs arrive first
and stand in the way of those with long ones, and an agent whose line runs into an obstacle rests
against it until the filter has slid it round.

The plan, from the scenario (the same for every agent, so nothing is exchanged):

    p_i(t) = route_i(sigma(t)),     sigma: [0, T] -> [0, 1],

with route_i the polyline from x0_i to x*_i of :func:`route` (in the plane, around the circles
inflated by the tube and a clearance; a straight line otherwise), its corners rounded by
:func:`rounded` (arcs of ``turn_radius`` m, kept outside the tubes by half the clearance), walked
by the share sigma of its length, and sigma the trapezoidal speed profile that takes the longest
route at ``speed`` (m/s) with ramps of ``accel`` (m/s^2) at both ends; T is its duration, the
same for all. The reference command is the plan point led by the reference model's own lag,

    r_i(t) = p_i(t) - A_m^-1 p_i'(t)     (in its sampled form, :meth:`TransitPlan.command`),

so that the default law's model z' = A_m (z - r) = A_m (z - p) + p' holds z on p (exactly, from
z(0) = p(0) = x0, with no coupling, filter or limit acting and the vehicle on its reference), and
the formation coupling is on
the planned offsets, Delta*_i(t) = sum_j (p_j(t) - p_i(t)): it holds the agents on the plan relative
to each other rather than pulling them into the target shape early. From T on, r_i = x*_i and
Delta*_i = sum_j (x*_j - x*_i): the law is the one without a plan, so stability and the equilibrium
are unchanged. The filter keeps the last word, as ever; an agent that a constraint holds back falls
behind its plan point and catches up under the speed limit once free (a plan at the limit leaves
none to catch up with).

What the plan does not do: it knows the obstacles but not the other agents - routes may cross or
run close, and the pair barrier separates the agents as without a plan; it does not route around
ellipses or walls (the filter slides the agent along them); and a route is planned once, from the
scenario's x0, not from where a vehicle happens to be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping

import numpy as np

from swarm.control.reference_model import ReferenceModel

LEFT_SHARE = 0.5  # a route passes a circle on its left only where that detour is under this share of the right one
FARTHEST = 100.0  # radii from a circle's centre beyond which no waypoint is sought
ARC_STEP = math.radians(5.0)  # the largest turn between two points of a rounded corner


@dataclass(frozen=True)
class TransitProfile:
    """The common progress sigma(t) of the plan: a trapezoidal speed profile from 0 at t = 0 to 1 at
    t = ``duration``, with ramps of ``ramp`` seconds at both ends (a triangle when 2 ramp = duration).

    Attributes
    ----------
    duration : float
        T (s).
    ramp : float
        t_a (s), 0 < t_a <= T / 2.
    """

    duration: float
    ramp: float

    @classmethod
    def for_longest(cls, length: float, speed: float, accel: float) -> TransitProfile:
        """The profile that takes a leg of ``length`` m at a peak of ``speed`` m/s with ramps of
        ``accel`` m/s^2 (a triangle, with a lower peak, when the leg is too short to reach it)."""
        if length <= 0.0:
            return cls(0.0, 0.0)
        ramp = speed / accel
        if length <= speed * ramp:  # too short to reach the peak
            ramp = math.sqrt(length / accel)
            return cls(2.0 * ramp, ramp)
        return cls(length / speed + ramp, ramp)

    def progress(self, t: float) -> tuple[float, float]:
        """(sigma(t), sigma'(t)) at time t (s); (1, 0) from T on."""
        big_t, ramp = self.duration, self.ramp
        if t >= big_t:
            return 1.0, 0.0
        if t <= 0.0:
            return 0.0, 0.0
        peak = 1.0 / (big_t - ramp)  # sigma' on the flat part: the area under sigma' is 1
        if t < ramp:
            return 0.5 * peak * t * t / ramp, peak * t / ramp
        if t > big_t - ramp:
            left = big_t - t
            return 1.0 - 0.5 * peak * left * left / ramp, peak * left / ramp
        return peak * (t - 0.5 * ramp), peak


def _segment_gap(a: np.ndarray, b: np.ndarray, center: np.ndarray) -> tuple[float, np.ndarray]:
    """Distance (m) from ``center`` to the segment a-b and the segment's point nearest to it."""
    leg = b - a
    length2 = float(leg @ leg)
    f = 0.0 if length2 == 0.0 else min(1.0, max(0.0, float((center - a) @ leg) / length2))
    nearest = a + f * leg
    return float(np.linalg.norm(center - nearest)), nearest


def _waypoint(a: np.ndarray, b: np.ndarray, center: np.ndarray, radius: float, side: np.ndarray) -> np.ndarray | None:
    """The point w = center + out side (side a unit vector), out >= radius the least (to 2 %) for
    which both a-w and w-b clear the circle; None when no w within :data:`FARTHEST` radii does (an
    end of the segment beside the circle, on the other side)."""
    out = radius
    while out <= FARTHEST * radius:
        waypoint = center + out * side
        if min(_segment_gap(a, waypoint, center)[0], _segment_gap(waypoint, b, center)[0]) >= radius * (1.0 - 1e-9):
            return waypoint
        out *= 1.02
    return None


def route(start: np.ndarray, goal: np.ndarray, circles: list[tuple[np.ndarray, float]], passes: int = 32) -> np.ndarray:
    """A polyline from ``start`` to ``goal`` in the plane that keeps out of every circle (center,
    radius in m), shape (K, 2), K >= 2.

    The first segment that cuts a circle (the cut nearest its start) gets a waypoint beside the
    circle, square to the segment, far enough out that both new segments clear it: on the segment's
    right, unless the detour on the left is under :data:`LEFT_SHARE` of the one on the right (so that
    agents that meet head on at an obstacle pass it on the same side, as in traffic); repeated until
    no segment cuts a circle (or ``passes`` waypoints). Circles that hold the start or the goal, and
    a circle that no waypoint on either side clears, are left to the filter."""
    points = [np.asarray(start, dtype=float), np.asarray(goal, dtype=float)]
    usable = [(np.asarray(c, dtype=float), r) for c, r in circles
              if np.linalg.norm(points[0] - c) > r and np.linalg.norm(points[1] - c) > r]
    for _ in range(passes):
        hit = None
        for k in range(len(points) - 1):
            a, b = points[k], points[k + 1]
            cuts = [(float(np.linalg.norm(nearest - a)), c, r) for c, r in usable
                    for gap, nearest in [_segment_gap(a, b, c)] if gap < r * (1.0 - 1e-9)]
            if cuts:
                hit = (k, *min(cuts, key=lambda cut: cut[0])[1:])
                break
        if hit is None:
            break
        k, center, radius = hit
        a, b = points[k], points[k + 1]
        heading = (b - a) / np.linalg.norm(b - a)
        right = np.array([heading[1], -heading[0]])
        sides = [_waypoint(a, b, center, radius, side) for side in (right, -right)]
        extra = [np.inf if w is None else float(np.linalg.norm(w - a) + np.linalg.norm(b - w) - np.linalg.norm(b - a))
                 for w in sides]
        if min(extra) == np.inf:
            usable = [(c, r) for c, r in usable if c is not center]
            continue
        points.insert(k + 1, sides[1] if extra[1] < LEFT_SHARE * extra[0] else sides[0])
    return np.array(points)


def _arc(before: np.ndarray, corner: np.ndarray, after: np.ndarray, radius: float) -> np.ndarray | None:
    """The points (every :data:`ARC_STEP` rad or closer) of the arc of ``radius`` m tangent to the
    legs before-corner and corner-after, from its tangent point on the first leg to the one on the
    second, shape (K, 2); None where the legs are in line or too short for the arc (its tangent
    points more than half a leg from the corner)."""
    first, second = corner - before, after - corner
    len1, len2 = float(np.linalg.norm(first)), float(np.linalg.norm(second))
    u1, u2 = first / len1, second / len2
    turn = math.acos(min(1.0, max(-1.0, float(u1 @ u2))))
    if turn < 1e-6:
        return None
    cut = radius * math.tan(0.5 * turn)  # from the corner to each tangent point
    if cut > 0.5 * min(len1, len2):
        return None
    left = 1.0 if u1[0] * u2[1] - u1[1] * u2[0] > 0.0 else -1.0
    centre = corner - cut * u1 + radius * left * np.array([-u1[1], u1[0]])
    start = corner - cut * u1 - centre
    angles = math.atan2(start[1], start[0]) + left * np.linspace(0.0, turn, max(2, math.ceil(turn / ARC_STEP) + 1))
    return centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def rounded(points: np.ndarray, radius: float, circles: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """The polyline ``points`` (K, 2) with each corner replaced by a circular arc tangent to both of
    its legs, of ``radius`` m or, where that arc would come within a circle (centre, radius in m) of
    ``circles`` or need more than half a leg, the largest of radius / 2^k that does not (a sharp
    corner when none down to radius / 2^8 does), shape (K', 2).

    Why: at a corner the plan's velocity turns at once, which no vehicle flies - it overshoots the
    corner by its lag; on an arc of radius rho the plan asks v^2 / rho of lateral acceleration."""
    if radius <= 0.0 or len(points) < 3:
        return points
    out = [points[0]]
    for k in range(1, len(points) - 1):
        for halving in range(9):
            arc = _arc(out[-1], points[k], points[k + 1], radius / 2.0**halving)
            if arc is not None and all(float(np.min(np.linalg.norm(arc - c, axis=1))) >= r for c, r in circles):
                out.extend(arc)
                break
        else:
            out.append(points[k])
    out.append(points[-1])
    return np.array(out)


@dataclass(frozen=True)
class Route:
    """A polyline (K, n) walked by arclength.

    Attributes
    ----------
    points : ndarray, shape (K, n)
        Its vertices (m), K >= 2.
    """

    points: np.ndarray
    _cumulative: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        steps = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        object.__setattr__(self, "_cumulative", np.concatenate(([0.0], np.cumsum(steps))))

    @property
    def length(self) -> float:
        """Its length (m)."""
        return float(self._cumulative[-1])

    def at(self, fraction: float) -> tuple[np.ndarray, np.ndarray]:
        """The point at ``fraction`` (0 to 1) of the length, and the unit direction there (zero for a route
        of no length)."""
        points, cumulative = self.points, self._cumulative
        if self.length == 0.0:
            return points[-1], np.zeros(points.shape[1])
        s = min(max(fraction, 0.0), 1.0) * self.length
        k = min(int(np.searchsorted(cumulative, s, side="right")) - 1, len(points) - 2)
        leg = points[k + 1] - points[k]
        span = cumulative[k + 1] - cumulative[k]
        if span == 0.0:
            return points[k + 1], np.zeros(points.shape[1])
        return points[k] + (s - cumulative[k]) / span * leg, leg / span


@dataclass(frozen=True)
class TransitPlan:
    """One agent's share of the plan (see the module).

    Attributes
    ----------
    profile : TransitProfile
    route : Route
        The agent's own route, from x0_i to x*_i.
    neighbour_routes : Mapping[int, Route]
        The route of every graph neighbour.
    period : float
        The control period T (s), over which the reference command is held.
    lead : ndarray, shape (n, n)
        L = (I - Phi - l Psi)^-1 of the held reference model (:class:`ReferenceModel`).
    """

    profile: TransitProfile
    route: Route
    neighbour_routes: Mapping[int, Route]
    period: float
    lead: np.ndarray

    @staticmethod
    def lead_of(reference: ReferenceModel) -> np.ndarray:
        """L = (I - Phi - l Psi)^-1 for a reference model held over its period (shape (n, n))."""
        n = reference.phi.shape[0]
        return np.linalg.inv(np.eye(n) - reference.phi - reference.feedback * reference.psi)

    def command(self, t: float, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(p_i(t), r_i(t), sigma(t)) for the agent whose target is x*_i = ``target``, shape (n,) (m).

        r = p(t) + L (p(t + T) - p(t)) is the sampled form of p - A_m^-1 p': held over the period
        from z = x = p(t), the reference model z_{k+1} = Phi z + Psi (-A_m r + l x) lands on p(t + T)
        exactly, as (I - Phi - l Psi) = -Psi A_m."""
        sigma = self.profile.progress(t)[0]
        if sigma >= 1.0:
            return target, target, 1.0
        point = self.route.at(sigma)[0]
        ahead = self.route.at(self.profile.progress(t + self.period)[0])[0]
        return point, point + self.lead @ (ahead - point), sigma

    def offsets(self, sigma: float, point: np.ndarray, present: Iterable[int]) -> np.ndarray:
        """Delta*_i = sum_j (p_j - p_i) over the neighbours ``present``, at progress sigma < 1, with
        p_i = ``point`` (of :meth:`command`) (m)."""
        total = np.zeros_like(point)
        for j in present:
            total = total + self.neighbour_routes[j].at(sigma)[0] - point
        return total
