"""PX4: OFFBOARD (main mode 6) takes velocity setpoints; landing is AUTO.LAND (main 4, sub 6)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gateway.autopilots.base import Autopilot

MAIN_AUTO, MAIN_OFFBOARD, SUB_AUTO_LAND = 4, 6, 6


def main_mode(custom_mode: int) -> int:
    """PX4's main mode: bits 16-23 of a HEARTBEAT's custom_mode."""
    return (custom_mode >> 16) & 0xFF


def sub_mode(custom_mode: int) -> int:
    """PX4's sub mode: bits 24-31 of a HEARTBEAT's custom_mode."""
    return (custom_mode >> 24) & 0xFF


class PX4(Autopilot):
    """PX4 in OFFBOARD.

    Readiness is ESTIMATOR_STATUS's flags (PX4 sets its constant-position bit beside a valid GPS
    solution, so that bit is not read). OFFBOARD is accepted only while setpoints stream (above
    2 Hz, here for a second before the request) and is left COM_OF_LOSS_T (1 s) after they stop, so
    the gateway streams from the mode request to the landing. It climbs on the streamed setpoints
    (the gateway's altitude hold), and lands with MAV_CMD_NAV_LAND. Losing the ground station's
    HEARTBEAT for COM_DL_LOSS_T (10 s) triggers NAV_DLL_ACT, which is off by default.

    A velocity-only setpoint is flown on PX4's velocity estimate alone, which in SIH strays from its
    position estimate by up to 0.5 m/s for seconds at a time; with ``vehicles.anchor_setpoints`` the
    setpoints carry a position target integrated from the velocities (:mod:`gateway.position_anchor`), which PX4 flies
    with the velocity as feed-forward (MPC_XY_P = 0.95/s on the position error), and whose integral
    (0.5/s, up to 1 m) takes up the part of that error that lasts, up to 0.95 m/s. The 1 m leash
    bounds the catch-up.
    """

    name = "px4"
    guided_mode = "OFFBOARD"
    setpoint_timeout_param = "COM_OF_LOSS_T"
    setpoint_timeout_s = 1.0  # the firmware's default
    streams_before_mode = True
    stream_lead_s = 1.0
    estimator_message = "ESTIMATOR_STATUS"
    anchor_leash = 1.0
    anchor_integral = 0.5
    anchor_integral_limit = 1.0

    def message_rates(self, position_hz: float) -> dict[int, float]:
        return {**super().message_rates(position_hz), mavlink.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 2.0}

    def guided_command(self) -> tuple[int, tuple[float, ...]]:
        return mavlink.MAV_CMD_DO_SET_MODE, (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAIN_OFFBOARD, 0)

    def is_guided(self, custom_mode: int) -> bool:
        return main_mode(custom_mode) == MAIN_OFFBOARD

    def takeoff_command(self, altitude: float) -> tuple[int, tuple[float, ...]] | None:
        return None

    def land_command(self) -> tuple[int, tuple[float, ...]]:
        return mavlink.MAV_CMD_NAV_LAND, (0, 0, 0, math.nan, math.nan, math.nan, math.nan)

    def is_landing(self, custom_mode: int) -> bool:
        return main_mode(custom_mode) == MAIN_AUTO and sub_mode(custom_mode) == SUB_AUTO_LAND
