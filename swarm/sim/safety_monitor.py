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
        self._first, self._second = np.triu_indices(agents, 1)  # every pair once

    def observe(self, path: np.ndarray) -> np.ndarray:
        """Update with the positions of several steps, path (S, N, n) (m); returns h (N, L) at the last.

        One call per control period covers all its integration steps at once.
        """
        h = self.barriers.value(path)
        np.minimum(self.min_h, h.min(axis=0), out=self.min_h)
        if self._first.size:
            squared = None  # (S, pairs): summed one axis at a time, the fastest form for n <= 3
            for axis in np.moveaxis(path, -1, 0):
                gap = axis[:, self._first] - axis[:, self._second]
                squared = gap * gap if squared is None else squared + gap * gap
            self.min_distance = min(self.min_distance, math.sqrt(float(squared.min())))
        return h[-1]
