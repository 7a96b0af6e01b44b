"""Recording of a networked run: every state, command, telemetry and stats message, in order, and
the view of the flight, in one MCAP file (``recording.mcap``).

- **Wire channels**: one per Zenoh key (``swarm/<s>/agent/1/state``, ...), message encoding
  ``msgpack``, each payload exactly as it crossed the wire (``swarm.wire`` decodes it), with a
  schema naming the record's fields (:func:`swarm.mcap_out.wire_schema`). The launcher's own events
  (a process that exited, was restarted, a fault, how the run ended) are on
  ``swarm/<s>/run/event``: msgpack ``[process, event, detail]``.
- **View channels** (:mod:`swarm.view.channels`): the 3-D scene and every agent's series, in
  Foxglove's schemas, one frame per control tick, when the agents' states are recorded.

Times: a message's log time is the flight clock (ns): the time a state, command, telemetry or
status message carries, and for any other message the newest flight time recorded before it. Its
publish time is when the recorder received it (ns since the recording began): the wire's arrival
order and gaps. :func:`read_recording` yields the wire messages back in arrival order. The file is
written in chunks of a second at most, so a reader of the growing file lags the run by about that.

A recording is capped in size: it is written in :data:`SEGMENTS` segments of a quarter of the cap
each, every one a complete MCAP file. When ``recording.mcap`` is full it becomes
``recording.<n>.mcap`` (n = 1, 2, ...), the oldest segment beyond the cap is deleted, and a new
``recording.mcap`` begins with every event of the run so far (so the run's faults, exits and
restarts are always there). The report of a run that outgrew its cap covers the segments kept (the
plant's ``plant.json`` covers the whole flight).
"""

from __future__ import annotations

import io
import queue
import threading
import time
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Iterator, Protocol

import msgpack
import zenoh
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from swarm.mcap_out import WIRE_ENCODING, McapOut, wire_schema
from swarm.view.channels import ChannelSchema
from swarm.view.wire_view import ViewMessage, WireView
from swarm.wire import flight_time

if TYPE_CHECKING:
    from swarm.assembly import Assembly

RUN_EVENT_KIND = "run/event"  # the launcher's own entries: a process that exited, was restarted, ...
RECORDED_KINDS = ("agent/*/state", "agent/*/cmd", "agent/*/stats", "vehicle/*/telemetry", "vehicle/*/status",
                  "gateway/stats", "alarm")
COUNTERS_KINDS = ("agent/*/stats", "vehicle/*/status", "gateway/stats", "alarm")  # what a run recorded without its data messages keeps
DEFAULT_CAP_BYTES = 256 * 2**20
SEGMENTS = 4
FLUSH_S = 1.0  # s: the longest a received message waits before it is in the file


class ViewSink(Protocol):
    """Where view messages also go (the live Foxglove server)."""

    def log(self, topic: str, schema: ChannelSchema, data: bytes, t: float) -> None: ...


class RecordingError(ValueError):
    """A recording that cannot be read as a run of this swarm."""


