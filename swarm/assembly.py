"""Turn a validated scenario into the graph, the gain design, the true plant and the controllers."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from swarm.control.adaptive_law import AdaptiveLaw
from swarm.control.agent_controller import AgentController, Circulation, ControllerSettings, InputLimits, PairSafety
from swarm.control.stall import StallResolution
from swarm.control.authority import authority_radius
from swarm.control.barriers import BarrierField, KeepIn
from swarm.control.braking import Braking
from swarm.control.design import Design, design_gains
from swarm.control.matching import matching_parameters
from swarm.control.reference_model import ReferenceModel
from swarm.control.safety_buffer import EtaBarBuffer, ScheduleBuffer, corollary1_error_bound
from swarm.control.transit import Route, TransitPlan, TransitProfile, rounded, route
from swarm.graph import Graph
from swarm.obstacles import build_barriers
from swarm.scenario import AgentSpec, BrakingSpec, CircleSpec, EtaBarUpsilon, Scenario
from swarm.link_faults import LinkFaults
from swarm.sim.network import NeighbourNetwork
from sim_plant.copter_plant import CopterPlant
from sim_plant.uncertain_plant import UncertainLinearPlant

Plant = UncertainLinearPlant | CopterPlant


def build_graph(s: Scenario) -> Graph:
    """The design communication graph."""
    return Graph.from_edges([a.id for a in s.agents], s.graph.edges)


def build_design(s: Scenario) -> Design:
    """Gains from Theorem 1 / eq. (P) for the scenario's reference model (raises DesignError)."""
    n, m = s.n, s.m
    c = None if s.reference.c == "1/lambda2" else float(s.reference.c)
    return design_gains(
        s.matrix(s.reference.A_m, n, n), s.matrix(s.plant.B, n, m), s.matrix(s.reference.Q0, n, n),
        s.matrix(s.reference.Q, n, n), build_graph(s), c, s.controller.law,
    )


def agents_in_order(s: Scenario) -> list[AgentSpec]:
    """Agent specs sorted by id (the order of every per-agent array)."""
    return sorted(s.agents, key=lambda a: a.id)


def _per_agent(s: Scenario, key: str, rows: int, cols: int) -> np.ndarray:
    """One true-plant matrix per agent, shape (N, rows, cols): the agent's own value or the shared one."""
    shared = getattr(s.plant, key)
    out = []
    for a in agents_in_order(s):
        own = getattr(a.plant, key) if a.plant is not None else None
        out.append(s.matrix(shared if own is None else own, rows, cols).reshape(rows, cols))
    return np.array(out).reshape(len(s.agents), rows, cols)


def build_plant(s: Scenario) -> Plant:
    """The true plant of every agent, heterogeneous where an agent overrides A, Lambda or Xi."""
    n, m, p = s.n, s.m, s.p
    lam, xi = _per_agent(s, "Lambda", m, m), _per_agent(s, "Xi", m, p)
    omega = s.plant.omega.build()
    if s.plant.model == "copter":
        cop = s.plant.copter
        gust = cop.gust
        return CopterPlant(
            lam, xi, omega, cop.accel_limit, cop.jerk_limit, cop.velocity_gain, cop.accel_gain,
            np.zeros(n) if cop.wind is None else np.asarray(cop.wind, dtype=float),
            np.zeros(n) if gust is None else np.asarray(gust.amplitude, dtype=float),
            1.0 if gust is None else gust.period,
        )
    b = np.repeat(s.matrix(s.plant.B, n, m)[None], len(s.agents), axis=0)
    return UncertainLinearPlant(_per_agent(s, "A", n, n), b, lam, xi, omega)


def _circulation(s: Scenario) -> Circulation | None:
    """The controller's circulation of the nominal input, None unless ``filter.resolution.mode = "circulation"``."""
    spec = s.filter.resolution
    return Circulation(spec.reach, spec.gain, spec.pairs) if s.resolution_mode == "circulation" else None


def _stall(s: Scenario) -> StallResolution | None:
    """The controller's stall-triggered resolution, None unless ``filter.resolution`` is in ``stall``
    mode (the default law's ``auto``)."""
    spec = s.filter.resolution
    if s.resolution_mode != "stall":
        return None
    return StallResolution(spec.window, spec.progress, spec.distance, spec.hold, spec.decouple, spec.detour, spec.reach)


