"""The contract between the flight sequence (:mod:`gateway.vehicle`) and one autopilot firmware."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

from pymavlink.dialects.v20 import ardupilotmega as mavlink

# EKF_STATUS_REPORT and ESTIMATOR_STATUS share these bits
ESTIMATOR_ATTITUDE = 1
ESTIMATOR_VELOCITY_HORIZ = 2
ESTIMATOR_POS_HORIZ_ABS = 16
ESTIMATOR_CONST_POS_MODE = 128
ESTIMATOR_PRED_POS_HORIZ_ABS = 512


class Autopilot(ABC):
    """How one firmware is flown from a ground station over MAVLink.

    Class attributes
    ----------------
    name : str
        The scenario's name for it (``vehicles.autopilot``).
    guided_mode : str
        The mode that takes velocity setpoints (GUIDED, OFFBOARD).
    setpoint_timeout_param : str
        The parameter after which the firmware stops acting on the last setpoint (s).
    setpoint_timeout_s : float
        Its default value (s), where the vehicle did not answer with its own.
    streams_before_mode : bool
        Whether setpoints must already stream when the mode is requested (PX4's OFFBOARD).
    stream_lead_s : float
        How long they must have streamed by then (s).
    boot_settle_s : float
        How long to wait after the vehicle's first HOME_POSITION before asking for a mode (s).
    anchor_leash : float or None
        For a firmware that flies velocity setpoints on its velocity estimate alone: the leash (m) of
        the position target the gateway integrates from them (:mod:`gateway.position_anchor`); None
        where the firmware anchors them itself.
    anchor_integral : float
        The integral gain of that position target (1/s).
    anchor_integral_limit : float
        The largest its integral grows (m).
    """

    name: ClassVar[str]
    guided_mode: ClassVar[str]
    setpoint_timeout_param: ClassVar[str]
    setpoint_timeout_s: ClassVar[float]
    streams_before_mode: ClassVar[bool] = False
    stream_lead_s: ClassVar[float] = 0.0
    boot_settle_s: ClassVar[float] = 0.0
    anchor_leash: ClassVar[float | None] = None
    anchor_integral: ClassVar[float] = 0.0
    anchor_integral_limit: ClassVar[float] = 0.0
    estimator_message: ClassVar[str]

    def message_rates(self, position_hz: float) -> dict[int, float]:
        """Messages to ask for with MAV_CMD_SET_MESSAGE_INTERVAL, id -> Hz."""
        return {
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: position_hz,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
            mavlink.MAVLINK_MSG_ID_HOME_POSITION: 1.0,
            mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 1.0,
            mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
        }

    @staticmethod
    def estimator_missing(flags: int | None) -> str | None:
        """What the estimator still lacks for a position-controlled flight (its flags: attitude,
        horizontal velocity, absolute horizontal position now and predicted; not in constant-position
        mode), or None when it has everything."""
        if flags is None:
            return "no estimator status yet"
        need = {ESTIMATOR_ATTITUDE: "attitude", ESTIMATOR_VELOCITY_HORIZ: "horizontal velocity",
                ESTIMATOR_POS_HORIZ_ABS: "absolute horizontal position",
                ESTIMATOR_PRED_POS_HORIZ_ABS: "predicted absolute horizontal position"}
        lacking = [what for bit, what in need.items() if not flags & bit]
        if lacking:
            return "estimator lacks " + ", ".join(lacking)
        return None

    @abstractmethod
    def guided_command(self) -> tuple[int, tuple[float, ...]]:
        """(MAV_CMD, params) that requests the guided mode."""

    @abstractmethod
    def is_guided(self, custom_mode: int) -> bool:
        """Whether a HEARTBEAT's custom_mode is the guided mode."""

    @abstractmethod
    def takeoff_command(self, altitude: float) -> tuple[int, tuple[float, ...]] | None:
        """(MAV_CMD, params) that takes off to ``altitude`` m above home, or None when the firmware
        climbs on the streamed setpoints alone."""

    @abstractmethod
    def land_command(self) -> tuple[int, tuple[float, ...]]:
        """(MAV_CMD, params) that lands where the vehicle is."""

    @abstractmethod
    def is_landing(self, custom_mode: int) -> bool:
        """Whether a HEARTBEAT's custom_mode is the landing mode."""
