"""Running minima of barrier values and inter-agent distances at every plant step."""

from __future__ import annotations

import math

import numpy as np

from swarm.control.barriers import BarrierField


class SafetyMonitor:
    """Tracks min_t h_l(x_i(t)) per agent and obstacle and min_t ||x_i - x_j||.

    Parameters
    ----------
    barriers : BarrierField
        Physical obstacles (no tube).
    agents : int
        N.
    """

    def __init__(self, barriers: BarrierField, agents: int):
        self.barriers = barriers
        self.min_h = np.full((agents, len(barriers)), np.inf)
        self.min_distance = np.inf
        self._pairs = np.triu_indices(agents, 1)

    def observe(self, x: np.ndarray) -> np.ndarray:
        """Update with positions x (N, n); returns h (N, L) at x."""
        h = self.barriers.value(x)
        np.minimum(self.min_h, h, out=self.min_h)
        if self._pairs[0].size:
            gap = x[self._pairs[0]] - x[self._pairs[1]]
            closest = float(np.einsum("ij,ij->i", gap, gap).min())
            self.min_distance = min(self.min_distance, math.sqrt(closest))
        return h
