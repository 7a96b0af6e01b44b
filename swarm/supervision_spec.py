"""The scenario's ``[supervision]`` table: what ``swarm run`` does when one of its processes dies.

Per role - ``agents``, ``gateway``, ``router`` - a process that dies in a wall-clock run is
restarted (``"restart"``, the default) after ``restart_backoff`` seconds, doubled for each further
restart of the same process, up to ``max_restarts`` times; ``"stop"`` ends the run instead. A
restarted agent rejoins the flight in progress (it resumes from its persisted state, or queries its
neighbours' latest states and starts its reference model at its vehicle); a restarted gateway
bridges the bundled plant's vehicles again (they answer the newest sender); a restarted router
listens on the same endpoint and the sessions reconnect to it. The death of what the vehicles are
(the plant, a SITL), of a gateway that flies vehicles through their autopilots (starting again, it
would fly their take-off again) and of any process in lockstep (every tick waits for every process)
ends the run. Every exit and restart goes into the recording and the run's ``metrics.json`` (``run``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from swarm.strict_model import StrictModel


Policy = Literal["restart", "stop"]


class SupervisionSpec(StrictModel):
    agents: Policy = "restart"
    gateway: Policy = "restart"
    router: Policy = "restart"
    restart_backoff: float = Field(0.5, gt=0.0, le=60.0)  # s before the first restart; doubled per further one
    max_restarts: int = Field(5, ge=0)  # restarts of one process before its death ends the run
