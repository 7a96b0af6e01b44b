"""What an agent senses of the other agents at one tick, as matrices (one row per agent)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class SensedAgents:
    """Other agents' ids, positions and velocities at one tick.

    Attributes
    ----------
    ids : ndarray of int, shape (K,)
    x : ndarray, shape (K, n)
        Positions (m).
    v : ndarray, shape (K, n)
        Velocities (m/s).
    """

    ids: np.ndarray
    x: np.ndarray
    v: np.ndarray

    @classmethod
    def nobody(cls, n: int) -> SensedAgents:
        """No agent sensed, for states of length ``n``."""
        return cls(np.zeros(0, dtype=int), np.zeros((0, n)), np.zeros((0, n)))

    def __len__(self) -> int:
        return int(self.ids.size)

    def without(self, agent_id: int) -> SensedAgents:
        """The same agents but ``agent_id`` (an agent does not sense itself)."""
        keep = self.ids != agent_id
        return SensedAgents(self.ids[keep], self.x[keep], self.v[keep])
