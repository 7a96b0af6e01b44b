"""ArduCopter: GUIDED (custom mode 4) takes velocity setpoints; LAND is custom mode 9."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gateway.autopilots.base import ESTIMATOR_CONST_POS_MODE, Autopilot

GUIDED, LAND = 4, 9


class ArduPilot(Autopilot):
    """ArduCopter in GUIDED.

    Readiness is EKF_STATUS_REPORT's flags (and not in constant-position mode); boot has ended a second after the first HOME_POSITION (at
    the end of boot the firmware reads the RC mode switch, which overrides an earlier mode request).
    It takes off on MAV_CMD_NAV_TAKEOFF right after arming (left armed on the ground it disarms after
    about 10 s) and ignores velocity setpoints until the takeoff is done. It zeroes a velocity target
    GUID_TIMEOUT (3 s) after the last setpoint.
    """

    name = "ardupilot"
    guided_mode = "GUIDED"
    setpoint_timeout_param = "GUID_TIMEOUT"
    setpoint_timeout_s = 3.0  # the firmware's default
    boot_settle_s = 1.0
    estimator_message = "EKF_STATUS_REPORT"

    def message_rates(self, position_hz: float) -> dict[int, float]:
        return {**super().message_rates(position_hz), mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 2.0}

    @staticmethod
    def estimator_missing(flags: int | None) -> str | None:
        lacking = Autopilot.estimator_missing(flags)
        if lacking is None and flags is not None and flags & ESTIMATOR_CONST_POS_MODE:
            return "estimator in constant-position mode (no GPS position yet)"
        return lacking

    def guided_command(self) -> tuple[int, tuple[float, ...]]:
        return mavlink.MAV_CMD_DO_SET_MODE, (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)

    def is_guided(self, custom_mode: int) -> bool:
        return custom_mode == GUIDED

    def takeoff_command(self, altitude: float) -> tuple[int, tuple[float, ...]] | None:
        return mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, altitude)

    def land_command(self) -> tuple[int, tuple[float, ...]]:
        return mavlink.MAV_CMD_DO_SET_MODE, (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LAND)

    def is_landing(self, custom_mode: int) -> bool:
        return custom_mode == LAND