def _gains(s: Scenario) -> tuple[np.ndarray, ...]:
    m = s.m
    raw = [s.adaptation.Gamma1, s.adaptation.Gamma2, s.adaptation.Gamma3]
    if s.controller.law == "default":
        raw.append(s.adaptation.Gamma4)
    return tuple(s.matrix(g, m, m) for g in raw)


def _buffer(s: Scenario, design: Design) -> ScheduleBuffer | EtaBarBuffer:
    up = s.filter.upsilon
    if not isinstance(up, EtaBarUpsilon):
        return ScheduleBuffer(up.before, up.after, up.T_hat)
    gamma_max = max(float(np.linalg.eigvalsh(g)[-1]) for g in _gains(s))
    e_bound = up.E if up.E is not None else corollary1_error_bound(design.p_mat, up.C_e, up.C_Lambda, up.C_theta, gamma_max)
    return EtaBarBuffer(e_bound, up.eps_e, up.eps_u, up.C_theta, up.C_Lambda, s.matrix(up.A_bar, s.n, s.n),
                        np.abs(design.b).sum(axis=1), up.T_hat)


def _adaptive_law(s: Scenario, design: Design) -> AdaptiveLaw:
    n, m, p = s.n, s.m, s.p
    gains = _gains(s)
    lam_hat = s.matrix(s.estimate.Lambda, m, m)
    omega_map = np.diag(np.sign(np.diag(lam_hat))) @ design.b.T @ design.p_mat
    bounds = None
    if s.adaptation.bounds is not None:
        spec = s.adaptation.bounds
        given = [spec.theta1, spec.theta2, spec.theta3, spec.theta4][: len(gains)]
        bounds = tuple((-math.inf, math.inf) if b is None else (float(b[0]), float(b[1])) for b in given)
    return AdaptiveLaw(gains, (n, n, p, n)[: len(gains)], omega_map,
                       s.adaptation.m0 if s.adaptation.normalise else None, s.adaptation.floor, bounds,
                       s.adaptation.normalise == "blocks")


def _pairs(s: Scenario) -> PairSafety | None:
    spec = s.interagent
    if spec is None or not spec.enabled:
        return None
    return PairSafety(spec.safety_radius + spec.margin, spec.sensing_radius, spec.alpha, spec.responsibility, spec.use_velocity,
                      spec.reciprocal, _braking(spec.braking))


def _braking(spec: BrakingSpec | None) -> Braking | None:
    """The braking class-K function of a ``braking`` table, None without one."""
    return None if spec is None else Braking(spec.accel, spec.reaction)


