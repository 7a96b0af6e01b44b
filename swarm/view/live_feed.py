"""The live view of a swarm seen from outside it (``swarm monitor --foxglove``): its agents' states
and counters, from Zenoh, turned into view messages on a thread of their own and served by a
:class:`~swarm.view.live.LiveView`."""

from __future__ import annotations

import queue
import threading

import zenoh

from swarm.assembly import Assembly
from swarm.view.live import LiveView
from swarm.view.wire_view import WireView


class LiveFeed:
    """Subscribes to ``swarm``'s agent states and counters and serves their view on ``viewer``."""

    def __init__(self, session: zenoh.Session, swarm: str, asm: Assembly, viewer: LiveView):
        self._view, self._viewer = WireView(asm), viewer
        self._queue: queue.Queue[tuple[str, bytes] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._run, name="live-feed", daemon=True)
        self._thread.start()
        self._subs = [session.declare_subscriber(f"swarm/{swarm}/agent/*/{kind}", self._on_sample)
                      for kind in ("state", "stats")]

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self._queue.put((str(sample.key_expr), bytes(sample.payload)))

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            for topic, schema, data, t in self._view.feed(*item):
                self._viewer.log(topic, schema, data, t)

    def close(self) -> None:
        """Stop subscribing and let the thread finish what it has."""
        for sub in self._subs:
            sub.undeclare()
        self._queue.put(None)
        self._thread.join()
