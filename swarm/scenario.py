"""Scenario files (TOML): schema, validation at load, and ``--set`` overrides.

Every error names the key (dotted path, array elements as ``[k]``) and the reason.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Field, ValidationError, model_validator

from swarm.control.regressors import Omega
from swarm.fault_spec import FaultSpec, fault_problems
from swarm.obstacles import build_barriers
from swarm.overrides import OverrideError, apply_override
from swarm.strict_model import StrictModel as _Strict
from swarm.supervision_spec import SupervisionSpec
from swarm.vehicle_spec import AgentVehicleSpec, VehiclesSpec, vehicle_problems

Matrix = Union[float, list[list[float]]]
Vector = list[float]


class ScenarioError(ValueError):
    """The scenario cannot be loaded; the message lists every problem with its key."""


class PlantParams(_Strict):
    """Per-agent overrides of the true plant (heterogeneous swarms)."""

    A: Matrix | None = None
    Lambda: Matrix | None = None
    Xi: Matrix | None = None


class AgentSpec(_Strict):
    id: int = Field(ge=1)
    x0: Vector
    target: Vector
    plant: PlantParams | None = None
    vehicle: AgentVehicleSpec | None = None


class GraphSpec(_Strict):
    edges: list[tuple[int, int]]


class OmegaSpec(_Strict):
    kind: Literal["sign_trig", "constant", "none"] = "sign_trig"
    frequency: float = 5.0

    def build(self) -> Omega:
        return Omega(self.kind, self.frequency)


class GustSpec(_Strict):
    amplitude: list[float]
    period: float = Field(gt=0.0)


class CopterSpec(_Strict):
    """Velocity tracking of a multicopter: acceleration- and jerk-limited, plus wind (m/s)."""

    accel_limit: float = Field(2.5, gt=0.0)
    jerk_limit: float = Field(5.0, gt=0.0)
    velocity_gain: float = Field(1.4, gt=0.0)
    accel_gain: float = Field(4.0, gt=0.0)
    wind: list[float] | None = None
    gust: GustSpec | None = None


class PlantSpec(_Strict):
    model: Literal["linear", "copter"] = "linear"
    A: Matrix
    B: Matrix
    Lambda: Matrix
    Xi: Matrix = 0.0
    omega: OmegaSpec = OmegaSpec()
    copter: CopterSpec = CopterSpec()


class EstimateSpec(_Strict):
    A: Matrix
    Lambda: Matrix
    Xi: Matrix = 0.0


class TransitSpec(_Strict):
    """The planned transit (swarm/control/transit.py): every agent's reference command moves along a
    route from its x0 to its target, around the circles (in the plane), on one common trapezoidal
    profile that takes the longest route at ``speed`` with ramps of ``accel``."""

    speed: float = Field(gt=0.0)  # m/s: the peak speed on the longest route
    accel: float = Field(gt=0.0)  # m/s^2: the ramps at both ends
    clearance: float = Field(1.0, ge=0.0)  # m: the routes pass circles this far outside their tube
    turn_radius: float = Field(0.0, ge=0.0)  # m: the routes' corners rounded by arcs this wide; 0: sharp corners


class ReferenceSpec(_Strict):
    A_m: Matrix
    Q0: Matrix
    Q: Matrix
    c: float | Literal["1/lambda2"] = "1/lambda2"
    feedback: float = Field(0.0, ge=0.0)
    transit: TransitSpec | None = None  # None: the reference command is the target from the start


class BoundsSpec(_Strict):
    theta1: tuple[float, float] | None = None
    theta2: tuple[float, float] | None = None
    theta3: tuple[float, float] | None = None
    theta4: tuple[float, float] | None = None


class AdaptationSpec(_Strict):
    enabled: bool = True
    Gamma1: Matrix
    Gamma2: Matrix
    Gamma3: Matrix
    Gamma4: Matrix | None = None
    normalise: bool | Literal["blocks"] = False  # "blocks": each block by its own regressor (swarm/control/adaptive_law.py)
    m0: float = Field(1.0, gt=0.0)
    floor: float = Field(1.0, ge=1.0)  # least normalising factor: caps each rate at Gamma_k / floor
    bounds: BoundsSpec | None = None

    @model_validator(mode="after")
    def _floor_of_the_normaliser(self) -> AdaptationSpec:
        if self.floor != 1.0 and not self.normalise:
            raise ValueError("floor needs normalise = true (it is a floor under the normaliser; otherwise it does nothing)")
        return self


class ScheduleUpsilon(_Strict):
    mode: Literal["schedule"]
    before: float = Field(ge=0.0)
    after: float = Field(ge=0.0)
    T_hat: float = Field(ge=0.0)


class EtaBarUpsilon(_Strict):
    mode: Literal["eta_bar"]
    T_hat: float = Field(ge=0.0)
    eps_e: float = Field(ge=0.0)
    eps_u: float = Field(ge=0.0)
    C_theta: float = Field(ge=0.0)
    C_Lambda: float = Field(ge=0.0)
    A_bar: Matrix
    E: float | None = Field(None, ge=0.0)
    C_e: float | None = Field(None, ge=0.0)

    @model_validator(mode="after")
    def _one_error_bound(self) -> EtaBarUpsilon:
        if (self.E is None) == (self.C_e is None):
            raise ValueError("give exactly one of E (the error bound) or C_e (to compute E by Corollary 1)")
        return self


class ResolutionSpec(_Strict):
    """Deadlock resolution of the filter's nominal input: ``circulation`` turns it at every nearby
    constraint (swarm/control/circulation.py); ``stall`` acts on a detected stall, by leaving the
    formation coupling (``decouple``) and/or aiming at a detour waypoint (``detour`` m, > 0) for
    ``hold`` s (swarm/control/stall.py)."""

    mode: Literal["auto", "none", "circulation", "stall"] = "auto"  # auto: stall with the default law, none with the paper's
    reach: float = Field(1.0, gt=0.0)  # m from a constraint's boundary where the turn (or the detour's constraint) counts
    gain: float = Field(1.0, gt=0.0)  # circulation: share of the blocked motion turned tangential
    pairs: bool = False  # circulation: turn at other agents too, not only at obstacles
    window: float = Field(1.5, gt=0.0)  # stall: s over which the error must shrink by ``progress``
    progress: float = Field(0.1, gt=0.0)  # stall: m
    distance: float = Field(0.3, gt=0.0)  # stall: m from the target beyond which a stall counts
    hold: float = Field(3.0, gt=0.0)  # stall: s a remedy lasts
    decouple: bool = True  # stall: leave the formation coupling while the remedy lasts
    detour: float = Field(0.0, ge=0.0)  # stall: m along the blocking constraint's tangent to the waypoint; 0: none

    @model_validator(mode="after")
    def _stall_does_something(self) -> ResolutionSpec:
        if self.mode in ("stall", "auto") and not self.decouple and self.detour == 0.0:
            raise ValueError("filter.resolution: mode \"stall\" needs decouple = true or detour > 0 (otherwise it does nothing)")
        return self


class BrakingSpec(_Strict):
    """The braking class-K function of the pair condition (swarm/control/braking.py): closing speeds
    the vehicles can stop from in the distance they have."""

    accel: float = Field(gt=0.0)  # m/s^2: the deceleration the vehicles can hold
    reaction: float = Field(gt=0.0)  # s: the time before they brake (lag, control period, network age)


class FilterSpec(_Strict):
    enabled: bool = True
    alpha0: float = Field(gt=0.0)
    upsilon: Annotated[Union[ScheduleUpsilon, EtaBarUpsilon], Field(discriminator="mode")]
    tube: float = Field(0.0, ge=0.0)
    constraint: Literal["continuous", "sampled"] = "sampled"
    obstacle_condition: Literal["barrier", "cone"] = "barrier"  # cone: circles in the plane (swarm/control/collision_cone.py)
    resolution: ResolutionSpec = ResolutionSpec()
    keep_in: bool = True  # keep the reference within the authority radius less the tube


class InteragentSpec(_Strict):
    enabled: bool = True
    safety_radius: float = Field(gt=0.0)
    margin: float = Field(0.0, ge=0.0)
    sensing_radius: float = Field(gt=0.0)
    alpha: float = Field(gt=0.0)
    responsibility: float = Field(0.5, gt=0.0, le=1.0)
    use_velocity: bool = False
    reciprocal: bool = False  # the condition in the frame of the pair's (weighted) mean velocity
    braking: BrakingSpec | None = None  # None: the pair condition is linear, alpha h

    @model_validator(mode="after")
    def _one_frame(self) -> InteragentSpec:
        if self.use_velocity and self.reciprocal:
            raise ValueError("use_velocity and reciprocal are both true, and both count the other agent's velocity: "
                             "set one of them")
        return self


class LimitsSpec(_Strict):
    speed: float | None = Field(None, gt=0.0)
    accel: float | None = Field(None, gt=0.0)


class NetworkSpec(_Strict):
    neighbour_rate: float | None = Field(None, gt=0.0)
    delay: float | None = Field(None, ge=0.0)
    drop_probability: float = Field(0.0, ge=0.0, lt=1.0)
    seed: int = 0
    age_limit: float | None = Field(None, gt=0.0)
    tracking_bound: float | None = Field(None, gt=0.0)  # m; None: tracking_bound()'s default
    routers: int = Field(1, ge=1, le=2)  # Zenoh routers swarm run starts (2: neither is a single point of failure)


class CircleSpec(_Strict):
    shape: Literal["circle"]
    center: Vector
    radius: float = Field(gt=0.0)
    form: Literal["squared", "distance"] = "squared"


class HalfPlaneSpec(_Strict):
    shape: Literal["halfplane"]
    normal: Vector
    offset: float


class EllipseSpec(_Strict):
    shape: Literal["ellipse"]
    center: Vector
    semi_axes: Vector
    angle_deg: float = 0.0


ObstacleSpec = Annotated[Union[CircleSpec, HalfPlaneSpec, EllipseSpec], Field(discriminator="shape")]


class SimulationSpec(_Strict):
    dt: float = Field(0.001, gt=0.0, le=0.001)
    duration: float = Field(gt=0.0)
    control_rate: float | None = Field(None, gt=0.0)
    formation_tolerance: float = Field(0.1, gt=0.0)  # m: an agent this close to its target is in formation
    arena: float | None = Field(None, gt=0.0)  # m: radius about the origin; an agent beyond it has diverged


class ControllerSpec(_Strict):
    law: Literal["paper", "default"] = "default"


class Scenario(_Strict):
    """A validated scenario; matrices are available as numpy arrays through the helpers."""

    name: str
    description: str = ""
    agents: list[AgentSpec] = Field(min_length=1)
    graph: GraphSpec
    plant: PlantSpec
    estimate: EstimateSpec
    reference: ReferenceSpec
    adaptation: AdaptationSpec
    filter: FilterSpec
    obstacles: list[ObstacleSpec] = []
    simulation: SimulationSpec
    controller: ControllerSpec = ControllerSpec()
    interagent: InteragentSpec | None = None
    limits: LimitsSpec = LimitsSpec()
    network: NetworkSpec = NetworkSpec()
    faults: list[FaultSpec] = []
    vehicles: VehiclesSpec = VehiclesSpec()
    supervision: SupervisionSpec = SupervisionSpec()

    @property
    def tracking_bound(self) -> float | None:
        """||x - z|| (m) beyond which an agent says it does not track, and its neighbours leave it out:
        ``network.tracking_bound``, by default twice the filter's tube (the margin the safety design
        gives ||x - z||; twice, as copter_4 reaches 1.76 m in a tube of 1 m while the ring's agents
        reach 0.13 m in 0.2 m), and no bound without a tube."""
        if self.network.tracking_bound is not None:
            return self.network.tracking_bound
        return 2.0 * self.filter.tube if self.filter.tube else None

    @property
    def n(self) -> int:
        """State dimension."""
        return len(self.agents[0].x0)

    @property
    def m(self) -> int:
        """Input dimension (columns of B)."""
        b = np.asarray(self.plant.B, dtype=float)
        return self.n if b.ndim == 0 else b.shape[1]

    @property
    def p(self) -> int:
        """Length of omega."""
        return self.plant.omega.build().dim(self.n)

    @property
    def resolution_mode(self) -> str:
        """``filter.resolution.mode`` in effect: ``auto`` is ``stall`` for the default law (it acts on
        a detected stall only) and ``none`` for the paper's law."""
        mode = self.filter.resolution.mode
        return mode if mode != "auto" else ("stall" if self.controller.law == "default" else "none")

    @property
    def control_period(self) -> float:
        """Controller period T (s): 1/control_rate, or dt when unset."""
        rate = self.simulation.control_rate
        return self.simulation.dt if rate is None else 1.0 / rate

    def matrix(self, value: Matrix, rows: int, cols: int) -> np.ndarray:
        """A scalar becomes value * I (rows x cols); a nested list is taken as is."""
        arr = np.asarray(value, dtype=float)
        return float(arr) * np.eye(rows, cols) if arr.ndim == 0 else arr

    def as_paper_law(self) -> Scenario:
        """The same scenario flown with the paper's law and nothing added (for comparisons).

        Paper law (with the two sign fixes), plain gradient adaptation without projection, open-loop
        reference model with c = 1/lambda2, the continuous barrier condition (not the collision
        cone) without a tube, no inter-agent barrier (its safety radius still judges the run), no
        input limits, no tracking bound, no deadlock resolution, no keep-in ball and no planned
        transit.  Plant, estimates, gains, obstacles, rates and network stay as they are.
        """
        return self.model_copy(update={
            "controller": ControllerSpec(law="paper"),
            "adaptation": self.adaptation.model_copy(update={"normalise": False, "floor": 1.0, "bounds": None}),
            "reference": self.reference.model_copy(update={"feedback": 0.0, "c": "1/lambda2", "transit": None}),
            "filter": self.filter.model_copy(update={"constraint": "continuous", "tube": 0.0, "obstacle_condition": "barrier",
                                                     "resolution": ResolutionSpec(mode="none"), "keep_in": False}),
            "interagent": None if self.interagent is None else self.interagent.model_copy(update={"enabled": False}),
            "limits": LimitsSpec(),
            "network": self.network.model_copy(update={"tracking_bound": None}),
        })

    @model_validator(mode="after")
    def _cross_check(self) -> Scenario:
        problems = _cross_problems(self)
        if problems:
            raise ValueError("\n".join(problems))
        return self


