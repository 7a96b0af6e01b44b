"""What an agent senses of the other agents at one tick, as matrices (one row per agent)."""

from __future__ import annotations

from dataclasses import dataclass, field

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
    margin : ndarray, shape (K,)
        How far from ``x`` each can be (m, >= 0): 0 for a measured position, more for one that is
        reckoned (a vehicle that stopped reporting). The pair barrier keeps D + margin from ``x``.
        Zeros when not given.
    """

    ids: np.ndarray
    x: np.ndarray
    v: np.ndarray
    margin: np.ndarray = field(default=None)  # type: ignore[assignment]  # zeros, set after init

    def __post_init__(self) -> None:
        if self.margin is None:
            object.__setattr__(self, "margin", np.zeros(len(self.ids)))

    @classmethod
    def nobody(cls, n: int) -> SensedAgents:
        """No agent sensed, for states of length ``n``."""
        return cls(np.zeros(0, dtype=int), np.zeros((0, n)), np.zeros((0, n)))

    def __len__(self) -> int:
        return int(self.ids.size)

    def without(self, agent_id: int) -> SensedAgents:
        """The same agents but ``agent_id`` (an agent does not sense itself)."""
        keep = self.ids != agent_id
        return SensedAgents(self.ids[keep], self.x[keep], self.v[keep], self.margin[keep])
