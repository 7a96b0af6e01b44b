"""One flown vehicle: its flight sequence on a thread of its own, from connect to disarmed.

connect (HEARTBEAT from the expected system) -> estimator ready -> guided mode (confirmed by
HEARTBEAT) -> armed (confirmed) -> takeoff to the vehicle's altitude -> ``airborne`` -> (the
gateway starts the formation) ``formation`` -> land (at the end, on Ctrl-C, or when the agent is
gone for good) -> disarmed, ``landed``. Each step has a timeout; a step that fails raises
:class:`FlightError` naming the vehicle, the step and, for a refused command, the command and its
MAV_RESULT; the vehicle is then ``failed`` and lands if it flies.

Setpoints are SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_LOCAL_NED with type_mask 1479: velocity and
yaw rate (0: the heading is held, where with yaw ignored ArduCopter turns to face its direction of
travel and adds that turn to its lag). The horizontal velocity is the agent's; the vertical one is
the gateway's altitude hold, a proportional climb toward the vehicle's altitude above its home. For
a firmware that flies velocity on its velocity estimate alone (PX4) they can carry a horizontal
position target too (type_mask 1476; ``vehicles.anchor_setpoints``), integrated from the velocities
(:mod:`gateway.position_anchor`); a hold anchors it where the vehicle is.

Safety chain: an agent's command is sent on at once; when the newest is older than the age limit
(or the agent's liveliness token is gone) the vehicle is ``holding``: zero horizontal velocity,
altitude held, streamed every control period - a stale command is never sent again. A vehicle
whose HEARTBEAT stops for ``heartbeat_timeout`` is ``lost`` until it is heard again.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gateway.autopilots.base import Autopilot
from gateway.link import LinkError, VehicleLink, command_name, result_name
from gateway.position_anchor import PositionAnchor
from swarm.frames import GeoPoint, ned_of

VELOCITY_YAW_RATE_MASK = 1479  # use vx, vy, vz and yaw rate; ignore position, acceleration and yaw
ANCHORED_MASK = 1476  # use x, y as well (a position target with the velocity as feed-forward); ignore z
ALTITUDE_GAIN = 0.8  # climb rate per metre of altitude error (1/s)
CLIMB_LIMIT = 1.0  # m/s
AIRBORNE_MARGIN = 0.3  # m below the flight altitude that counts as there
HEARTBEAT_PERIOD = 1.0
ACK_TIMEOUT = 1.5
ACK_TRIES = 3  # sends of one command without an answer
REFUSED_TRIES = 3  # attempts of a step whose command is refused
PARAM_TIMEOUT = 3.0
TIMEOUTS = {"connect": 30.0, "estimator": 120.0, "mode": 10.0, "arming": 5.0, "takeoff": 60.0, "landing": 120.0}
HEARD_WITHIN = 2  # control periods after its last report in which a setpoint can still have reached a vehicle
BRAKING = 2.5  # m/s^2: how a vehicle brakes at its setpoint timeout (ArduCopter WPNAV_ACCEL; PX4 MPC_ACC_HOR is 3)
RECKONING_SPREAD = 0.25  # how far a vehicle's true speed can be off its setpoint's, as a share of it
ON_THE_WAY_UP = 0.5  # m above home: a takeoff that answered FAILED but climbs anyway is under way


class FlightError(RuntimeError):
    """A step of the flight sequence failed."""


class LandNow(Exception):
    """The vehicle was asked to land while its sequence was still running."""


@dataclass(frozen=True)
class Report:
    """The vehicle's newest position report in the swarm frame.

    Attributes
    ----------
    at : float
        Arrival time (s, ``time.monotonic``).
    x : ndarray, shape (2,)
        Horizontal position, north and east (m).
    v : ndarray, shape (2,)
        Horizontal velocity (m/s).
    height : float
        Height above its home (m).
    """

    at: float
    x: np.ndarray
    v: np.ndarray
    height: float


class Vehicle:
    """One vehicle flown through its autopilot.

    Parameters
    ----------
    vid : int
        The agent id of the vehicle.
    url : str
        pymavlink connection string.
    autopilot : Autopilot
    system_id : int
        The MAVLink system id it must have.
    altitude : float
        Flight altitude above its home (m).
    origin : GeoPoint
        The swarm frame's origin.
    period : float
        Control period (s): setpoints stream at least this often.
    age_limit : float
        A command older than this is not acted on (s).
    heartbeat_timeout : float
        No HEARTBEAT for this long: the vehicle is lost (s).
    anchor : bool
        Anchor the setpoints in position (:mod:`gateway.position_anchor`) where the autopilot has an
        anchor leash (PX4); ignored for one that anchors them itself.
    on_status : callable
        ``on_status(vid, phase, detail)`` at every change of phase (from this vehicle's thread).
    """

    def __init__(self, vid: int, url: str, autopilot: Autopilot, system_id: int, altitude: float, origin: GeoPoint,
                 period: float, age_limit: float, heartbeat_timeout: float, anchor: bool,
                 on_status: Callable[[int, str, str], None]):
        self.id, self.url, self.autopilot, self.system_id = vid, url, autopilot, system_id
        self.name = f"vehicle {vid}"
        self.altitude, self.origin, self.period = altitude, origin, period
        self.age_limit, self.heartbeat_timeout, self.on_status = age_limit, heartbeat_timeout, on_status
        self.link: VehicleLink | None = None
        self.phase, self.detail = "connecting", ""
        self.report: Report | None = None
        self.armed = False
        self.custom_mode: int | None = None
        self.last_heartbeat: float | None = None
        self.estimator_flags: int | None = None
        self.ekf_origin: GeoPoint | None = None
        self.home: tuple[GeoPoint, np.ndarray] | None = None  # geodetic home and its local NED position
        self.first_home_at: float | None = None
        self.local: np.ndarray | None = None  # LOCAL_POSITION_NED x, y, z (m)
        self.global_x: np.ndarray | None = None  # GLOBAL_POSITION_INT in the swarm frame, shape (3,) (m)
        self.boot_ms = 0
        self.acks: dict[int, int] = {}
        self.params: dict[str, float] = {}
        self.warnings: deque[tuple[int, str]] = deque(maxlen=16)  # newest STATUSTEXT warnings: (number, text)
        self.warnings_heard = 0
        self.streaming = False
        self.target_height: float | None = None  # altitude hold target above home (m); None: no climb
        self.last_setpoint_at = -np.inf
        self.last_command_at: float | None = None
        self.sent: deque[tuple[float, np.ndarray]] = deque(maxlen=8)  # newest setpoints it can have heard: (time, u)
        self.anchor = None if autopilot.anchor_leash is None or not anchor else \
            PositionAnchor(autopilot.anchor_leash, autopilot.anchor_integral, autopilot.anchor_integral_limit)
        self.agent_gone_at: float | None = None
        self.holds = 0  # times the vehicle went to holding
        self._land_reason: str | None = None
        self._landing = False  # the landing sequence runs (a landing asked for meanwhile is this one)
        self._before_lost = "connecting"
        self._last_heartbeat_sent = -np.inf
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.run, name=self.name, daemon=True)

    # ---- what the gateway calls ------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def join(self, timeout: float) -> None:
        self._thread.join(timeout)

    @property
    def done(self) -> bool:
        """The sequence has ended (landed, failed, or stopped)."""
        return not self._thread.is_alive()

    def command(self, u: np.ndarray) -> bool:
        """Send an agent's horizontal velocity u (north, east; m/s) at once, with the altitude hold;
        False (nothing sent) unless the vehicle flies the formation and its agent is there."""
        if self.phase not in ("formation", "holding") or self.agent_gone_at is not None:
            return False
        self.last_command_at = time.monotonic()
        self._send_velocity(float(u[0]), float(u[1]))
        return True

    def reckoned(self, now: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Where a vehicle that stopped reporting is by now, as its autopilot flies it, and how far
        from there it can be.

        It flies at the velocity of the last setpoint it can have heard (its last reported one when it
        had none) until its setpoint timeout (GUID_TIMEOUT, COM_OF_LOSS_T: it cannot hear the gateway's
        hold), then brakes at ``BRAKING`` to a stop - so that the others keep clear of where it can
        be, not of where it was. Its true velocity differs from that one by its unknown response (up
        to ``RECKONING_SPREAD`` of the speed) and by what it was flying off its setpoint at its last
        report (``|v - u|``), so the margin grows by both for as long as it is reckoned to fly on.

        Returns
        -------
        x : ndarray, shape (2,)
            Reckoned position (m).
        v : ndarray, shape (2,)
            Reckoned velocity (m/s).
        margin : float
            How far from ``x`` it can be (m): ``(RECKONING_SPREAD |u| + |v - u|) t``, with t the time
            at the speed of ``u`` that the reckoned travel amounts to (s).
        """
        assert self.report is not None
        timeout = self.params.get(self.autopilot.setpoint_timeout_param, self.autopilot.setpoint_timeout_s)
        heard = [u for at, u in self.sent if at <= self.report.at + HEARD_WITHIN * self.period]
        velocity = heard[-1] if heard else self.report.v  # what it flies on: its last setpoint, else its last speed
        speed = float(np.linalg.norm(velocity))
        spread = RECKONING_SPREAD * speed + float(np.linalg.norm(self.report.v - velocity))  # m/s
        age = now - self.report.at
        if age <= timeout:
            return self.report.x + velocity * age, velocity, spread * age
        braking = min(age - timeout, speed / BRAKING)
        slowing = max(0.0, 1.0 - BRAKING * braking / max(speed, 1e-9))
        travelled = timeout + braking * (1.0 + slowing) / 2.0  # s at that speed
        return self.report.x + velocity * travelled, velocity * slowing, spread * travelled

    def begin_formation(self) -> None:
        """The flight clock has started: take the agent's commands."""
        if self.phase == "airborne":
            self._set_phase("formation", "")

    def agent_gone(self, gone: bool) -> None:
        """The agent's liveliness token went (``True``) or came back."""
        self.agent_gone_at = (self.agent_gone_at or time.monotonic()) if gone else None

    def land(self, reason: str) -> None:
        """Land as soon as the sequence can (any thread)."""
        if self._land_reason is None:
            self._land_reason = reason

    def stop(self) -> None:
        """End the thread without landing (after a landing timed out)."""
        self._stop.set()

    # ---- the sequence ----------------------------------------------------------------------
    def run(self) -> None:
        try:
            try:
                self._set_phase("connecting", self.url)
                self._connect()
                self._await_estimator()
                self._take_mode()
                self._arm()
                self._take_off()
                self._set_phase("airborne", f"{self.altitude:g} m above home")
                self._serve()
            except LandNow:
                pass
            except (FlightError, LinkError) as err:
                self._set_phase("failed", str(err))
            if self.armed and not self._stop.is_set():
                self._land()
            elif self.phase != "failed":
                self._set_phase("landed", "never took off" if self.phase != "landing" else "")
        except (FlightError, LinkError) as err:
            self._set_phase("failed", str(err))
        except _Stopped:
            pass
        finally:
            if self.link is not None:
                self.link.close()

    def _connect(self) -> None:
        self.link = VehicleLink(self.url, self.name, self.system_id)
        self.link.heartbeat()  # a vehicle that waits for its ground station to speak first (udpout) hears us
        self._wait("connect", lambda: None if self.last_heartbeat is not None else f"no HEARTBEAT on {self.url}")
        rates = self.autopilot.message_rates(min(50.0, 2.0 / self.period))
        for message_id, hz in rates.items():
            self.link.request_interval(message_id, hz)
        self._check_setpoint_timeout()

    def _check_setpoint_timeout(self) -> None:
        """The age limit must be shorter than the firmware's own setpoint timeout, read from the vehicle."""
        name = self.autopilot.setpoint_timeout_param
        assert self.link is not None
        self.link.request_parameter(name)
        try:
            self._wait("connect", lambda: None if name in self.params else f"no PARAM_VALUE for {name}", PARAM_TIMEOUT)
        except FlightError:
            print(f"{self.name}: {name} not read ({PARAM_TIMEOUT:g} s): the scenario's check against its default stands",
                  flush=True)
            return
        if self.age_limit >= self.params[name]:
            raise FlightError(f"{self.name}: connect: the command age limit {self.age_limit:g} s is not shorter than "
                              f"the vehicle's {name} = {self.params[name]:g} s")

    def _await_estimator(self) -> None:
        self._set_phase("estimator", f"waiting for {self.autopilot.estimator_message}")

        def missing() -> str | None:
            lacking = self.autopilot.estimator_missing(self.estimator_flags)
            if lacking is not None:
                return lacking
            if self.offset() is None or self.local is None:
                return "no origin or home position yet"
            if self.first_home_at is None or time.monotonic() - self.first_home_at < self.autopilot.boot_settle_s:
                return "boot not finished (first HOME_POSITION)"
            return None

        self._wait("estimator", missing)

    def _take_mode(self) -> None:
        self._set_phase("mode", self.autopilot.guided_mode)
        if self.autopilot.streams_before_mode:
            self.streaming = True
            self._pause(self.autopilot.stream_lead_s)
        command, params = self.autopilot.guided_command()
        self._require("mode", f"{self.autopilot.guided_mode} refused", command, params,
                      lambda: self.custom_mode is not None and self.autopilot.is_guided(self.custom_mode))

    def _arm(self) -> None:
        self._set_phase("arming", "")
        self._require("arming", "arming refused", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,), lambda: self.armed)

    def _take_off(self) -> None:
        self._set_phase("takeoff", f"to {self.altitude:g} m")
        takeoff = self.autopilot.takeoff_command(self.altitude)
        if takeoff is not None:
            command, params = takeoff
            result = self._command("takeoff", command, params)
            if result != mavlink.MAV_RESULT_ACCEPTED and self._height() < ON_THE_WAY_UP:
                raise FlightError(f"{self.name}: takeoff refused: {command_name(command)} answered {result_name(result)}")
        self.target_height = self.altitude
        if takeoff is None:
            self.streaming = True
        self._wait("takeoff", lambda: None if self._height() >= self.altitude - AIRBORNE_MARGIN else
                   f"at {self._height():.2f} m of {self.altitude:g} m")
        self.streaming = True

    def _serve(self) -> None:
        """Until asked to land: stream, hold, watch (the agent's commands come through :meth:`command`)."""
        while True:
            self._pump(self.period / 2)

    def _land(self) -> None:
        self._landing = True
        self.streaming = False
        self._set_phase("landing", self._land_reason or "")
        self._land_reason = self._land_reason or "landing"
        command, params = self.autopilot.land_command()
        for attempt in range(REFUSED_TRIES):
            result = self._command("landing", command, params)
            if result == mavlink.MAV_RESULT_ACCEPTED:
                break
            print(f"{self.name}: landing: {command_name(command)} answered {result_name(result)} "
                  f"(try {attempt + 1} of {REFUSED_TRIES})", flush=True)
            self._pause(1.0)
        else:
            raise FlightError(f"{self.name}: landing refused: {command_name(command)} answered {result_name(result)} "
                              f"{REFUSED_TRIES} times")
        self._wait("landing", lambda: None if not self.armed else f"at {self._height():.2f} m, still armed")
        where = "" if self.global_x is None else \
            f" at north {self.global_x[0]:.3f} m, east {self.global_x[1]:.3f} m of the swarm frame (GLOBAL_POSITION_INT)"
        self._set_phase("landed", "disarmed" + where)

    # ---- commands --------------------------------------------------------------------------
    def _command(self, step: str, command: int, params: tuple[float, ...]) -> int:
        """Send a COMMAND_LONG until it is answered (``ACK_TRIES`` sends); its MAV_RESULT."""
        assert self.link is not None
        for attempt in range(ACK_TRIES):
            self.acks.pop(command, None)
            self.link.command_long(command, params, confirmation=attempt)
            deadline = time.monotonic() + ACK_TIMEOUT
            while time.monotonic() < deadline:
                self._pump(0.02)
                result = self.acks.get(command)
                if result is not None and result != mavlink.MAV_RESULT_IN_PROGRESS:
                    return result
        raise FlightError(f"{self.name}: {step}: no COMMAND_ACK to {command_name(command)} after {ACK_TRIES} sends")

    def _require(self, step: str, refused: str, command: int, params: tuple[float, ...],
                 confirmed: Callable[[], bool]) -> None:
        """Run ``command`` until the HEARTBEAT confirms it (``REFUSED_TRIES`` attempts); the error of a
        refusal quotes the warnings the autopilot gave meanwhile (an ArduPilot PreArm reason)."""
        answer, first_warning = "", self.warnings_heard
        for attempt in range(REFUSED_TRIES):
            result = self._command(step, command, params)
            if result == mavlink.MAV_RESULT_ACCEPTED:
                try:
                    self._wait(step, lambda: None if confirmed() else "not confirmed by HEARTBEAT", TIMEOUTS["arming"])
                    return
                except FlightError:
                    answer = f"{result_name(result)} without the HEARTBEAT showing it"
            else:
                answer = result_name(result)
            print(f"{self.name}: {step}: {command_name(command)} answered {answer} (try {attempt + 1} of "
                  f"{REFUSED_TRIES})", flush=True)
            self._pause(1.0)
        said = list(dict.fromkeys(text for number, text in self.warnings if number >= first_warning))
        reasons = f"; the autopilot said: {'; '.join(said)}" if said else ""
        raise FlightError(f"{self.name}: {refused}: {command_name(command)} answered {answer} {REFUSED_TRIES} times"
                          f"{reasons}")

    def _send_velocity(self, north: float, east: float) -> None:
        link = self.link
        if link is None or link.target is None:
            return
        down = self._climb()
        now = time.monotonic()
        mask, x, y = VELOCITY_YAW_RATE_MASK, 0.0, 0.0
        if self.anchor is not None and self.local is not None:
            mask = ANCHORED_MASK
            x, y = (float(c) for c in self.anchor.target(now, self.local[:2], np.array([north, east])))
        link.send(link.mav.set_position_target_local_ned_encode(
            self.boot_ms, link.target[0], link.target[1], mavlink.MAV_FRAME_LOCAL_NED, mask,
            x, y, 0.0, north, east, down, 0.0, 0.0, 0.0, 0.0, 0.0))
        self.last_setpoint_at = now
        if self.report is not None and self.last_setpoint_at - self.report.at <= HEARD_WITHIN * self.period:
            self.sent.append((self.last_setpoint_at, np.array([north, east])))  # one it can still have heard

    def _climb(self) -> float:
        """The altitude hold's vertical velocity (m/s, NED: negative climbs)."""
        if self.target_height is None:
            return 0.0
        return float(np.clip(ALTITUDE_GAIN * (self._height() - self.target_height), -CLIMB_LIMIT, CLIMB_LIMIT))

    # ---- the link --------------------------------------------------------------------------
    def _wait(self, step: str, missing: Callable[[], str | None], timeout: float | None = None) -> None:
        """Pump the link until ``missing()`` is None; FlightError naming what was missing after the timeout."""
        limit = TIMEOUTS[step] if timeout is None else timeout
        deadline = time.monotonic() + limit
        while (lacking := missing()) is not None:
            if time.monotonic() > deadline:
                raise FlightError(f"{self.name}: {step}: not done within {limit:g} s ({lacking})")
            self._pump(0.05)

    def _pause(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self._pump(0.05)

    def _pump(self, timeout: float) -> None:
        """Read what the vehicle sent, keep our HEARTBEAT and the setpoint stream going, and watch the
        vehicle and its agent (raises LandNow when a landing is asked for during the sequence)."""
        if self._stop.is_set():
            raise _Stopped()
        assert self.link is not None
        if self.link.wait(timeout):
            for msg in self.link.receive():
                self._handle(msg)
        now = time.monotonic()
        if now - self._last_heartbeat_sent >= HEARTBEAT_PERIOD:
            self._last_heartbeat_sent = now
            self.link.heartbeat()
        self._watch(now)
        if self.streaming and now - self.last_setpoint_at >= self.period and not self._command_fresh(now):
            self._send_velocity(0.0, 0.0)
        if self._land_reason is not None and not self._landing:
            raise LandNow()

    def _command_fresh(self, now: float) -> bool:
        return (self.phase == "formation" and self.last_command_at is not None
                and now - self.last_command_at <= self.age_limit)

    def _watch(self, now: float) -> None:
        if self.last_heartbeat is not None and now - self.last_heartbeat > self.heartbeat_timeout:
            if self.phase != "lost":
                self._before_lost = self.phase
                self._set_phase("lost", f"no HEARTBEAT for {self.heartbeat_timeout:g} s")
        elif self.phase == "lost":
            self._set_phase(self._before_lost, "heard again")
        if self.phase == "formation":
            if self.agent_gone_at is not None:
                self._hold("its agent is gone")
            elif self.last_command_at is not None and now - self.last_command_at > self.age_limit:
                self._hold(f"newest command older than {self.age_limit:g} s")
        elif self.phase == "holding" and self.agent_gone_at is None and self.last_command_at is not None \
                and now - self.last_command_at <= self.age_limit:
            self._set_phase("formation", "commands again")

    def _hold(self, why: str) -> None:
        self.holds += 1
        self._set_phase("holding", why)
        if self.anchor is not None:
            self.anchor.reset()
        self._send_velocity(0.0, 0.0)

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        now = time.monotonic()
        if kind == "HEARTBEAT":
            self.last_heartbeat = now
            self.custom_mode = int(msg.custom_mode)
            self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "LOCAL_POSITION_NED":
            self.boot_ms = int(msg.time_boot_ms)
            self.local = np.array([msg.x, msg.y, msg.z], dtype=float)
            offset = self.offset()
            if offset is not None and np.isfinite(self.local).all():
                velocity = np.array([msg.vx, msg.vy], dtype=float)
                if np.isfinite(velocity).all():
                    self.report = Report(now, self.local[:2] + offset[:2], velocity, self._height())
        elif kind == "GPS_GLOBAL_ORIGIN":
            self.ekf_origin = GeoPoint.from_mavlink(msg.latitude, msg.longitude, msg.altitude)
        elif kind == "HOME_POSITION":
            self.home = (GeoPoint.from_mavlink(msg.latitude, msg.longitude, msg.altitude),
                         np.array([msg.x, msg.y, msg.z], dtype=float))
            self.first_home_at = self.first_home_at or now
        elif kind in ("EKF_STATUS_REPORT", "ESTIMATOR_STATUS"):
            self.estimator_flags = int(msg.flags)
        elif kind == "GLOBAL_POSITION_INT":
            self.global_x = ned_of(self.origin, GeoPoint.from_mavlink(msg.lat, msg.lon, msg.alt))
        elif kind == "COMMAND_ACK":
            self.acks[int(msg.command)] = int(msg.result)
        elif kind == "PARAM_VALUE":
            self.params[msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else str(msg.param_id)] = \
                float(msg.param_value)
        elif kind == "STATUSTEXT" and msg.severity <= mavlink.MAV_SEVERITY_WARNING:
            print(f"{self.name}: autopilot says: {msg.text}", flush=True)
            self.warnings.append((self.warnings_heard, str(msg.text)))
            self.warnings_heard += 1

    def offset(self) -> np.ndarray | None:
        """Where the vehicle's local frame's origin lies in the swarm frame, shape (3,) (m), from its
        GPS_GLOBAL_ORIGIN or else its HOME_POSITION; None before either."""
        if self.ekf_origin is not None:
            return ned_of(self.origin, self.ekf_origin)
        if self.home is not None:
            geo, local = self.home
            return ned_of(self.origin, geo) - local
        return None

    def _height(self) -> float:
        """Height above home (m): the local frame's up axis from home's local position (0 before either)."""
        if self.local is None:
            return 0.0
        home_z = self.home[1][2] if self.home is not None else 0.0
        return float(home_z - self.local[2])

    def _set_phase(self, phase: str, detail: str) -> None:
        self.phase, self.detail = phase, detail
        self.on_status(self.id, phase, detail)


class _Stopped(Exception):
    """The thread was told to end without landing."""