def _shape_problem(key: str, value: Any, rows: int, cols: int, what: str) -> str | None:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return None if rows == cols else f"{key}: a scalar means value * I, but {what} must be {rows} x {cols}"
    if arr.shape != (rows, cols):
        return f"{key}: expected shape ({rows}, {cols}) ({what}), got {arr.shape}"
    if not np.all(np.isfinite(arr)):
        return f"{key}: every entry must be finite"
    return None


def _cross_problems(s: Scenario) -> list[str]:
    """Checks that span several keys: dimensions, ids, edges, rates, initial safety."""
    out: list[str] = []
    n = s.n
    ids = [a.id for a in s.agents]
    if s.filter.obstacle_condition == "cone" and n != 2:
        out.append(f"filter.obstacle_condition: the collision cone is a row in the plane (n = 2), but n = {n}")
    if s.filter.obstacle_condition == "cone" and s.filter.alpha0 * s.control_period > 1.0:
        out.append(f"filter.obstacle_condition: the cone's horizon 1/alpha0 = {1.0 / s.filter.alpha0:g} s is shorter than "
                   f"the control period {s.control_period:g} s (a held step could then cross a circle)")
    res = s.filter.resolution
    if res.mode == "circulation" and n != 2:
        out.append(f"filter.resolution.mode: circulation turns the motion in the plane (n = 2), but n = {n}")
    if s.resolution_mode == "stall" and res.detour > 0.0 and n != 2:
        out.append(f"filter.resolution.detour: the detour waypoint is along a tangent in the plane (n = 2), but n = {n}")
    if res.mode == "stall" and s.controller.law != "default":
        out.append("filter.resolution.mode: stall needs controller.law = \"default\" (an agent left out of the coupling "
                   "flies on its reference command, which the paper law does not have)")
    transit = s.reference.transit
    if transit is not None and s.controller.law != "default":
        out.append("reference.transit: the plan moves the reference command, which only controller.law = \"default\" has")
    if transit is not None and s.limits.speed is not None and transit.speed > s.limits.speed:
        out.append(f"reference.transit.speed: {transit.speed:g} m/s is above limits.speed ({s.limits.speed:g} m/s); "
                   "the plan must be flyable under the limit")
    if len(set(ids)) != len(ids):
        out.append(f"agents: ids must be unique, got {ids}")
    for k, a in enumerate(s.agents):
        for key in ("x0", "target"):
            vec = getattr(a, key)
            if len(vec) != n:
                out.append(f"agents[{k}].{key}: expected {n} values (n from agents[0].x0), got {len(vec)}")
            elif not all(math.isfinite(v) for v in vec):
                out.append(f"agents[{k}].{key}: every value must be finite")
    for k, (i, j) in enumerate(s.graph.edges):
        if i not in ids or j not in ids:
            out.append(f"graph.edges[{k}]: ({i}, {j}) names an agent id that is not in agents")
        if i == j:
            out.append(f"graph.edges[{k}]: ({i}, {j}) is a self-loop")
    b = np.asarray(s.plant.B, dtype=float)
    m = n if b.ndim == 0 else (b.shape[1] if b.ndim == 2 else -1)
    if m < 1:
        out.append(f"plant.B: expected an n x m matrix (n = {n}), got shape {b.shape}")
        return out
    p = s.p
    checks = [
        ("plant.A", s.plant.A, n, n, "n x n"),
        ("plant.B", s.plant.B, n, m, "n x m"),
        ("plant.Lambda", s.plant.Lambda, m, m, "m x m"),
        ("plant.Xi", s.plant.Xi, m, p, "m x p"),
        ("estimate.A", s.estimate.A, n, n, "n x n"),
        ("estimate.Lambda", s.estimate.Lambda, m, m, "m x m"),
        ("estimate.Xi", s.estimate.Xi, m, p, "m x p"),
        ("reference.A_m", s.reference.A_m, n, n, "n x n"),
        ("reference.Q0", s.reference.Q0, n, n, "n x n"),
        ("reference.Q", s.reference.Q, n, n, "n x n"),
        ("adaptation.Gamma1", s.adaptation.Gamma1, m, m, "m x m"),
        ("adaptation.Gamma2", s.adaptation.Gamma2, m, m, "m x m"),
        ("adaptation.Gamma3", s.adaptation.Gamma3, m, m, "m x m"),
    ]
    if s.adaptation.Gamma4 is not None:
        checks.append(("adaptation.Gamma4", s.adaptation.Gamma4, m, m, "m x m"))
    elif s.controller.law == "default":
        out.append("adaptation.Gamma4: required by controller.law = 'default' (gain of the reference-command block)")
    if isinstance(s.filter.upsilon, EtaBarUpsilon):
        checks.append(("filter.upsilon.A_bar", s.filter.upsilon.A_bar, n, n, "n x n"))
    for k, a in enumerate(s.agents):
        if a.plant is not None:
            for key, val, r, c, what in (("A", a.plant.A, n, n, "n x n"), ("Lambda", a.plant.Lambda, m, m, "m x m"),
                                         ("Xi", a.plant.Xi, m, p, "m x p")):
                if val is not None:
                    checks.append((f"agents[{k}].plant.{key}", val, r, c, what))
    for key, val, r, c, what in checks:
        problem = _shape_problem(key, val, r, c, what)
        if problem:
            out.append(problem)
    if out:
        return out
    for key, val in [("plant.Lambda", s.plant.Lambda), ("estimate.Lambda", s.estimate.Lambda)] + [
        (f"agents[{k}].plant.Lambda", a.plant.Lambda) for k, a in enumerate(s.agents) if a.plant and a.plant.Lambda is not None
    ]:
        lam = s.matrix(val, m, m)
        if np.any(lam - np.diag(np.diag(lam))) or np.any(np.diag(lam) == 0):
            out.append(f"{key}: must be diagonal with non-zero entries (Assumption 1)")
    for key, val in (("reference.Q0", s.reference.Q0), ("reference.Q", s.reference.Q)) + tuple(
        (f"adaptation.Gamma{k}", g) for k, g in enumerate(
            (s.adaptation.Gamma1, s.adaptation.Gamma2, s.adaptation.Gamma3, s.adaptation.Gamma4), start=1) if g is not None
    ):
        mat = s.matrix(val, *((n, n) if key.startswith("reference") else (m, m)))
        if not np.allclose(mat, mat.T):
            out.append(f"{key}: must be symmetric")
        elif key.startswith("adaptation") and np.linalg.eigvalsh(mat)[0] <= 0:
            out.append(f"{key}: must be positive definite")
    for k, ob in enumerate(s.obstacles):
        vectors = {"circle": ("center",), "halfplane": ("normal",), "ellipse": ("center", "semi_axes")}[ob.shape]
        for key in vectors:
            if len(getattr(ob, key)) != n:
                out.append(f"obstacles[{k}].{key}: expected {n} values, got {len(getattr(ob, key))}")
        if isinstance(ob, HalfPlaneSpec) and not any(ob.normal):
            out.append(f"obstacles[{k}].normal: must be non-zero")
        if isinstance(ob, EllipseSpec):
            if any(a <= 0 for a in ob.semi_axes):
                out.append(f"obstacles[{k}].semi_axes: every semi-axis must be > 0")
            if ob.angle_deg != 0.0 and n != 2:
                out.append(f"obstacles[{k}].angle_deg: a rotation angle is defined only for n = 2")
    edge_set = {tuple(sorted(e)) for e in s.graph.edges}
    ids = {a.id for a in s.agents}
    for k, fault in enumerate(s.faults):
        out.extend(fault_problems(fault, edge_set, ids, s.vehicles.flown, f"faults[{k}]."))
    if s.plant.model == "copter":
        if m != n or not np.allclose(s.matrix(s.plant.B, n, m), np.eye(n)) or np.any(s.matrix(s.plant.A, n, n)):
            out.append("plant.model: the copter model is a velocity-commanded vehicle: it needs A = 0 and B = I")
        wind = s.plant.copter.wind
        if wind is not None and len(wind) != n:
            out.append(f"plant.copter.wind: expected {n} values, got {len(wind)}")
        if s.plant.copter.gust is not None and len(s.plant.copter.gust.amplitude) != n:
            out.append(f"plant.copter.gust.amplitude: expected {n} values, got {len(s.plant.copter.gust.amplitude)}")
    if s.network.neighbour_rate is not None:
        ratio = (1.0 / s.network.neighbour_rate) / s.control_period
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            out.append("network.neighbour_rate: its period must be a whole number (>= 1) of control periods")
    steps = s.control_period / s.simulation.dt
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        out.append(f"simulation.control_rate: the period 1/rate = {s.control_period:.6g} s must be a whole "
                   f"number (>= 1) of simulation.dt = {s.simulation.dt:.6g} s steps")
    out.extend(vehicle_problems(s))
    if out:
        return out
    barriers = build_barriers(s.obstacles, n)
    for k, a in enumerate(s.agents):
        for ob_k, h0 in enumerate(barriers.value(np.asarray(a.x0, dtype=float))):
            if h0 < 0:
                out.append(f"agents[{k}].x0: starts inside obstacles[{ob_k}] (h = {h0:.4g} < 0)")
    return out


