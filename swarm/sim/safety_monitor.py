"""Running minima of barrier values and inter-agent distances at every plant step."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.distance import pdist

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

    def observe(self, x: np.ndarray) -> np.ndarray:
        """Update with positions x (N, n); returns h (N, L) at x."""
        h = self.barriers.value(x)
        np.minimum(self.min_h, h, out=self.min_h)
        if len(x) > 1:
            self.min_distance = min(self.min_distance, math.sqrt(float(pdist(x, "sqeuclidean").min())))
        return h
