"""What differs between autopilots: mode numbers, readiness, takeoff, landing, setpoint timeouts.

One :class:`~gateway.autopilots.base.Autopilot` subclass per firmware; :func:`autopilot_named`
picks one by its scenario name (``vehicles.autopilot``).
"""

from gateway.autopilots.base import Autopilot
from gateway.autopilots.registry import autopilot_named

__all__ = ["Autopilot", "autopilot_named"]
