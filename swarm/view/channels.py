"""The decoded channels of a flight: their topics and schemas.

=========================  ====================  ==================================================
topic                      schema                what
=========================  ====================  ==================================================
``/view/world``            ``foxglove.SceneUpdate``  obstacles in their shapes with their tubes (translucent), targets;
                                                 at the first tick and once a second of flight
``/view/scene``            ``foxglove.SceneUpdate``  every tick: each vehicle (a sphere of diameter the pair
                                                 safety radius, so two spheres touch at the limit) with its
                                                 id, its reference state z, the graph's edges
``/view/agent/<id>``       ``swarm.view.AgentSeries`` (JSON)  every tick: h to the nearest obstacle, formation
                                                 error, the norm of theta, the command u, the filter's status,
                                                 missed ticks
=========================  ====================  ==================================================

Every message's log time is the flight clock (ns since the flight's tick 0). The frame of every
entity is ``world``: the scenario's coordinates, x_1 east, x_2 north, x_3 up (a 2-D scenario lies
in the plane z = 0).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import foxglove.messages as fm

WORLD_TOPIC = "/view/world"
SCENE_TOPIC = "/view/scene"
FRAME_ID = "world"
WORLD_EVERY_S = 1.0  # s of flight between two world messages (a viewer that joins or seeks has it within this)


def agent_topic(agent_id: int) -> str:
    """The topic of one agent's series."""
    return f"/view/agent/{agent_id}"


@dataclass(frozen=True)
class ChannelSchema:
    """A schema as MCAP and Foxglove's WebSocket protocol take it, with the encoding of its messages."""

    name: str
    encoding: str  # the schema's encoding ("protobuf", "jsonschema")
    data: bytes
    message_encoding: str  # how each message is encoded ("protobuf", "json")


def _protobuf(message_type: type) -> ChannelSchema:
    schema = message_type.get_schema()
    return ChannelSchema(schema.name, schema.encoding, bytes(schema.data), "protobuf")


SCENE_SCHEMA = _protobuf(fm.SceneUpdate)

SERIES_FIELDS = {
    "t": ("number", "flight time (s)"),
    "k": ("integer", "control tick"),
    "h_obstacle": ("number", "the least physical barrier value over the obstacles at x (the unit of that obstacle's h; "
                             "below zero is a collision); null without obstacles"),
    "formation_error": ("number", "||x - x*|| (m)"),
    "theta_norm": ("number", "Frobenius norm of the parameter estimates theta"),
    "u": ("array", "the plant input u (m entries)"),
    "u_norm": ("number", "||u||"),
    "filter_status": ("string", "the safety filter's outcome: off, inactive, solved, infeasible"),
    "missed_ticks": ("integer", "the agent's missed control ticks so far (from its counters)"),
}

SERIES_SCHEMA = ChannelSchema(
    "swarm.view.AgentSeries", "jsonschema",
    json.dumps({"title": "swarm.view.AgentSeries", "type": "object",
                "properties": {name: {"type": [kind, "null"] if name == "h_obstacle" else kind, "description": text}
                               | ({"items": {"type": "number"}} if kind == "array" else {})
                               for name, (kind, text) in SERIES_FIELDS.items()}}).encode(),
    "json")
