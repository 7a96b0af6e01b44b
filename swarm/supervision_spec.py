"""The scenario's ``[supervision]`` table: what ``swarm run`` does when one of its processes dies.

An agent that dies in a wall-clock run is restarted (``agents = "restart"``, the default) after
``restart_backoff`` seconds, doubled for each further restart of the same agent, up to
``max_restarts`` times; it rejoins the flight in progress (it queries its neighbours' latest states
and starts its reference model at its vehicle). ``agents = "stop"`` ends the run instead, as does the
death of any other process (router, plant or SITL, gateway) and of any process in lockstep, where
every tick waits for every agent. Every exit and restart goes into the recording and the run's
``metrics.json`` (``run``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from swarm.strict_model import StrictModel


class SupervisionSpec(StrictModel):
    agents: Literal["restart", "stop"] = "restart"
    restart_backoff: float = Field(0.5, gt=0.0, le=60.0)  # s before the first restart; doubled per further one
    max_restarts: int = Field(5, ge=0)  # restarts of one agent before its death ends the run
