"""Neighbour data in the simulator: rate, delay, seeded loss, scheduled link drops and an age limit.

Agent j publishes (x_j, z_j) at the neighbour rate; each message travels to every graph neighbour
i separately, is lost with the drop probability (one seeded generator, drawn in a fixed order),
and arrives ``delay`` seconds later (default: one control period).  A scheduled link drop blocks
the edge in both directions.  At a tick, agent i uses the newest message from j that has arrived,
unless it is older than the age limit: then the link counts as dropped for that tick.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from swarm.control.agent_controller import NeighbourData
from swarm.graph import Graph

TIME_EPS = 1e-9


@dataclass(frozen=True)
class LinkDrop:
    """Edge {i, j} down for start <= t < end (s); end = inf for good."""

    edge: frozenset[int]
    start: float
    end: float


@dataclass(frozen=True)
class LinkSchedule:
    """The scheduled link drops of a scenario (shared by the simulator and the agent processes)."""

    drops: tuple[LinkDrop, ...] = ()

    def down(self, a: int, b: int, t: float) -> bool:
        """Whether a scheduled drop blocks edge {a, b} at time t (s)."""
        if not self.drops:
            return False
        edge = frozenset((a, b))
        return any(d.edge == edge and d.start <= t + TIME_EPS < d.end for d in self.drops)


@dataclass
class LinkCounters:
    """Totals over a run, all directed links together."""

    sent: int = 0
    lost: int = 0
    blocked: int = 0
    stale_uses: int = 0


class NeighbourNetwork:
    """Delayed, lossy delivery of neighbour data over the graph's edges.

    Parameters
    ----------
    graph : Graph
    publish_every : int
        Publish at every k-th control tick (neighbour rate = control rate / k).
    delay : float
        Latency from publication to availability (s), > 0.
    drop_probability : float
    seed : int
    age_limit : float or None
        Data older than this (s) is not used; None keeps the last message forever.
    schedule : LinkSchedule
    """

    def __init__(self, graph: Graph, publish_every: int, delay: float, drop_probability: float, seed: int,
                 age_limit: float | None, schedule: LinkSchedule):
        self.graph = graph
        self.publish_every = publish_every
        self.delay = delay
        self.drop_probability = drop_probability
        self.age_limit = age_limit
        self.schedule = schedule
        self._rng = np.random.default_rng(seed)
        self._queues: dict[tuple[int, int], deque[tuple[float, float, NeighbourData]]] = {
            (j, i): deque() for i in graph.agent_ids for j in graph.neighbours(i)
        }
        self._latest: dict[tuple[int, int], tuple[float, NeighbourData]] = {}
        self.counters = LinkCounters()

    def publish(self, tick: int, t: float, sender: int, data: NeighbourData) -> None:
        """Agent ``sender`` publishes its state of time t (called every tick, in id order)."""
        if tick % self.publish_every:
            return
        for receiver in self.graph.neighbours(sender):
            self.counters.sent += 1
            if self.schedule.down(sender, receiver, t):
                self.counters.blocked += 1
            elif self.drop_probability and self._rng.random() < self.drop_probability:
                self.counters.lost += 1
            else:
                self._queues[(sender, receiver)].append((t + self.delay, t, data))

    def view(self, t: float, receiver: int) -> dict[int, NeighbourData]:
        """Usable neighbour data for ``receiver`` at time t."""
        out: dict[int, NeighbourData] = {}
        for sender in self.graph.neighbours(receiver):
            queue = self._queues[(sender, receiver)]
            while queue and queue[0][0] <= t + TIME_EPS and queue[0][1] < t - TIME_EPS:
                arrival, stamp, data = queue.popleft()
                self._latest[(sender, receiver)] = (stamp, data)
            latest = self._latest.get((sender, receiver))
            if latest is None:
                continue
            if self.age_limit is not None and t - latest[0] > self.age_limit + TIME_EPS:
                self.counters.stale_uses += 1
                continue
            out[sender] = latest[1]
        return out
