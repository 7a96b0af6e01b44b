"""One agent's controller: graph reference model, adaptive law and QP-GCBF filter.

Pure computation: the caller supplies the agent's own state, the latest usable data of its graph
neighbours and what it senses of other agents; the same object runs inside the single-process
simulator and the agent process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Literal, Mapping

import numpy as np

from swarm.control.adaptive_law import AdaptiveLaw
from swarm.control.barriers import BarrierField, Circles
from swarm.control.braking import Braking
from swarm.control.circulation import circulate
from swarm.control.collision_cone import cone_bounds
from swarm.control.gcbf import barrier_rows
from swarm.control.input_limits import inner_polytope, velocity_rows
from swarm.control.qp_filter import INPUT_LIMIT, KEEP_IN, OBSTACLE, OTHER_AGENT, FilterStatus, GcbfFilter
from swarm.control.reference_model import ReferenceModel
from swarm.control.regressors import Omega
from swarm.control.safety_buffer import BufferInputs, EtaBarBuffer, ScheduleBuffer
from swarm.control.sensed import SensedAgents
from swarm.control.stall import StallMonitor, StallResolution, detour_waypoint
from swarm.control.transit import TransitPlan

REJOIN_SETTLE_STEPS = 10  # steps a rejoining agent tracks unsaturated before its neighbours use it again


@dataclass(slots=True)
class NeighbourData:
    """What agent i uses of graph neighbour j: plant state x_j and reference state z_j, shape (n,) (m),
    and whether j's own last report said it tracks its reference (:attr:`ControlOutput.tracking`)."""

    x: np.ndarray
    z: np.ndarray
    tracking: bool = True


@dataclass(frozen=True)
class PairSafety:
    """Inter-agent barrier h_ij = ||z_i - x_j||^2 - (D + m_j)^2 against every agent within ``sensing_radius``,
    with m_j the margin of a position that is reckoned, not measured (:class:`SensedAgents`; like the
    other's motion without ``use_velocity``, its growth is not in the condition).

    Attributes
    ----------
    distance : float
        D = safety radius + tracking margin (m).
    sensing_radius : float
        Agents farther than this (m) are ignored.
    alpha : float
        Class-K gain of the pair condition (1/s).
    responsibility : float
        Share of the decay rate agent i takes on (0.5: each of the two agents does half).
    use_velocity : bool
        Account for the other agent's velocity (its motion over the step is subtracted).
    reciprocal : bool
        Take the condition in the frame that moves at (1 - rho) v_i + rho v_j (rho the
        responsibility; the pair's mean velocity at 0.5), v_i this agent's last velocity and v_j the
        other's: see :meth:`AgentController._pair_rows`.
    braking : Braking or None
        The braking class-K function in place of the linear alpha (never below it); None: linear.
    """

    distance: float
    sensing_radius: float
    alpha: float
    responsibility: float = 0.5
    use_velocity: bool = False
    reciprocal: bool = False
    braking: Braking | None = None


@dataclass(frozen=True)
class InputLimits:
    """Limits on the commanded velocity B u (None: no limit).

    Attributes
    ----------
    speed : float or None
        ||B u|| <= speed (m/s), as QP rows and, as a last backstop, a clip.
    accel : float or None
        ||B u_k - B u_{k-1}|| <= accel * T (m/s^2), as QP rows.
    """

    speed: float | None = None
    accel: float | None = None


@dataclass(frozen=True)
class Circulation:
    """Deadlock resolution (:mod:`swarm.control.circulation`): the nominal motion turned to the
    agent's right at every obstacle (and, with ``pairs``, every sensed agent) within ``reach`` (m),
    ``gain`` of it."""

    reach: float = 1.0
    gain: float = 1.0
    pairs: bool = False


