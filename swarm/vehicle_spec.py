"""The scenario's ``[vehicles]`` table: where the vehicles are and how they are flown.

``backend`` says what the gateway talks to:

``plant``
    The bundled plant (``swarm plant``). With ``autopilot = "none"`` (the default) it is the
    paper's plant without flight modes, in lockstep or wall clock; with ``"ardupilot"`` or
    ``"px4"`` it emulates that autopilot's protocol (modes, arming, takeoff, setpoint timeout,
    its own boot clock and EKF origin) and flies in wall clock.
``mavlink``
    Vehicles started by the user, real or SITL: one pymavlink connection string per vehicle
    (``agents[k].vehicle.link``) and an autopilot per vehicle.
``ardupilot-sitl`` / ``px4-sitl``
    ``swarm run`` starts one SITL instance per vehicle itself (binary from ``binary`` or the
    ``ARDUCOPTER`` / ``PX4_SITL`` environment variable), each with its home at the agent's ``x0``
    in the swarm frame, and stops them at the end.

Each vehicle takes off to its altitude (``agents[k].vehicle.altitude``, else ``altitude``; m above
its home) and holds it while the swarm flies the horizontal plane of the swarm frame
(:mod:`swarm.frames`) about ``origin``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field

from swarm.frames import GeoPoint
from swarm.strict_model import StrictModel

if TYPE_CHECKING:
    from swarm.scenario import AgentSpec, Scenario

Backend = Literal["plant", "mavlink", "ardupilot-sitl", "px4-sitl"]
AutopilotName = Literal["none", "ardupilot", "px4"]
SITL_AUTOPILOT = {"ardupilot-sitl": "ardupilot", "px4-sitl": "px4"}
FLOWN_AGE_LIMIT_S = 0.5
PAPER_HOLD_AFTER_PERIODS = 3
SETPOINT_TIMEOUT_S = {"ardupilot": ("GUID_TIMEOUT", 3.0), "px4": ("COM_OF_LOSS_T", 1.0)}  # defaults of both firmwares
PX4_SITL_MAX = 10  # PX4 instances 10 and up all send to UDP 14549


class OriginSpec(StrictModel):
    """The swarm frame's origin: latitude, longitude (degrees), altitude (m above mean sea level)."""

    lat: float = Field(-35.363261, ge=-90.0, le=90.0)
    lon: float = Field(149.165230, ge=-180.0, le=180.0)
    alt: float = 584.0

    def point(self) -> GeoPoint:
        return GeoPoint(self.lat, self.lon, self.alt)


class AgentVehicleSpec(StrictModel):
    """One agent's vehicle: ``agents[k].vehicle``."""

    link: str | None = Field(None, min_length=1, description="pymavlink connection string")
    sysid: int | None = Field(None, ge=1, le=255)
    autopilot: Literal["ardupilot", "px4"] | None = None
    altitude: float | None = Field(None, gt=0.0)


class EmulationSpec(StrictModel):
    """Faults of the bundled plant's autopilot emulation, for tests: ``vehicles.emulation``."""

    refuse_arming: list[int] = []
    refuse_mode: list[int] = []
    wrong_sysid: list[int] = []
    garbage: list[int] = []
    silent_after: dict[str, float] = Field({}, description="vehicle id -> s after arming when it goes silent")


class VehiclesSpec(StrictModel):
    backend: Backend = "plant"
    autopilot: AutopilotName | None = None
    origin: OriginSpec = OriginSpec()
    altitude: float = Field(5.0, gt=0.0)
    binary: str | None = Field(None, min_length=1)
    params: dict[str, float] = {}
    command_age_limit: float | None = Field(None, gt=0.0)  # s; None: age_limit()'s default
    heartbeat_timeout: float = Field(3.0, gt=0.0)
    agent_lost_land_after: float = Field(5.0, ge=0.0)
    landing_timeout: float = Field(150.0, gt=0.0)
    estimator_delay: float = Field(2.0, ge=0.0)
    anchor_setpoints: bool = Field(False, description="velocity setpoints carry a position target integrated from "
                                                      "them, for autopilots that fly velocity on their velocity "
                                                      "estimate alone (PX4); gateway/position_anchor.py")
    emulation: EmulationSpec = EmulationSpec()

    def age_limit(self, period: float) -> float:
        """How old (s) a vehicle's last command may be before the gateway holds it in position:
        ``command_age_limit``, by default ``FLOWN_AGE_LIMIT_S`` for vehicles flown through an autopilot
        and ``PAPER_HOLD_AFTER_PERIODS`` control periods (``period``, s) for the paper's vehicles,
        whose last command is safe for one period only: at 5 m/s a command flown 0.5 s on took a
        vehicle 2 m on, into an obstacle, while 3 periods at 50 Hz are 0.3 m."""
        if self.command_age_limit is not None:
            return self.command_age_limit
        return FLOWN_AGE_LIMIT_S if self.flown else PAPER_HOLD_AFTER_PERIODS * period

    def default_autopilot(self) -> str:
        """The autopilot of vehicles that do not name their own."""
        if self.autopilot is not None:
            return self.autopilot
        return SITL_AUTOPILOT.get(self.backend, "none")

    def autopilot_of(self, agent: AgentSpec) -> str:
        """``"none"``, ``"ardupilot"`` or ``"px4"``: how agent's vehicle is flown."""
        own = agent.vehicle.autopilot if agent.vehicle is not None else None
        return own or self.default_autopilot()

    def altitude_of(self, agent: AgentSpec) -> float:
        """Agent's flight altitude (m above its vehicle's home)."""
        own = agent.vehicle.altitude if agent.vehicle is not None else None
        return self.altitude if own is None else own

    def sysid_of(self, agent: AgentSpec) -> int:
        """The MAVLink system id agent's vehicle must have (its own, else the agent id)."""
        own = agent.vehicle.sysid if agent.vehicle is not None else None
        return agent.id if own is None else own

    @property
    def flown(self) -> bool:
        """Whether the vehicles are flown through an autopilot's protocol (not the paper's bare plant)."""
        return self.backend != "plant" or self.default_autopilot() != "none"


