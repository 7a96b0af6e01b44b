"""Recording of a networked run: every state, command, telemetry and stats message, in order.

Format (``recording.msgpack``): a stream of msgpack arrays ``[t_wall, key, payload]`` with the
receive time in seconds since the recorder started, the Zenoh key as a string and the payload
bytes exactly as they crossed the wire (``swarm.wire`` decodes them). :func:`read_recording`
yields the entries back.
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
RECORDED_KINDS = ("agent/*/state", "agent/*/cmd", "agent/*/stats", "vehicle/*/telemetry", "vehicle/*/status")
COUNTERS_KINDS = ("agent/*/stats", "vehicle/*/status")  # what a run recorded without its data messages keeps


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

    def __init__(self, session: zenoh.Session, swarm: str, path: Path, kinds: tuple[str, ...] = RECORDED_KINDS):
        self.path, self.swarm = path, swarm
        self.start = time.monotonic()
        self.counts: Counter[str] = Counter()
        self.latest: dict[str, bytes] = {}
        self._queue: queue.Queue[tuple[float, str, bytes] | None] = queue.Queue()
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
        while (item := self._queue.get()) is not None:
            self._file.write(packer.pack(list(item)))

    def close(self) -> None:
        """Stop subscribing, flush and close the file."""
        for sub in self._subs:
            sub.undeclare()
        self._queue.put(None)
        self._writer.join()
        self._file.close()


def read_recording(path: Path) -> Iterator[tuple[float, str, bytes]]:
    """Yield ``(t_wall, key, payload)`` for every recorded message, in arrival order.

    Raises
    ------
    RecordingError
        An entry is not ``[t_wall, key, payload]`` (s, str, bytes) or the file is not msgpack; the
        message names the entry. A tail cut short (a run killed while writing) ends the reading.
    """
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
    t in s since the recording started; an entry that is not such an event is left out."""
    out = []
    for t, key, payload in read_recording(path):
        if key.endswith("/" + RUN_EVENT_KIND):
            try:
                entry = msgpack.unpackb(payload, raw=False)
            except ValueError:  # msgpack's errors
                continue
            if isinstance(entry, list) and len(entry) == 3 and all(isinstance(v, str) for v in entry):
                out.append([round(t, 3), *entry])
    return out