@dataclass(frozen=True)
class ControllerSettings:
    """Everything one agent's controller needs, fixed for a run.

    Attributes
    ----------
    agent_id : int
    target : ndarray, shape (n,)
        Formation target x*_i (m).
    neighbour_targets : Mapping[int, ndarray]
        x*_j of every graph neighbour (m).
    law : {"paper", "default"}
        ``default`` adds the reference command r = x*_i with its parameter block theta_4 and uses
        the regressor x - x*_i in place of x.
    reference : ReferenceModel
    adaptive_law : AdaptiveLaw
    adaptation : bool
        Whether theta is updated (False freezes theta(0)).
    omega : Omega
        Known regressor omega(x, t).
    barriers : BarrierField
        Obstacles as the filter sees them (inflated by any tube margin).
    filter_enabled : bool
    constraint : {"continuous", "sampled"}
        The barrier condition on z' (paper) or on the held step z_{k+1} - z_k (see ``gcbf``).
    alpha0 : float
        Class-K gain of the obstacle condition (1/s).
    collision_cone : bool
        Circles in the plane get the collision-cone row (:mod:`swarm.control.collision_cone`, horizon
        1 / alpha0) in place of the barrier condition's; other obstacles keep theirs.
    buffer : ScheduleBuffer or EtaBarBuffer
        Safety buffer upsilon.
    pairs : PairSafety or None
    limits : InputLimits
    tracking_bound : float or None
        ||x - z|| (m) beyond which the agent reports that it does not track its reference; None: no bound.
    circulation : Circulation or None
        Deadlock resolution of the nominal input; None: the filter's plain nominal.
    stall : StallResolution or None
        Deadlock resolution on a detected stall (:mod:`swarm.control.stall`); None: none.
    transit : TransitPlan or None
        The planned transit (:mod:`swarm.control.transit`, default law only); None: the reference
        command is x*_i from the start.
    keep_in : BarrierField or None
        The ball the reference is kept in (:class:`swarm.control.barriers.KeepIn`: the authority
        radius less the tube), with the obstacles' gain and buffer, below the other agents in the
        filter's priorities; None: none.
    """

    agent_id: int
    target: np.ndarray
    neighbour_targets: Mapping[int, np.ndarray]
    law: Literal["paper", "default"]
    reference: ReferenceModel
    adaptive_law: AdaptiveLaw
    adaptation: bool
    omega: Omega
    barriers: BarrierField
    filter_enabled: bool
    constraint: Literal["continuous", "sampled"]
    alpha0: float
    buffer: ScheduleBuffer | EtaBarBuffer
    collision_cone: bool = False
    pairs: PairSafety | None = None
    limits: InputLimits = InputLimits()
    tracking_bound: float | None = None
    circulation: Circulation | None = None
    keep_in: BarrierField | None = None
    stall: StallResolution | None = None
    transit: TransitPlan | None = None


@dataclass(slots=True)
class ControlOutput:
    """Result of one control step.

    Attributes
    ----------
    u : ndarray, shape (m,)
        Plant input u_i to hold over the period.
    z : ndarray, shape (n,)
        Reference state at the start of the step (pairs with the measured x).
    delta : ndarray, shape (n,)
        Filtered reference input Delta^psi (m).
    h_z : ndarray, shape (K,)
        Filter barrier values at z.
    status : FilterStatus or None
        None when the filter had no row to enforce.
    tracking : bool
        Whether the agent tracks its reference (see :meth:`AgentController.rejoin`): its neighbours
        leave it out while it does not.
    """

    u: np.ndarray
    z: np.ndarray
    delta: np.ndarray
    h_z: np.ndarray
    status: FilterStatus | None
    tracking: bool = True