def vehicle_problems(s: Scenario) -> list[str]:
    """Checks of ``[vehicles]`` against the rest of the scenario, each naming its key."""
    v, out = s.vehicles, []
    pilots = {a.id: v.autopilot_of(a) for a in s.agents}
    if v.backend in SITL_AUTOPILOT:
        if v.autopilot not in (None, SITL_AUTOPILOT[v.backend]):
            out.append(f"vehicles.autopilot: backend {v.backend!r} flies {SITL_AUTOPILOT[v.backend]!r}, not {v.autopilot!r}")
        for k, a in enumerate(s.agents):
            if a.vehicle is not None and a.vehicle.link is not None:
                out.append(f"agents[{k}].vehicle.link: backend {v.backend!r} starts the vehicles and makes their links")
            if a.vehicle is not None and a.vehicle.autopilot not in (None, SITL_AUTOPILOT[v.backend]):
                out.append(f"agents[{k}].vehicle.autopilot: backend {v.backend!r} flies {SITL_AUTOPILOT[v.backend]!r} only")
            if a.vehicle is not None and a.vehicle.sysid not in (None, a.id):
                out.append(f"agents[{k}].vehicle.sysid: a SITL vehicle's system id is its agent id ({a.id})")
    if v.backend == "px4-sitl":
        for k, a in enumerate(s.agents):
            if a.id > PX4_SITL_MAX:
                out.append(f"agents[{k}].id: px4-sitl runs instance id - 1 with system id = id, for ids 1-{PX4_SITL_MAX} "
                           f"(PX4 sends instances 10 and up to one port), got {a.id}")
    if v.backend == "mavlink":
        for k, a in enumerate(s.agents):
            if a.vehicle is None or a.vehicle.link is None:
                out.append(f"agents[{k}].vehicle.link: backend 'mavlink' needs a connection string for every vehicle "
                           "(e.g. tcp:127.0.0.1:5760, udpin:127.0.0.1:14540, /dev/ttyUSB0,57600)")
            elif pilots[a.id] == "none":
                out.append(f"agents[{k}].vehicle.autopilot: backend 'mavlink' needs 'ardupilot' or 'px4' (here or in "
                           "vehicles.autopilot)")
    if v.backend == "plant":
        for k, a in enumerate(s.agents):
            if a.vehicle is not None and a.vehicle.link is not None:
                out.append(f"agents[{k}].vehicle.link: the bundled plant makes its own links (backend 'plant')")
    emu = v.emulation
    ids = {a.id for a in s.agents}
    for key in ("refuse_arming", "refuse_mode", "wrong_sysid", "garbage"):
        for vid in getattr(emu, key):
            if vid not in ids:
                out.append(f"vehicles.emulation.{key}: {vid} is not an agent id")
    for text, after in emu.silent_after.items():
        if not text.isdigit() or int(text) not in ids:
            out.append(f"vehicles.emulation.silent_after: {text!r} is not an agent id")
        elif after < 0:
            out.append(f"vehicles.emulation.silent_after.{text}: must be >= 0 s, got {after:g}")
    if emu != EmulationSpec() and not (v.backend == "plant" and v.flown):
        out.append("vehicles.emulation: faults of the bundled plant's autopilot emulation need backend 'plant' with "
                   "an autopilot")
    flown = {p for p in pilots.values() if p != "none"}
    if flown and "none" in pilots.values():
        out.append("vehicles.autopilot: either every vehicle is flown through an autopilot or none is")
    if flown and (s.n != 2 or s.m != 2):
        out.append(f"vehicles.autopilot: an autopilot's vehicle flies the horizontal plane with its altitude held, so "
                   f"the scenario needs n = m = 2 (got n = {s.n}, m = {s.m})")
    if flown and v.backend == "plant" and np.any(s.matrix(s.plant.A, s.n, s.n)):
        out.append("vehicles.autopilot: the bundled plant emulates an autopilot's vehicle, which hovers at zero "
                   "velocity: it needs plant.A = 0")
    for pilot in sorted(flown):
        name, timeout = SETPOINT_TIMEOUT_S[pilot]
        if v.age_limit(s.control_period) >= timeout:
            out.append(f"vehicles.command_age_limit: {v.age_limit(s.control_period):g} s must be shorter than {pilot}'s {name} "
                       f"({timeout:g} s), so that the gateway holds a vehicle before its autopilot times out")
    return out
