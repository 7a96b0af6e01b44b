"""An MCAP file being written: channels registered on first use, chunks compressed with zstd."""

from __future__ import annotations

import functools
import json
from typing import BinaryIO

from mcap.writer import Writer

from swarm.view.channels import ChannelSchema
from swarm.wire import RECORD_FIELDS

PROFILE = "zenoh-swarm"
WIRE_ENCODING = "msgpack"  # the message encoding of the wire channels: the payloads as they crossed the wire
CHUNK_BYTES = 256 * 1024  # a chunk is written out once its messages reach this many bytes
MESSAGE_OVERHEAD = 31  # bytes of a message record besides its data


@functools.cache
def wire_schema(kind: str) -> ChannelSchema:
    """The schema of a wire channel of ``kind`` (:data:`swarm.wire.RECORD_FIELDS`, or ``run_event``):
    the record's fields in order, as a JSON schema of the msgpack array."""
    fields = RECORD_FIELDS.get(kind, ("process", "event", "detail"))
    doc = {"title": f"swarm.wire.{kind}", "type": "array",
           "description": "a msgpack array (swarm/wire.py); vectors: little-endian float64 values in one bin",
           "prefixItems": [{"title": name} for name in fields]}
    return ChannelSchema(f"swarm.wire.{kind}", "jsonschema", json.dumps(doc).encode(), WIRE_ENCODING)


class McapOut:
    """Writes messages into an MCAP file, registering each topic's schema and channel once.

    Parameters
    ----------
    stream : binary file
        Where the file goes (left open: the caller closes it).
    """

    def __init__(self, stream: BinaryIO):
        self.stream = stream
        self._writer = Writer(stream, chunk_size=4 * CHUNK_BYTES)  # never reached: log() writes chunks out first
        self._pending = 0  # bytes of the messages in the chunk in progress
        self._writer.start(profile=PROFILE)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}

    def log(self, topic: str, schema: ChannelSchema, data: bytes, log_ns: int, publish_ns: int) -> None:
        """One message on ``topic`` (log time ``log_ns``, publish time ``publish_ns``, ns)."""
        channel = self._channels.get(topic)
        if channel is None:
            if (schema_id := self._schemas.get(schema.name)) is None:
                schema_id = self._schemas[schema.name] = self._writer.register_schema(schema.name, schema.encoding,
                                                                                      schema.data)
            channel = self._channels[topic] = self._writer.register_channel(topic, schema.message_encoding, schema_id)
        sequence = self._sequence[channel] = self._sequence.get(channel, -1) + 1
        self._writer.add_message(channel, log_time=max(0, log_ns), data=data, publish_time=max(0, publish_ns),
                                 sequence=sequence)
        self._pending += len(data) + MESSAGE_OVERHEAD
        if self._pending >= CHUNK_BYTES:
            self.flush()

    def size(self) -> int:
        """Bytes in the file so far, counting the chunk in progress uncompressed (an upper bound)."""
        return self.stream.tell() + self._pending

    def flush(self) -> None:
        """Write the chunk in progress out, so that a reader of the growing file sees every message so far."""
        self._writer.flush()
        self._pending = 0

    def finish(self) -> None:
        """Write the summary and the footer: the file is complete and indexed."""
        self._writer.finish()
        self.stream.flush()