def _known_keys() -> set[str]:
    """Every key name of every table of the scenario format (the strict models and their subclasses)."""
    keys: set[str] = set()
    models = list(_Strict.__subclasses__())
    while models:
        model = models.pop()
        keys.update(model.model_fields)
        models.extend(model.__subclasses__())
    return keys


def _format_validation(err: ValidationError, overrides: dict[str, str] | None = None) -> list[str]:
    """One line per problem: ``key: what is wrong``, a misspelled key with the nearest known ones, a
    key set by ``--set`` with the assignment (``overrides``: dotted path -> ``KEY=VALUE``)."""
    lines = []
    overrides = overrides or {}
    for e in err.errors():
        loc, dotted = "", []
        for part in e["loc"]:
            if isinstance(part, int):
                loc += f"[{part}]"
            elif part in ("circle", "halfplane", "ellipse", "schedule", "eta_bar"):
                continue
            else:
                loc += ("." if loc else "") + str(part)
            if part not in ("circle", "halfplane", "ellipse", "schedule", "eta_bar"):
                dotted.append(str(part))
        msg = str(e["msg"]).removeprefix("Value error, ")
        if e["type"] == "extra_forbidden" and dotted:
            near = difflib.get_close_matches(dotted[-1], sorted(_known_keys() - {dotted[-1]}), n=1, cutoff=0.75)
            msg += f" (did you mean {near[0]}?)" if near else ""
        origin = overrides.get(".".join(dotted))
        if origin is not None:
            msg += f" (from --set {origin})"
        if not loc:
            lines.extend(msg.splitlines())
        else:
            lines.append(f"{loc}: {msg}")
    return lines


