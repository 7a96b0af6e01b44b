"""Neighbour data in the simulator: rate, delay, seeded loss, scheduled link faults and an age limit.

Agent j publishes (x_j, z_j) at the neighbour rate; each message travels to every graph neighbour
i separately, is lost with the drop probability (one seeded generator, drawn in a fixed order),
and arrives ``delay`` seconds later (default: one control period).  The scenario's link faults
(:mod:`swarm.link_faults`) lose messages of an edge or deliver them later.  At a tick, agent i uses
the newest message from j that has arrived, unless it is older than the age limit: then the link
counts as dropped for that tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.control.agent_controller import NeighbourData
from swarm.graph import Graph
from swarm.link_faults import TIME_EPS, LinkFaults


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
    faults : LinkFaults
    """

    def __init__(self, graph: Graph, publish_every: int, delay: float, drop_probability: float, seed: int,
                 age_limit: float | None, faults: LinkFaults):
        self.graph = graph
        self.publish_every = publish_every
        self.delay = delay
        self.drop_probability = drop_probability
        self.age_limit = age_limit
        self.faults = faults
        self._rng = np.random.default_rng(seed)
        self._queues: dict[tuple[int, int], list[tuple[float, float, NeighbourData]]] = {
            (j, i): [] for i in graph.agent_ids for j in graph.neighbours(i)
        }
        self._latest: dict[tuple[int, int], tuple[float, NeighbourData]] = {}
        self.counters = LinkCounters()

    def publish(self, tick: int, t: float, sender: int, data: NeighbourData) -> None:
        """Agent ``sender`` publishes its state of time t (called every tick, in id order)."""
        if tick % self.publish_every:
            return
        for receiver in self.graph.neighbours(sender):
            self.counters.sent += 1
            if self.faults.lost(sender, receiver, tick, t):
                self.counters.blocked += 1
            elif self.drop_probability and self._rng.random() < self.drop_probability:
                self.counters.lost += 1
            else:
                arrival = t + self.delay + self.faults.delay(sender, receiver, t)
                self._queues[(sender, receiver)].append((arrival, t, data))

    def view(self, t: float, receiver: int) -> dict[int, NeighbourData]:
        """Usable neighbour data for ``receiver`` at time t: of each neighbour, the newest message
        (by the time it was produced) of those that have arrived."""
        out: dict[int, NeighbourData] = {}
        for sender in self.graph.neighbours(receiver):
            queue = self._queues[(sender, receiver)]
            arrived = [m for m in queue if m[0] <= t + TIME_EPS and m[1] < t - TIME_EPS] if queue else []
            if arrived:
                queue[:] = [m for m in queue if not (m[0] <= t + TIME_EPS and m[1] < t - TIME_EPS)]
                newest = max(arrived, key=lambda m: m[1])
                held = self._latest.get((sender, receiver))
                if held is None or newest[1] > held[0]:
                    self._latest[(sender, receiver)] = (newest[1], newest[2])
            latest = self._latest.get((sender, receiver))
            if latest is None:
                continue
            if self.age_limit is not None and t - latest[0] > self.age_limit + TIME_EPS:
                self.counters.stale_uses += 1
                continue
            out[sender] = latest[1]
        return out