class Recorder:
    """Subscribes to the swarm's keys and writes every sample into an MCAP file (writer thread).

    Parameters
    ----------
    session : zenoh.Session
    swarm : str
        The swarm's name (the keys' ``<s>``).
    path : Path
        ``.../recording.mcap``.
    kinds : tuple of str
        The keys recorded, below ``swarm/<s>/``.
    cap_bytes : int
        The recording's size limit (bytes).
    asm : Assembly, optional
        The scenario flown: with it, and the agents' states recorded, the view channels too.
    live : ViewSink, optional
        Where the view messages also go as they are made.

    Attributes
    ----------
    counts : Counter
        Messages per kind ("state", "cmd", "stats", "telemetry").
    latest : dict
        Newest payload per key, for live progress.
    """

    def __init__(self, session: zenoh.Session, swarm: str, path: Path, kinds: tuple[str, ...] = RECORDED_KINDS,
                 cap_bytes: int = DEFAULT_CAP_BYTES, asm: Assembly | None = None, live: ViewSink | None = None):
        self.path, self.swarm = path, swarm
        self.start = time.monotonic()
        self.counts: Counter[str] = Counter()
        self.latest: dict[str, bytes] = {}
        self.segment_bytes = max(1, cap_bytes // SEGMENTS)
        self.segments = 0  # segments closed so far
        self._view = WireView(asm) if asm is not None and "agent/*/state" in kinds else None
        self._live = live
        self._flight = 0.0  # the newest flight time recorded (s)
        self._events: list[tuple[float, str, bytes]] = []  # the run's events so far, for every new segment
        self._queue: queue.Queue[tuple[float, str, bytes] | None] = queue.Queue()
        for old in segment_paths(path):
            old.unlink()
        self._file = path.open("wb")
        self._out = McapOut(self._file)
        self._writer = threading.Thread(target=self._write, name="recorder-writer", daemon=True)
        self._writer.start()
        self._subs = [session.declare_subscriber(f"swarm/{swarm}/{kind}", self._on_sample) for kind in kinds]

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        payload = bytes(sample.payload)
        self.latest[key] = payload
        self.counts[key.rsplit("/", 1)[-1]] += 1
        self._queue.put((time.monotonic() - self.start, key, payload))

    def note(self, process: str, event: str, detail: str = "") -> None:
        """Record an event of the run itself (``swarm/<s>/run/event``, payload msgpack
        ``[process, event, detail]``): it is in the recording, not on the wire."""
        payload = msgpack.packb([process, event, detail], use_bin_type=True)
        self._queue.put((time.monotonic() - self.start, f"swarm/{self.swarm}/{RUN_EVENT_KIND}", payload))

    def _write(self) -> None:
        flushed = time.monotonic()
        while True:
            try:
                item = self._queue.get(timeout=FLUSH_S)
            except queue.Empty:
                item = ()
            if item is None:
                return
            if item:
                if self._out.size() >= self.segment_bytes:
                    self._next_segment()
                if item[1].endswith("/" + RUN_EVENT_KIND):
                    self._events.append(item)
                self._record(*item)
            if time.monotonic() - flushed >= FLUSH_S:
                self._out.flush()
                flushed = time.monotonic()

    def _record(self, t_wall: float, key: str, payload: bytes) -> None:
        """One wire message, and the view messages it completes."""
        t = flight_time(payload)
        if t is not None:
            self._flight = max(self._flight, t)
        wall_ns = int(t_wall * 1e9)
        self._out.log(key, wire_schema(_kind(key)), payload, int((self._flight if t is None else t) * 1e9), wall_ns)
        if self._view is not None:
            for message in self._view.feed(key, payload):
                self._log_view(message, wall_ns)

    def _log_view(self, message: ViewMessage, wall_ns: int) -> None:
        topic, schema, data, t = message
        self._out.log(topic, schema, data, int(t * 1e9), wall_ns)
        if self._live is not None:
            self._live.log(topic, schema, data, t)

    def _next_segment(self) -> None:
        """Close the full segment, delete the oldest beyond the cap, and begin the next with the run's
        events so far."""
        self._out.finish()
        self._file.close()
        self.segments += 1
        self.path.rename(numbered_segment(self.path, self.segments))
        numbered_segment(self.path, self.segments - SEGMENTS + 1).unlink(missing_ok=True)
        self._file = self.path.open("wb")
        self._out = McapOut(self._file)
        for event in self._events:
            self._record(*event)

    def close(self) -> None:
        """Stop subscribing, write the file's summary and close it."""
        for sub in self._subs:
            sub.undeclare()
        self._queue.put(None)
        self._writer.join()
        self._out.finish()
        self._file.close()


def _kind(key: str) -> str:
    """The record kind of a wire key (``state``, ``stats``, ``alarm``, ``run_event``, ...)."""
    return "run_event" if key.endswith("/" + RUN_EVENT_KIND) else key.rsplit("/", 1)[-1]


def numbered_segment(path: Path, n: int) -> Path:
    """The closed segment ``n`` of the recording at ``path`` (``recording.<n>.mcap``)."""
    return path.with_name(f"{path.stem}.{n}{path.suffix}")


def segment_paths(path: Path) -> list[Path]:
    """The closed segments of the recording at ``path`` that are kept, oldest first."""
    numbered = [(p.name[len(path.stem) + 1:-len(path.suffix) or None], p) for p in path.parent.glob(f"{path.stem}.*{path.suffix}")]
    return [p for n, p in sorted((int(n), p) for n, p in numbered if n.isdigit())]


def read_recording(path: Path) -> Iterator[tuple[float, str, bytes]]:
    """Yield ``(t_wall, key, payload)`` for every recorded wire message, in arrival order (over the
    kept segments, then ``path``; each segment begins with the run's events before it again). t_wall
    is the time of receipt (s since the recording began).

    Raises
    ------
    RecordingError
        The file is not an MCAP file or a record in it cannot be read; the message names the file and
        the offset. A tail cut short (a file still being written, a run killed while writing) ends
        the reading.
    """
    for segment in [*segment_paths(path), path]:
        yield from _read_segment(segment)


def _read_segment(path: Path) -> Iterator[tuple[float, str, bytes]]:
    for channel, _, message in read_messages(path):
        if channel.message_encoding == WIRE_ENCODING:
            yield message.publish_time / 1e9, channel.topic, message.data


def read_messages(path: Path) -> Iterator[tuple[Channel, Schema | None, Message]]:
    """Every message of one MCAP file in file order, with its channel and schema; the file may still
    be being written (what is there so far is read) or cut short.

    Raises
    ------
    RecordingError
        The file is not MCAP, or a record before its end cannot be read (the message says where).
    """
    data = path.read_bytes()  # what is written so far: a read error at its end is a tail cut short
    stream = io.BytesIO(data)
    records = StreamReader(stream, record_size_limit=len(data)).records
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except Exception as err:  # the reader's errors are of every kind (struct, zstd, MCAP, ...) and say where
            if stream.tell() >= len(data):
                return
            raise RecordingError(f"{path}: not an MCAP recording ({type(err).__name__} at byte {stream.tell()})") from None
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message) and record.channel_id in channels:
            channel = channels[record.channel_id]
            yield channel, schemas.get(channel.schema_id), record


def run_events(path: Path) -> list[list]:
    """``[t, process, event, detail]`` of every event the launcher recorded (:meth:`Recorder.note`),
    t in s since the recording started, each once; an entry that is not such an event is left out."""
    out, seen = [], set()
    for t, key, payload in read_recording(path):
        if key.endswith("/" + RUN_EVENT_KIND) and (t, payload) not in seen:
            seen.add((t, payload))
            try:
                entry = msgpack.unpackb(payload, raw=False)
            except ValueError:  # msgpack's errors
                continue
            if isinstance(entry, list) and len(entry) == 3 and all(isinstance(v, str) for v in entry):
                out.append([round(t, 3), *entry])
    return out