def parse_scenario(doc: dict[str, Any], source: str = "<scenario>", overrides: dict[str, str] | None = None) -> Scenario:
    """Validate a scenario document (already parsed TOML); ``overrides`` (dotted path -> the
    ``KEY=VALUE`` that set it) let a problem say it came from ``--set``."""
    try:
        return Scenario.model_validate(doc)
    except ValidationError as err:
        lines = _format_validation(err, overrides)
        raise ScenarioError(f"{source}: invalid scenario:\n" + "\n".join("  " + x for x in lines)) from None


def merge_documents(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` on top of ``base``: tables merge key by key, any other value (arrays included) replaces."""
    out = dict(base)
    for key, value in over.items():
        out[key] = merge_documents(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _read_document(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """The TOML document of a scenario file, with the file it ``extends`` (relative to it) merged under it."""
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file" + (f" (extended by {seen[-1]})" if seen else "")) from None
    except IsADirectoryError:
        raise ScenarioError(f"{path}: a directory, not a scenario file (a .toml file, e.g. "
                            f"deploy/scenarios/paper/ring_adaptive_filter.toml)") from None
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: not valid TOML: {err}") from None
    base = doc.pop("extends", None)
    if base is None:
        return doc
    if not isinstance(base, str):
        raise ScenarioError(f"{path}: extends: expected the path of a scenario file, got {base!r}")
    base_path = (path.parent / base).resolve()
    if base_path in seen or base_path == path.resolve():
        raise ScenarioError(f"{path}: extends: {base} extends this file again (a cycle)")
    return merge_documents(_read_document(base_path, (*seen, path.resolve())), doc)


def load_scenario(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read, override and validate a scenario file.

    A file may start with ``extends = "base.toml"`` (a path relative to the file): it is then that
    scenario with this file's tables merged over it (:func:`merge_documents`).

    Parameters
    ----------
    path : str or Path
        TOML file.
    overrides : list of str
        ``KEY=VALUE`` assignments by dotted path, applied before validation.

    Raises
    ------
    ScenarioError
        File missing, not TOML, a bad override, or any invalid key (all listed at once).
    """
    path = Path(path)
    doc = _read_document(path)
    try:
        for item in overrides:
            apply_override(doc, item)
    except OverrideError as err:
        raise ScenarioError(f"{path}: {err}") from None
    origins = {item.split("=", 1)[0].strip(): item for item in overrides}
    return parse_scenario(doc, str(path), origins)
