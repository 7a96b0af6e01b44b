"""Recording of a networked run: every state, command, telemetry and stats message, in order.

Format (``recording.msgpack``): a stream of msgpack arrays ``[t_wall, key, payload]`` with the
receive time in seconds since the recorder started, the Zenoh key as a string and the payload
bytes exactly as they crossed the wire (``swarm.wire`` decodes them). :func:`read_recording`
yields the entries back.

A recording is capped in size: it is written in :data:`SEGMENTS` segments of a quarter of the cap
each. When ``recording.msgpack`` is full it becomes ``recording.msgpack.<n>`` (n = 1, 2, ...), the
oldest segment beyond the cap is deleted, and a new ``recording.msgpack`` begins with every event
of the run so far (so the run's faults, exits and restarts are always there). The report of a run
that outgrew its cap covers the segments kept (the plant's ``plant.json`` covers the whole flight).
"""

from __future__ import annotations

import itertools
import queue
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Iterator

import msgpack
import zenoh

RUN_EVENT_KIND = "run/event"  # the launcher's own entries: a process that exited, was restarted, ...
RECORDED_KINDS = ("agent/*/state", "agent/*/cmd", "agent/*/stats", "vehicle/*/telemetry", "vehicle/*/status",
                  "gateway/stats", "alarm")
COUNTERS_KINDS = ("agent/*/stats", "vehicle/*/status", "gateway/stats", "alarm")  # what a run recorded without its data messages keeps
DEFAULT_CAP_BYTES = 256 * 2**20
SEGMENTS = 4


class RecordingError(ValueError):
    """A recording that cannot be read as a run of this swarm."""


class Recorder:
    """Subscribes to the swarm's keys and appends every sample to a file (writer thread).

    Attributes
    ----------
    counts : Counter
        Messages per kind ("state", "cmd", "stats", "telemetry").
    latest : dict
        Newest payload per key, for live progress.
    """

    def __init__(self, session: zenoh.Session, swarm: str, path: Path, kinds: tuple[str, ...] = RECORDED_KINDS,
                 cap_bytes: int = DEFAULT_CAP_BYTES):
        self.path, self.swarm = path, swarm
        self.start = time.monotonic()
        self.counts: Counter[str] = Counter()
        self.latest: dict[str, bytes] = {}
        self.segment_bytes = max(1, cap_bytes // SEGMENTS)
        self.segments = 0  # segments closed so far
        self._events: list[tuple[float, str, bytes]] = []  # the run's events so far, for every new segment
        self._queue: queue.Queue[tuple[float, str, bytes] | None] = queue.Queue()
        for old in segment_paths(path):
            old.unlink()
        self._file = path.open("wb")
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
        packer = msgpack.Packer(use_bin_type=True)
        written = 0
        while (item := self._queue.get()) is not None:
            if written >= self.segment_bytes:
                written = self._next_segment(packer)
            if item[1].endswith("/" + RUN_EVENT_KIND):
                self._events.append(item)
            written += self._file.write(packer.pack(list(item)))

    def _next_segment(self, packer: msgpack.Packer) -> int:
        """Close the full segment, delete the oldest beyond the cap, and begin the next with the run's
        events so far; the bytes written to it."""
        self._file.close()
        self.segments += 1
        self.path.rename(self.path.with_name(f"{self.path.name}.{self.segments}"))
        self.path.with_name(f"{self.path.name}.{self.segments - SEGMENTS + 1}").unlink(missing_ok=True)
        self._file = self.path.open("wb")
        return sum(self._file.write(packer.pack(list(event))) for event in self._events)

    def close(self) -> None:
        """Stop subscribing, flush and close the file."""
        for sub in self._subs:
            sub.undeclare()
        self._queue.put(None)
        self._writer.join()
        self._file.close()


def segment_paths(path: Path) -> list[Path]:
    """The closed segments of the recording at ``path`` that are kept, oldest first."""
    numbered = [(p.name[len(path.name) + 1:], p) for p in path.parent.glob(path.name + ".*")]
    return [p for n, p in sorted((int(n), p) for n, p in numbered if n.isdigit())]


def read_recording(path: Path) -> Iterator[tuple[float, str, bytes]]:
    """Yield ``(t_wall, key, payload)`` for every recorded message, in arrival order (over the kept
    segments, then ``path``; each segment begins with the run's events before it again).

    Raises
    ------
    RecordingError
        An entry is not ``[t_wall, key, payload]`` (s, str, bytes) or the file is not msgpack; the
        message names the entry. A tail cut short (a run killed while writing) ends the reading.
    """
    for segment in [*segment_paths(path), path]:
        yield from _read_segment(segment)


def _read_segment(path: Path) -> Iterator[tuple[float, str, bytes]]:
    with path.open("rb") as f:
        entries = msgpack.Unpacker(f, raw=False, use_list=True)
        for number in itertools.count():
            try:
                entry = next(entries)
            except StopIteration:
                return
            except ValueError as err:  # msgpack's format and depth errors are ValueErrors
                raise RecordingError(f"{path}: entry {number} is not msgpack ({type(err).__name__})") from None
            if (type(entry) is not list or len(entry) != 3 or type(entry[0]) not in (float, int) or type(entry[1]) is not str
                    or type(entry[2]) is not bytes):
                raise RecordingError(f"{path}: entry {number} is not [t_wall, key, payload]")
            yield float(entry[0]), entry[1], entry[2]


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
