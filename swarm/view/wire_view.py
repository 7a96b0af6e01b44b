"""The view channels of a networked flight, from its wire messages as they arrive."""

from __future__ import annotations

import math

from swarm.assembly import Assembly
from swarm.view.channels import SCENE_SCHEMA, SERIES_SCHEMA, WORLD_TOPIC, SCENE_TOPIC, ChannelSchema
from swarm.view.scene import SceneBuilder
from swarm.view.tick_frames import FrameAssembler
from swarm.wire import Rejected, agent_of_key, decode_state, decode_stats

MAX_VIEW_RATE = 100.0  # Hz: a viewer needs no more, and a 1 kHz view would cost the recorder a core
ViewMessage = tuple[str, ChannelSchema, bytes, float]  # topic, schema, encoded message, flight time (s)


def schema_of(topic: str) -> ChannelSchema:
    """The schema of a view topic."""
    return SCENE_SCHEMA if topic in (WORLD_TOPIC, SCENE_TOPIC) else SERIES_SCHEMA


def view_stride(control_rate: float) -> int:
    """Every how many ticks the view shows one: every tick up to :data:`MAX_VIEW_RATE`, above it as
    many as keep the view within that rate."""
    return max(1, math.ceil(control_rate / MAX_VIEW_RATE - 1e-9))


class WireView:
    """Turns a swarm's state and stats messages into view messages (one frame per tick, or per
    :func:`view_stride` ticks above :data:`MAX_VIEW_RATE`; :mod:`swarm.view.tick_frames`). A message
    it cannot read is left out (the recording keeps it)."""

    def __init__(self, asm: Assembly):
        s = asm.scenario
        self.stride = view_stride(1.0 / s.control_period)
        self.n, self.m, self.q = s.n, s.m, asm.parameter_columns
        self.ids = set(asm.ids)
        self.frames = FrameAssembler(asm.ids, s.n, s.m, asm.x0)
        self.builder = SceneBuilder(asm)

    def feed(self, key: str, payload: bytes) -> list[ViewMessage]:
        """The view messages that the wire message ``payload`` on ``key`` completes."""
        if (sender := agent_of_key(key, "state")) in self.ids:
            try:
                msg = decode_state(payload, sender, self.n, self.m, self.q)
            except Rejected:
                return []
            if msg.k % self.stride:
                return []
            return [(topic, schema_of(topic), data, frame.t) for frame in self.frames.add_state(msg)
                    for topic, data in self.builder.messages(frame)]
        if (sender := agent_of_key(key, "stats")) in self.ids:
            try:
                missed = decode_stats(payload, sender).counters.get("missed_ticks")
            except Rejected:
                return []
            if type(missed) is int:
                self.frames.add_missed(sender, missed)
        return []