@dataclass(frozen=True)
class Assembly:
    """Everything a run needs, built once from a scenario."""

    scenario: Scenario
    graph: Graph
    design: Design
    plant: Plant
    ids: tuple[int, ...]
    x0: np.ndarray
    targets: np.ndarray
    barriers: BarrierField

    @property
    def authority_radius(self) -> float | None:
        """Radius (m) about the origin beyond which the drift of the scenario's true plant beats the
        speed limit (:mod:`swarm.control.authority`); None without a limit, a drift, or a linear plant."""
        plant = self.plant
        if not isinstance(plant, UncertainLinearPlant):
            return None
        return authority_radius(plant.a, plant.b, plant.lam, plant.xi, plant.omega, self.scenario.limits.speed)

    @property
    def keep_in(self) -> BarrierField | None:
        """The ball the filter keeps each agent's reference in: the authority radius less the tube
        (``filter.keep_in``), so that the agent, within the tube of its reference, stays where it can
        beat the drift; None without a radius or with ``filter.keep_in = false``."""
        radius = self.authority_radius
        if radius is None or not self.scenario.filter.keep_in:
            return None
        return BarrierField((KeepIn(np.zeros(self.scenario.n), radius),), self.scenario.n).inflated(self.scenario.filter.tube)

    @property
    def parameter_columns(self) -> int:
        """q, the columns of theta = [theta_1 theta_2 theta_3 (theta_4)]: n + n + p (+ n)."""
        s = self.scenario
        return 2 * s.n + s.p + (s.n if s.controller.law == "default" else 0)

    def controller(self, agent_id: int) -> AgentController:
        """A fresh controller for one agent (z(0) = x(0), theta(0) from the estimates)."""
        s, design = self.scenario, self.design
        n, m, p = s.n, s.m, s.p
        k = self.ids.index(agent_id)
        target_of = dict(zip(self.ids, self.targets))
        reference = ReferenceModel(design.a_m, design.b, design.theta, design.b_r, s.reference.feedback, s.control_period)
        theta0 = matching_parameters(design, s.matrix(s.estimate.A, n, n), s.matrix(s.estimate.Lambda, m, m),
                                     s.matrix(s.estimate.Xi, m, p)).stacked()
        settings = ControllerSettings(
            agent_id=agent_id,
            target=self.targets[k],
            neighbour_targets={j: target_of[j] for j in self.graph.neighbours(agent_id)},
            law=s.controller.law,
            reference=reference,
            adaptive_law=_adaptive_law(s, design),
            adaptation=s.adaptation.enabled,
            omega=s.plant.omega.build(),
            barriers=self.barriers.inflated(s.filter.tube) if s.filter.tube else self.barriers,
            filter_enabled=s.filter.enabled,
            constraint=s.filter.constraint,
            alpha0=s.filter.alpha0,
            collision_cone=s.filter.obstacle_condition == "cone",
            buffer=_buffer(s, design),
            pairs=_pairs(s),
            limits=InputLimits(s.limits.speed, s.limits.accel),
            tracking_bound=s.tracking_bound,
            circulation=_circulation(s),
            keep_in=self.keep_in,
            stall=_stall(s),
            transit=self._transit(agent_id, reference),
        )
        return AgentController(settings, self.x0[k], theta0)

    @cached_property
    def transit_routes(self) -> dict[int, Route] | None:
        """Every agent's route of the planned transit (:func:`swarm.control.transit.route`: around the
        circles, inflated by the tube and ``reference.transit.clearance``; its corners rounded by
        :func:`swarm.control.transit.rounded` to ``turn_radius``, half the clearance outside the
        tubes), by id; None without ``reference.transit``."""
        spec = self.scenario.reference.transit
        if spec is None:
            return None
        tube = self.scenario.filter.tube
        circles = [(np.asarray(o.center, dtype=float), o.radius + tube) for o in self.scenario.obstacles
                   if isinstance(o, CircleSpec) and self.scenario.n == 2]  # routes are planned in the plane
        around = [(c, r + spec.clearance) for c, r in circles]
        corners = [(c, r + 0.5 * spec.clearance) for c, r in circles]
        return {i: Route(rounded(route(self.x0[k], self.targets[k], around), spec.turn_radius, corners))
                for k, i in enumerate(self.ids)}

    @cached_property
    def transit_profile(self) -> TransitProfile | None:
        """The planned transit's common profile, for the longest route; None without ``reference.transit``."""
        spec, routes = self.scenario.reference.transit, self.transit_routes
        if spec is None or routes is None:
            return None
        return TransitProfile.for_longest(max(r.length for r in routes.values()), spec.speed, spec.accel)

    def _transit(self, agent_id: int, reference: ReferenceModel) -> TransitPlan | None:
        """Agent ``agent_id``'s share of the planned transit (its reference command held by
        ``reference``), None without one."""
        profile, routes = self.transit_profile, self.transit_routes
        if profile is None or routes is None:
            return None
        return TransitPlan(profile, routes[agent_id], {j: routes[j] for j in self.graph.neighbours(agent_id)},
                           reference.period, TransitPlan.lead_of(reference))

    def link_faults(self) -> LinkFaults:
        """The scenario's scheduled link faults."""
        return LinkFaults.of(self.scenario.faults)

    def network(self) -> NeighbourNetwork:
        """The simulated delivery of neighbour data for this scenario."""
        s, period = self.scenario, self.scenario.control_period
        net = s.network
        every = 1 if net.neighbour_rate is None else int(round((1.0 / net.neighbour_rate) / period))
        return NeighbourNetwork(self.graph, every, period if net.delay is None else net.delay, net.drop_probability,
                                net.seed, net.age_limit, self.link_faults())


def assemble(s: Scenario) -> Assembly:
    """Build graph, design (raises DesignError) and plant for a scenario."""
    agents = agents_in_order(s)
    return Assembly(
        scenario=s,
        graph=build_graph(s),
        design=build_design(s),
        plant=build_plant(s),
        ids=tuple(a.id for a in agents),
        x0=np.array([a.x0 for a in agents], dtype=float),
        targets=np.array([a.target for a in agents], dtype=float),
        barriers=build_barriers(s.obstacles, s.n),
    )
