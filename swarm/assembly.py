"""Turn a validated scenario into the graph, the gain design, the true plant and the controllers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.control.adaptive_law import AdaptiveLaw
from swarm.control.agent_controller import AgentController, ControllerSettings
from swarm.control.barriers import BarrierField
from swarm.control.design import Design, design_gains
from swarm.control.matching import matching_parameters
from swarm.control.reference_model import ReferenceModel
from swarm.control.safety_buffer import EtaBarBuffer, ScheduleBuffer, corollary1_error_bound
from swarm.graph import Graph
from swarm.obstacles import build_barriers
from swarm.scenario import EtaBarUpsilon, Scenario
from sim_plant.uncertain_plant import UncertainLinearPlant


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


def agents_in_order(s: Scenario) -> list:
    """Agent specs sorted by id (the order of every per-agent array)."""
    return sorted(s.agents, key=lambda a: a.id)


def build_plant(s: Scenario) -> UncertainLinearPlant:
    """The true plant of every agent, heterogeneous where an agent overrides A, Lambda or Xi."""
    n, m, p = s.n, s.m, s.p
    stacks: dict[str, list[np.ndarray]] = {"A": [], "B": [], "Lambda": [], "Xi": []}
    for a in agents_in_order(s):
        own = a.plant
        stacks["A"].append(s.matrix(own.A if own and own.A is not None else s.plant.A, n, n))
        stacks["B"].append(s.matrix(s.plant.B, n, m))
        stacks["Lambda"].append(s.matrix(own.Lambda if own and own.Lambda is not None else s.plant.Lambda, m, m))
        stacks["Xi"].append(s.matrix(own.Xi if own and own.Xi is not None else s.plant.Xi, m, p))
    return UncertainLinearPlant(np.array(stacks["A"]), np.array(stacks["B"]), np.array(stacks["Lambda"]),
                                np.array(stacks["Xi"]).reshape(len(s.agents), m, p), s.plant.omega.build())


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


@dataclass(frozen=True)
class Assembly:
    """Everything a run needs, built once from a scenario."""

    scenario: Scenario
    graph: Graph
    design: Design
    plant: UncertainLinearPlant
    ids: tuple[int, ...]
    x0: np.ndarray
    targets: np.ndarray
    barriers: BarrierField

    def controller(self, agent_id: int) -> AgentController:
        """A fresh controller for one agent (z(0) = x(0), theta(0) from the estimates)."""
        s, design = self.scenario, self.design
        n, m, p = s.n, s.m, s.p
        k = self.ids.index(agent_id)
        target_of = dict(zip(self.ids, self.targets))
        reference = ReferenceModel(design.a_m, design.b, design.theta, design.b_r, s.reference.feedback, s.control_period)
        lam_hat = s.matrix(s.estimate.Lambda, m, m)
        omega_map = np.diag(np.sign(np.diag(lam_hat))) @ design.b.T @ design.p_mat
        gains = _gains(s)
        sizes = (n, n, p, n)[: len(gains)]
        theta0 = matching_parameters(design, s.matrix(s.estimate.A, n, n), lam_hat, s.matrix(s.estimate.Xi, m, p)).stacked()
        settings = ControllerSettings(
            agent_id=agent_id,
            target=self.targets[k],
            neighbour_targets={j: target_of[j] for j in self.graph.neighbours(agent_id)},
            law=s.controller.law,
            reference=reference,
            adaptive_law=AdaptiveLaw(gains, sizes, omega_map),
            adaptation=s.adaptation.enabled,
            omega=s.plant.omega.build(),
            barriers=self.barriers.inflated(s.filter.tube) if s.filter.tube else self.barriers,
            filter_enabled=s.filter.enabled,
            alpha0=s.filter.alpha0,
            buffer=_buffer(s, design),
        )
        return AgentController(settings, self.x0[k], theta0)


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
