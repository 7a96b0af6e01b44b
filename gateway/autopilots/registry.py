"""The autopilots by scenario name."""

from __future__ import annotations

from gateway.autopilots.ardupilot import ArduPilot
from gateway.autopilots.base import Autopilot
from gateway.autopilots.px4 import PX4

AUTOPILOTS: dict[str, type[Autopilot]] = {cls.name: cls for cls in (ArduPilot, PX4)}


def autopilot_named(name: str) -> Autopilot:
    """The autopilot of ``vehicles.autopilot`` = name (``ardupilot`` or ``px4``)."""
    try:
        return AUTOPILOTS[name]()
    except KeyError:
        raise ValueError(f"no autopilot {name!r} (known: {', '.join(sorted(AUTOPILOTS))})") from None