class AgentController:
    """Stateful controller of agent i: holds z_i, theta_i and the PIQP workspace.

    Parameters
    ----------
    settings : ControllerSettings
    z0 : ndarray, shape (n,)
        Initial reference state (normally x_i(t0)).
    theta0 : ndarray, shape (m, q)
        Initial parameter estimate [theta_1 theta_2 theta_3 (theta_4)].

    Attributes
    ----------
    clipped_commands : int
        Steps where the backstop clip of the speed limit acted.
    projections : int
        Steps where the parameter projection acted.
    ignored_neighbours : int
        Neighbour-steps left out because the neighbour said it was not tracking.
    rejoining : bool
        Set by :meth:`rejoin`, cleared once the agent tracks again.
    """

    def __init__(self, settings: ControllerSettings, z0: np.ndarray, theta0: np.ndarray):
        self.settings = settings
        self.z = np.array(z0, dtype=float)
        self.theta = np.array(theta0, dtype=float)
        self.filter = GcbfFilter(self.z.size)
        n = self.z.size
        self._last_drift = np.zeros(n)
        self._last_regressor_norm = 0.0
        self._last_command = np.zeros(n)
        self._velocity = np.zeros(n)  # z's motion over the last step / T (m/s)
        self._zero = np.zeros(n)
        self._target_sums: dict[frozenset[int], np.ndarray] = {}
        self._polytope = inner_polytope(n)
        self._directions_b = self._polytope[0] @ settings.reference.b  # D B, shape (R, m)
        self.clipped_commands = 0
        self.projections = 0
        self.ignored_neighbours = 0
        self.rejoining = False
        self._settled = 0  # consecutive steps a rejoining agent has tracked unsaturated
        self.stall = None if settings.stall is None else StallMonitor(settings.stall, settings.reference.period)

    def start_reference_at(self, x: np.ndarray) -> None:
        """Put the reference state at the plant state x, shape (n,) (m): z(t) = x(t), as z0 = x(t0)
        at the start, for a controller that takes over a flight in progress."""
        self.z = np.array(x, dtype=float)
        self._velocity = np.zeros_like(self.z)

    def rejoin(self) -> None:
        """Mark a controller that takes over a flight in progress (a restarted agent): it reports that
        it does not track - so its neighbours fly on as though its links were dropped, instead of
        being drawn towards an agent that is behind - until it has been within the tracking bound
        and below the speed limit for ``REJOIN_SETTLE_STEPS`` steps in a row. (An agent in transit is
        at its speed limit for a tenth of the paper's flight while it tracks well: saturation alone
        does not mean not tracking, only in an agent that is catching up.)"""
        self.rejoining, self._settled = True, 0

    def step(self, t: float, x: np.ndarray, neighbours: Mapping[int, NeighbourData],
             sensed: SensedAgents | None = None) -> ControlOutput:
        """Advance one control period.

        Parameters
        ----------
        t : float
            Time of the measurement (s).
        x : ndarray, shape (n,)
            Own plant state x_i(t) (m).
        neighbours : Mapping[int, NeighbourData]
            Usable data of the graph neighbours; a neighbour missing here, or one whose data says it
            is not tracking, counts as a dropped link for this step (left out of every sum and of
            Delta*; the latter counted in ``ignored_neighbours``).
        sensed : SensedAgents, optional
            Other agents (any, not only neighbours; never this one) for the inter-agent barrier.
        """
        s = self.settings
        ref = s.reference
        z = self.z
        n = z.size
        if not all(data.tracking for data in neighbours.values()):
            tracking = {j: data for j, data in neighbours.items() if data.tracking}
            self.ignored_neighbours += len(neighbours) - len(tracking)
            neighbours = tracking
        anchor, r, sigma = s.target, s.target, 1.0  # the plan point p_i(t), its command r_i(t), sigma(t)
        if s.transit is not None:
            anchor, r, sigma = s.transit.command(t, s.target)
        target, decoupled = anchor, False
        if self.stall is not None and s.filter_enabled:
            target, decoupled = self._stall_remedy(t, z, sensed, anchor)
            if decoupled:
                neighbours = {}
        k = len(neighbours)
        sum_x, sum_z = self._zero, self._zero
        for data in neighbours.values():
            sum_x = sum_x + data.x
            sum_z = sum_z + data.z
        coupling_x = sum_x - k * x
        coupling_z = sum_z - k * z
        if sigma < 1.0 and s.transit is not None:  # on the plan: Delta* = sum_j (p_j - p_i), p_i = anchor
            delta_star = s.transit.offsets(sigma, anchor, neighbours.keys())
        else:
            delta_star = self._nominal_delta(neighbours.keys())
        if target is not anchor:  # a detour waypoint in place of p_i: Delta* = sum_j (p_j - w)
            delta_star = delta_star - k * (target - anchor)
            r = target
        default_law = s.law == "default"
        if not default_law:
            r = self._zero

        parts = [x - r if default_law else x, coupling_x, s.omega(x, t)]
        if default_law:
            parts.append(r)
        regressor0 = np.concatenate(parts)  # the regressor at Delta = 0
        u0 = self.theta @ regressor0
        theta2 = self.theta[:, n:2 * n]
        b_mat = ref.b

        h_z = s.barriers.value(z)
        drift0, z_free = ref.free_motion(z, x, r, coupling_z)  # z' and z_{k+1} are these - (B Theta, step_map) Delta
        motion = self._motion(z, drift0, z_free)
        if s.circulation is not None and s.filter_enabled:
            delta_star = self._circulated(delta_star, z, h_z, motion, sensed)
        rows, classes = self._rows(t, x, z, h_z, motion, u0, theta2, sensed)
        status: FilterStatus | None = None
        delta = delta_star
        if rows is not None:
            result = self.filter.solve(delta_star, rows[0], rows[1], classes)
            delta, status = result.delta, result.status
        regressor = regressor0.copy()
        regressor[n:2 * n] -= delta
        if isinstance(s.buffer, EtaBarBuffer):  # the only consumer of z' and ||phi|| at the chosen Delta
            self._last_drift = drift0 - ref.b_theta @ delta
            self._last_regressor_norm = math.sqrt(float(regressor @ regressor))
        u, self._last_command = self._backstop(u0 - theta2 @ delta, b_mat)
        if s.adaptation:
            self.theta, projected = s.adaptive_law.step(self.theta, x - z, regressor, ref.period)
            self.projections += projected
        self.z = z_free - ref.step_map @ delta
        self._velocity = (self.z - z) / ref.period
        tracking = self._tracking(x, z)
        return ControlOutput(u=u, z=z, delta=delta, h_z=h_z, status=status, tracking=tracking and not decoupled)

    def _stall_remedy(self, t: float, z: np.ndarray, sensed: SensedAgents | None,
                     anchor: np.ndarray) -> tuple[np.ndarray, bool]:
        """This step's target (``anchor``: x*_i or the plan point, or the detour waypoint) and whether
        the agent is out of the coupling, from the stall monitor (:mod:`swarm.control.stall`)."""
        s = self.settings
        spec, monitor = s.stall, self.stall
        assert spec is not None and monitor is not None
        if monitor.update(t, z, s.target) and spec.detour > 0.0:
            values, grads = [s.barriers.value(z)], [s.barriers.gradient(z)]
            if s.pairs is not None and sensed:
                diff = z - sensed.x
                values.append((diff * diff).sum(axis=1) - (s.pairs.distance + sensed.margin) ** 2)
                grads.append(2.0 * diff)
            monitor.waypoint = detour_waypoint(z, anchor, np.concatenate(values), np.concatenate(grads),
                                               spec.detour, spec.reach)
        if not monitor.active(t):
            return anchor, False
        return (anchor if monitor.waypoint is None else monitor.waypoint), spec.decouple

    def _tracking(self, x: np.ndarray, z: np.ndarray) -> bool:
        """Whether this step's ||x - z|| is within the tracking bound and the agent is not rejoining
        (which ends after ``REJOIN_SETTLE_STEPS`` steps in a row within it and below the speed limit)."""
        bound = self.settings.tracking_bound
        gap = x - z
        within = bound is None or float(gap @ gap) <= bound * bound
        if self.rejoining:  # saturated: on a face of the speed limit's polytope (the QP's rows) or beyond
            limit = self.settings.limits.speed
            directions, scale = self._polytope
            saturated = limit is not None and float((directions @ self._last_command).max()) >= scale * limit * (1.0 - 1e-6)
            self._settled = self._settled + 1 if within and not saturated else 0
            self.rejoining = self._settled < REJOIN_SETTLE_STEPS
        return within and not self.rejoining

    def _motion(self, z: np.ndarray, drift0: np.ndarray, z_free: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """What the barrier conditions constrain, as (free, motion_map, scale): the motion is
        free - motion_map Delta, which is z' for the continuous condition (free = ``drift0``, z' at
        Delta = 0; scale 1) and the held step z_{k+1} - z for the sampled one (free = ``z_free`` - z;
        scale the period)."""
        ref = self.settings.reference
        if self.settings.constraint == "sampled":
            return z_free - z, ref.step_map, ref.period
        return drift0, ref.b_theta, 1.0

    def _circulated(self, delta_star: np.ndarray, z: np.ndarray, h_z: np.ndarray,
                    motion: tuple[np.ndarray, np.ndarray, float], sensed: SensedAgents | None) -> np.ndarray:
        """Delta* whose motion is turned to the agent's right at every obstacle (and, with
        ``circulation.pairs``, every sensed agent) within reach (:func:`swarm.control.circulation.circulate`)."""
        s = self.settings
        assert s.circulation is not None
        free, motion_map, scale = motion
        grad = s.barriers.gradient(z)
        values, grads, others = [h_z], [grad], [np.zeros_like(grad)]
        if s.circulation.pairs and s.pairs is not None and sensed:
            diff = z - sensed.x
            values.append((diff * diff).sum(axis=1) - (s.pairs.distance + sensed.margin) ** 2)
            grads.append(2.0 * diff)
            others.append(sensed.v * scale)  # in the units of the motion: m/s, or m per step
        nominal = free - motion_map @ delta_star
        turned = circulate(nominal, np.concatenate(values), np.concatenate(grads), s.circulation.reach, s.circulation.gain,
                           np.concatenate(others))
        if turned is nominal:
            return delta_star
        return np.linalg.solve(motion_map, free - turned)

    def _rows(self, t: float, x: np.ndarray, z: np.ndarray, h_z: np.ndarray, motion: tuple[np.ndarray, np.ndarray, float],
              u0: np.ndarray, theta2: np.ndarray, sensed: SensedAgents | None
              ) -> tuple[tuple[np.ndarray, np.ndarray] | None, list[tuple[int, int]] | None]:
        """Every QP row of this step with the priority class and row count of each block of rows,
        or (None, None) when there is none; ``motion`` is :meth:`_motion`'s."""
        s = self.settings
        free, motion_map, scale = motion
        mats, vecs, classes = [], [], []

        def add(rows: tuple[np.ndarray, np.ndarray] | None, priority: int) -> None:
            if rows is not None:
                mats.append(rows[0])
                vecs.append(rows[1])
                classes.append((priority, len(rows[1])))

        if s.filter_enabled and (len(s.barriers) or s.keep_in is not None):
            inputs = BufferInputs(t, x, self._last_drift, self._last_regressor_norm)
            if len(s.barriers):
                add(self._field_rows(inputs, z, h_z, s.barriers, motion), OBSTACLE)
            if s.keep_in is not None:
                add(self._field_rows(inputs, z, s.keep_in.value(z), s.keep_in, motion), KEEP_IN)
        if s.filter_enabled and s.pairs is not None and sensed:
            add(self._pair_rows(z, sensed, free, motion_map, scale), OTHER_AGENT)
        limits = s.limits
        if limits.speed is not None or limits.accel is not None:
            directions, cscale = self._polytope
            d_b = self._directions_b
            d_b_u0 = d_b @ u0
            if limits.speed is not None:
                add(velocity_rows(d_b, theta2, d_b_u0, cscale * limits.speed), INPUT_LIMIT)
            if limits.accel is not None:
                add(velocity_rows(d_b, theta2, d_b_u0 - directions @ self._last_command, cscale * limits.accel * s.reference.period),
                    INPUT_LIMIT)
        if not mats:
            return None, None
        if len(mats) == 1:
            return (mats[0], vecs[0]), classes
        return (np.concatenate(mats), np.concatenate(vecs)), classes

    def _field_rows(self, inputs: BufferInputs, z: np.ndarray, h: np.ndarray, field: BarrierField,
                    motion: tuple[np.ndarray, np.ndarray, float]) -> tuple[np.ndarray, np.ndarray]:
        """The rows of every barrier of ``field`` (values ``h`` at z), with the obstacles' gain alpha0
        and the safety buffer (of this step's ``inputs``)."""
        s = self.settings
        free, motion_map, scale = motion
        upsilon = s.buffer(inputs, field, s.alpha0)
        g_mat, g_vec = barrier_rows(h, field.gradient(z), free, motion_map, s.alpha0 * scale, upsilon * scale)
        if s.collision_cone and field is s.barriers and z.size == 2:
            self._cone_rows(z, field, upsilon / s.alpha0, motion, g_mat, g_vec)
        return g_mat, g_vec

    def _cone_rows(self, z: np.ndarray, field: BarrierField, levels: np.ndarray,
                   motion: tuple[np.ndarray, np.ndarray, float], g_mat: np.ndarray, g_vec: np.ndarray) -> None:
        """Put the collision-cone row of every circle of ``field`` in place of its barrier row in
        (``g_mat``, ``g_vec``), for the circle grown to the buffer's level set {h = ``levels``} (K,),
        tangent at this agent's last velocity (:mod:`swarm.control.collision_cone`)."""
        free, motion_map, scale = motion
        start = 0
        for group in field.groups:
            rows = slice(start, start + len(group))
            start += len(group)
            if not isinstance(group, Circles):
                continue
            normals, bounds, usable = cone_bounds(z, group.centers, group.radii_at(levels[rows]),
                                                  1.0 / self.settings.alpha0, self._velocity)
            index = np.flatnonzero(usable) + rows.start  # n^T (free - M Delta) / scale >= b
            g_mat[index] = normals[usable] @ motion_map
            g_vec[index] = normals[usable] @ free - scale * bounds[usable]

    def _pair_rows(self, z: np.ndarray, sensed: SensedAgents, free: np.ndarray, motion_map: np.ndarray,
                   scale: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Inter-agent rows against every sensed agent within range: dh/dt >= -responsibility alpha h,
        or with ``pairs.braking`` -responsibility rate(s) h (:mod:`swarm.control.braking`).

        Without ``use_velocity`` or ``reciprocal``, dh/dt counts this agent's motion only: the other
        is taken as standing still, and one that flies beside or ahead of this one holds it back as
        one at rest would. With ``reciprocal`` (rho the responsibility, g = dh/dz_i), the row is

            g^T (z_i' - w) >= -rho beta,     w = (1 - rho) v_i + rho v_j,

        with v_i this agent's last velocity and v_j the other's: each agent takes its share rho of
        the excess of the pair's closing over the budget beta, from the velocities both have now.
        Two agents with shares summing to 1 that see the same velocities have rows that add up to
        g^T (z_i' - z_j') >= -beta (g_ji = -g_ij where each vehicle is on its reference): the
        pair's condition, whoever flies. The row is the same in every frame that moves at a
        constant velocity: two agents flying side by side are free to, where the condition on z_i'
        alone holds each to the closing of one flying at the other at rest (the reciprocal velocity
        obstacles' split, van den Berg et al. 2011). Velocities a period old or more (delay, loss)
        make the sum hold only to what they changed since."""
        pairs = self.settings.pairs
        assert pairs is not None
        diff = z - sensed.x
        squared = (diff * diff).sum(axis=1)
        near = squared <= pairs.sensing_radius**2
        if not near.any():
            return None
        h = squared[near] - (pairs.distance + sensed.margin[near]) ** 2  # a reckoned one: D + its margin
        grad = 2.0 * diff[near]
        carried: float | np.ndarray = 0.0
        if pairs.use_velocity:
            carried = (grad * sensed.v[near]).sum(axis=1) * scale
        elif pairs.reciprocal:
            frame = (1.0 - pairs.responsibility) * self._velocity + pairs.responsibility * sensed.v[near]
            carried = (grad * frame).sum(axis=1) * scale
        decay: float | np.ndarray = pairs.alpha
        if pairs.braking is not None:  # d' >= -alpha_b(d - D) is h' >= -2 d rate(d - D) (d - D) = -(2 d / (d + D)) rate h
            d, reach = np.sqrt(squared[near]), pairs.distance + sensed.margin[near]
            decay = np.maximum(2.0 * d / (d + reach) * pairs.braking.rate(d - reach), pairs.alpha)
        return barrier_rows(h, grad, free, motion_map, pairs.responsibility * decay * scale, carried)

    def _backstop(self, u: np.ndarray, b_mat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scale u so that ||B u|| <= speed limit (counted); the QP rows normally keep it inside.

        Returns u, shape (m,), and the commanded velocity B u, shape (n,) (m/s).
        """
        motion = b_mat @ u
        limit = self.settings.limits.speed
        if limit is None:
            return u, motion
        speed = math.sqrt(float(motion @ motion))
        if speed <= limit * (1.0 + 1e-9):
            return u, motion
        self.clipped_commands += 1
        scale = limit / speed
        return u * scale, motion * scale

    def _nominal_delta(self, present: Iterable[int]) -> np.ndarray:
        """Delta*_i = sum_j (x*_j - x*_i) over the neighbours present, cached per neighbour set (no
        plan, or past its end; on the plan, :meth:`TransitPlan.offsets`)."""
        s = self.settings
        key = frozenset(present)
        cached = self._target_sums.get(key)
        if cached is None:
            cached = sum((s.neighbour_targets[j] - s.target for j in key), np.zeros_like(s.target))
            self._target_sums[key] = cached
        return cached
