"""The protocol of an ArduCopter or PX4 autopilot, emulated for one vehicle of the bundled plant.

So that every path of the gateway's flight sequence runs without an autopilot, each vehicle of the
plant (``vehicles.backend = "plant"`` with ``autopilot = "ardupilot"`` or ``"px4"``) answers as that
firmware does over MAVLink:

- **Its own clocks and frame.** ``time_boot_ms`` counts from a boot ``boot_age`` seconds before the
  plant started, and LOCAL_POSITION_NED is relative to the vehicle's EKF origin, its home at its
  ``x0`` in the swarm frame, announced by GPS_GLOBAL_ORIGIN and HOME_POSITION; GLOBAL_POSITION_INT
  carries the geodetic position.
- **An estimator that becomes ready** ``estimator_delay`` s after start (EKF_STATUS_REPORT /
  ESTIMATOR_STATUS flags 0 before, then attitude, velocity and absolute position).
- **Modes and arming.** MAV_CMD_DO_SET_MODE to GUIDED (custom mode 4) / OFFBOARD (main mode 6; only
  while setpoints stream, as PX4 requires), MAV_CMD_COMPONENT_ARM_DISARM (refused before the
  estimator is ready), each answered by COMMAND_ACK and shown in HEARTBEAT; an armed vehicle left on
  the ground disarms after ``AUTO_DISARM_S``.
- **Takeoff and landing.** ArduPilot climbs on MAV_CMD_NAV_TAKEOFF (and ignores velocity setpoints
  until it is up), PX4 on the setpoints' vertical velocity; LAND (custom mode 9) / MAV_CMD_NAV_LAND
  descend, and the vehicle disarms a second after touching down.
- **Setpoint timeouts.** Velocity setpoints act only in the guided mode and only when armed;
  ArduPilot zeroes its velocity target GUID_TIMEOUT after the last one, PX4 leaves OFFBOARD for
  Hold after COM_OF_LOSS_T. Both values are read with PARAM_REQUEST_READ.

The horizontal motion is the scenario's plant (the copter model's velocity response with its
uncertain Lambda, bias and wind) on the setpoint's velocity - plus, for a setpoint with a horizontal
position target (type_mask 1476), the firmware's position gain times the distance to that target
(PSC_POSXY_P, MPC_XY_P) - or, in the air without a fresh setpoint,
on a proportional-integral position hold; the vertical motion is a first-order velocity response. Faults for
tests: ``refuse_arming``, ``refuse_mode``, ``wrong_sysid``, ``garbage`` (ids of vehicles; the last
sends a datagram of random bytes with every period's messages) and ``silent_after`` (vehicle id ->
s after arming at which it stops sending and listening).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from swarm.frames import GeoPoint, geo_of
from sim_plant.position_hold import PositionHold

AUTO_DISARM_S = 10.0  # an armed vehicle on the ground without takeoff disarms after this long
TOUCHDOWN_DISARM_S = 1.0
VERTICAL_TAU = 0.5  # s, time constant of the vertical velocity response
TAKEOFF_CLIMB = 2.5  # m/s, ArduPilot's takeoff climb rate
LAND_DESCENT = 1.0  # m/s
HOLD_GAIN, HOLD_INTEGRAL_GAIN = 1.0, 0.3  # 1/s and 1/s^2: the PI position hold without a setpoint
OFFBOARD_STREAM_S = 0.5  # PX4 accepts OFFBOARD only with a setpoint this recent
READY_FLAGS = 1 | 2 | 4 | 8 | 16 | 32 | 512  # attitude, velocities, positions (rel., abs., vertical), predicted abs.
HEARTBEAT_EVERY, SLOW_EVERY = 1.0, 0.5  # s: HEARTBEAT; origin, home, estimator and landed state


@dataclass(frozen=True)
class Firmware:
    """What the emulation needs of one firmware: its identity, mode numbers and timeout parameter."""

    name: str
    autopilot: int
    boot_mode: int
    guided_mode: int
    land_mode: int
    hold_mode: int
    timeout_param: str
    timeout_s: float
    estimator_message: str
    takeoff_by_command: bool
    position_gain: float  # 1/s: velocity per metre from a setpoint's position target (PSC_POSXY_P, MPC_XY_P)


ARDUPILOT = Firmware("ardupilot", mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, 9, 4, "GUID_TIMEOUT", 3.0,
                     "EKF_STATUS_REPORT", True, 1.0)
PX4 = Firmware("px4", mavlink.MAV_AUTOPILOT_PX4, 4 << 16 | 3 << 24, 6 << 16, 4 << 16 | 6 << 24, 4 << 16 | 3 << 24,
               "COM_OF_LOSS_T", 1.0, "ESTIMATOR_STATUS", False, 0.95)
VELOCITY_ONLY, HORIZONTAL_POSITION = 0b111, 0b100  # the low bits of a type_mask: x, y, z ignored; only z ignored
FIRMWARES = {fw.name: fw for fw in (ARDUPILOT, PX4)}


@dataclass
class EmulationFaults:
    """Faults a test asks of the emulated autopilots, by vehicle id."""

    refuse_arming: frozenset[int] = frozenset()
    refuse_mode: frozenset[int] = frozenset()
    wrong_sysid: frozenset[int] = frozenset()
    garbage: frozenset[int] = frozenset()
    silent_after: dict[int, float] = field(default_factory=dict)


class EmulatedAutopilot:
    """One vehicle's autopilot protocol.

    Parameters
    ----------
    vid : int
        Vehicle (agent) id; its MAVLink system id too, unless the ``wrong_sysid`` fault is on.
    firmware : Firmware
    home : ndarray, shape (2,)
        Its home (= EKF origin) in the swarm frame (m).
    origin : GeoPoint
        The swarm frame's origin.
    boot_age : float
        How long before the plant's start the vehicle booted (s).
    estimator_delay : float
        Time from the plant's start to a ready estimator (s).
    faults : EmulationFaults
    period : float
        The plant's period: :meth:`horizontal_command` is called once per period (s).
    """

    def __init__(self, vid: int, firmware: Firmware, home: np.ndarray, origin: GeoPoint, boot_age: float,
                 estimator_delay: float, faults: EmulationFaults, period: float):
        self.id, self.fw, self.home, self.boot_age = vid, firmware, np.asarray(home, dtype=float), boot_age
        self.home_geo = geo_of(origin, [*self.home, 0.0])
        self.origin = origin
        self.estimator_delay = estimator_delay
        self.system_id = vid + 100 if vid in faults.wrong_sysid else vid
        self.refuse_arming, self.refuse_mode = vid in faults.refuse_arming, vid in faults.refuse_mode
        self.silent_after = faults.silent_after.get(vid)
        self.mode = firmware.boot_mode
        self.armed = False
        self.armed_at: float | None = None
        self.height, self.climb = 0.0, 0.0  # m above home; m/s, up
        self.taking_off_to: float | None = None
        self.on_ground_since: float | None = 0.0
        self.velocity_target = np.zeros(2)  # horizontal, swarm frame (m/s)
        self.position_target: np.ndarray | None = None  # a setpoint's horizontal position target, swarm frame (m)
        self.climb_target = 0.0  # m/s, up
        self.setpoint_at: float | None = None
        self.position_hold = PositionHold(HOLD_GAIN, HOLD_INTEGRAL_GAIN)  # where commands stopped (swarm frame)
        self.period = period
        self.rejected_setpoints = 0
        self._last_heartbeat = self._last_slow = -math.inf

    # ---- state -----------------------------------------------------------------------------
    def silent(self, now: float) -> bool:
        """The ``silent_after`` fault: the vehicle no longer sends or listens."""
        return self.silent_after is not None and self.armed_at is not None and now - self.armed_at >= self.silent_after

    def estimator_ready(self, now: float) -> bool:
        return now >= self.estimator_delay

    @property
    def airborne(self) -> bool:
        return self.height > 0.05 or self.climb > 0.05

    def _guided(self) -> bool:
        return self.mode == self.fw.guided_mode

    def _landing(self) -> bool:
        return self.mode == self.fw.land_mode

    # ---- the link ----------------------------------------------------------------------------
    def handle(self, msg: Any, now: float, mav: Any) -> list[Any]:
        """The replies to one message from the ground station (none from a silent vehicle)."""
        if self.silent(now):
            return []
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            result = self._command(int(msg.command), (msg.param1, msg.param2, msg.param3, msg.param7), now)
            ack = mav.command_ack_encode(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
            if msg.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM and msg.param1 == 1 and \
                    result != mavlink.MAV_RESULT_ACCEPTED:  # the reason first, as ArduPilot's "Arm: ..." lines
                reason = "refused (emulation fault refuse_arming)" if self.refuse_arming else "estimator not ready"
                return [mav.statustext_encode(mavlink.MAV_SEVERITY_CRITICAL, f"Arm: {reason}".encode()), ack]
            return [ack]
        if kind == "PARAM_REQUEST_READ":
            name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else str(msg.param_id)
            if name == self.fw.timeout_param:
                return [mav.param_value_encode(name.encode(), self.fw.timeout_s, mavlink.MAV_PARAM_TYPE_REAL32, 1, 0)]
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._setpoint(msg, now)
        return []

    def _command(self, command: int, params: tuple[float, float, float, float], now: float) -> int:
        p1, p2, p3, p7 = params
        if command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            return mavlink.MAV_RESULT_ACCEPTED
        if command == mavlink.MAV_CMD_DO_SET_MODE:
            return self._set_mode(int(p2) if self.fw is ARDUPILOT else int(p2) << 16 | int(p3) << 24, now)
        if command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            return self._arm(p1 == 1, now)
        if command == mavlink.MAV_CMD_NAV_TAKEOFF and self.fw.takeoff_by_command:
            if not (self.armed and self._guided() and not self.airborne and self.taking_off_to is None):
                return mavlink.MAV_RESULT_FAILED
            self.taking_off_to = float(p7)
            return mavlink.MAV_RESULT_ACCEPTED
        if command == mavlink.MAV_CMD_NAV_LAND:
            self.mode = self.fw.land_mode
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _set_mode(self, mode: int, now: float) -> int:
        if self.refuse_mode:
            return mavlink.MAV_RESULT_DENIED
        if mode not in (self.fw.guided_mode, self.fw.land_mode, self.fw.hold_mode):
            return mavlink.MAV_RESULT_UNSUPPORTED
        if mode == self.fw.guided_mode and self.fw is PX4 and (
                self.setpoint_at is None or now - self.setpoint_at > OFFBOARD_STREAM_S):
            return mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # OFFBOARD needs a setpoint stream first
        self.mode = mode
        return mavlink.MAV_RESULT_ACCEPTED

    def _arm(self, arm: bool, now: float) -> int:
        if not arm:
            if self.airborne:
                return mavlink.MAV_RESULT_DENIED
            self.armed = False
            return mavlink.MAV_RESULT_ACCEPTED
        if self.refuse_arming or not self.estimator_ready(now):
            return mavlink.MAV_RESULT_DENIED
        if not self.armed:
            self.armed, self.armed_at, self.on_ground_since = True, now, now
        return mavlink.MAV_RESULT_ACCEPTED

    def _setpoint(self, msg: Any, now: float) -> None:
        mask = int(msg.type_mask)
        positioned = mask & 0b111 == HORIZONTAL_POSITION
        values = (msg.vx, msg.vy, msg.vz, *((msg.x, msg.y) if positioned else ()))
        if mask & 0b111 not in (VELOCITY_ONLY, HORIZONTAL_POSITION) or mask & 0b111000 or \
                not all(map(math.isfinite, values)):
            self.rejected_setpoints += 1  # neither velocity-only nor with a horizontal position, or not finite
            return
        self.setpoint_at = now
        if not (self._guided() and self.armed) or self.taking_off_to is not None:
            return  # out of the guided mode, disarmed or taking off: not acted on
        self.velocity_target = np.array(values[:2], dtype=float)
        self.position_target = np.array(values[3:], dtype=float) + self.home if positioned else None
        self.climb_target = -float(msg.vz)

    # ---- motion ------------------------------------------------------------------------------
    def horizontal_command(self, now: float, x: np.ndarray) -> np.ndarray:
        """The velocity the vehicle flies now (swarm frame, m/s): its setpoint while that is fresh and
        the vehicle flies in the guided mode; else, in the air, a hold of the position where the hold
        began (proportional-integral, as an autopilot's position loop holds against wind and bias); on
        the ground nothing moves it (see :attr:`grounded`)."""
        if self.fw is PX4 and self._guided() and self.setpoint_at is not None and \
                now - self.setpoint_at > self.fw.timeout_s:
            self.mode = self.fw.hold_mode  # PX4's offboard-loss failsafe: Hold
        fresh = self.setpoint_at is not None and now - self.setpoint_at <= self.fw.timeout_s
        guided = self.armed and self._guided() and fresh and self.taking_off_to is None
        if guided and self.airborne:
            self.position_hold.release()
            if self.position_target is None:
                return self.velocity_target
            return self.velocity_target + self.fw.position_gain * (self.position_target - x)
        if not guided:  # on the ground in the guided mode the setpoint's climb still counts (PX4's takeoff)
            self.velocity_target, self.climb_target, self.position_target = np.zeros(2), 0.0, None
        if not self.position_hold.holding:
            self.position_hold.hold(x)
        if not self.airborne:
            return np.zeros(2)
        return self.position_hold.velocity(x, self.period)

    @property
    def grounded(self) -> bool:
        """On the ground: the plant keeps its horizontal position (no wind moves a landed vehicle)."""
        return not self.airborne

    def step_vertical(self, dt: float, now: float) -> None:
        """Advance height and climb by dt (s); touchdown, auto-disarm."""
        if self.taking_off_to is not None:
            target = min(TAKEOFF_CLIMB, max(0.0, self.taking_off_to - self.height))
            if self.height >= self.taking_off_to - 0.05:
                self.taking_off_to, target = None, 0.0
        elif self._landing() and self.armed:
            target = -LAND_DESCENT
        elif self.armed and self._guided():
            target = self.climb_target
        else:
            target = 0.0
        self.climb += (target - self.climb) * min(1.0, dt / VERTICAL_TAU)
        self.height += self.climb * dt
        if self.height <= 0.0:
            self.height, self.climb = 0.0, max(0.0, self.climb)
            self.on_ground_since = self.on_ground_since if self.on_ground_since is not None else now
        elif self.height > 0.05:
            self.on_ground_since = None
        if self.armed and self.on_ground_since is not None and self.climb <= 0.0:
            grounded = now - self.on_ground_since
            if (self._landing() and grounded >= TOUCHDOWN_DISARM_S) or grounded >= AUTO_DISARM_S:
                self.armed = False
                self.mode = self.fw.hold_mode if self.fw is PX4 else self.mode

    def telemetry(self, now: float, x: np.ndarray, v: np.ndarray, mav: Any) -> list[Any]:
        """This period's messages: LOCAL_POSITION_NED every period; HEARTBEAT, GLOBAL_POSITION_INT,
        origin, home, estimator status and landed state at their lower rates."""
        if self.silent(now):
            return []
        boot_ms = int((now + self.boot_age) * 1000)
        local = x - self.home
        out = [mav.local_position_ned_encode(boot_ms, local[0], local[1], -self.height, v[0], v[1], -self.climb)]
        if now - self._last_heartbeat >= HEARTBEAT_EVERY:
            self._last_heartbeat = now
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            state = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
            out.append(mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, self.fw.autopilot, base, self.mode, state))
            here = geo_of(self.home_geo, [local[0], local[1], -self.height])
            out.append(mav.global_position_int_encode(boot_ms, round(here.lat * 1e7), round(here.lon * 1e7),
                                                      round(here.alt * 1e3), round(self.height * 1e3),
                                                      round(v[0] * 100), round(v[1] * 100), round(-self.climb * 100),
                                                      0))
        if now - self._last_slow >= SLOW_EVERY:
            self._last_slow = now
            lat, lon, alt = round(self.home_geo.lat * 1e7), round(self.home_geo.lon * 1e7), round(self.home_geo.alt * 1e3)
            usec = boot_ms * 1000
            out.append(mav.gps_global_origin_encode(lat, lon, alt, usec))
            out.append(mav.home_position_encode(lat, lon, alt, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, usec))
            flags = READY_FLAGS if self.estimator_ready(now) else 0
            if self.fw is ARDUPILOT:
                out.append(mav.ekf_status_report_encode(flags, 0, 0, 0, 0, 0, 0))
            else:
                out.append(mav.estimator_status_encode(usec, flags, 0, 0, 0, 0, 0, 0, 0, 0))
            landed = (mavlink.MAV_LANDED_STATE_ON_GROUND if not self.airborne else
                      mavlink.MAV_LANDED_STATE_LANDING if self._landing() else mavlink.MAV_LANDED_STATE_IN_AIR)
            out.append(mav.extended_sys_state_encode(0, landed))
        return out
