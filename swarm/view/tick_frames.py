"""Frames of a networked flight, put together from the agents' state messages as they arrive.

The frame of tick k is complete once every agent's state of k has come, and is given up waiting
for once any agent is :data:`WAIT_TICKS` ticks past k (a lost message, an agent that left): an
agent whose state of k did not come is shown where it last was. So there is one frame per tick
while the swarm flies, and none for a tick older than one already shown.
"""

from __future__ import annotations

import numpy as np

from swarm.view.frame import ViewFrame
from swarm.wire import StateMsg

WAIT_TICKS = 2


class FrameAssembler:
    """Collects state messages into :class:`ViewFrame` s.

    Parameters
    ----------
    ids : tuple of int
        The scenario's agent ids (the frames' agent axis).
    n, m : int
        State and input dimensions.
    x0 : ndarray, shape (N, n)
        Where each agent is shown before its first state (its start).
    """

    def __init__(self, ids: tuple[int, ...], n: int, m: int, x0: np.ndarray):
        self.index = {i: a for a, i in enumerate(ids)}
        big_n = len(ids)
        self._x, self._z = np.array(x0, dtype=float), np.array(x0, dtype=float)
        self._u, self._theta = np.zeros((big_n, m)), np.zeros(big_n)
        self._status, self._missed = np.full(big_n, -1), np.zeros(big_n, dtype=int)
        self._pending: dict[int, dict[int, StateMsg]] = {}
        self._shown = -1  # the newest tick shown
        self._newest = -1  # the newest tick heard of

    def add_missed(self, agent_id: int, missed: int) -> None:
        """An agent's missed-tick counter (from its stats)."""
        if agent_id in self.index:
            self._missed[self.index[agent_id]] = missed

    def add_state(self, msg: StateMsg) -> list[ViewFrame]:
        """Take one agent's state; the frames it completes, oldest first."""
        if msg.id not in self.index or msg.k <= self._shown:
            return []
        self._pending.setdefault(msg.k, {}).setdefault(msg.id, msg)
        self._newest = max(self._newest, msg.k)
        out = []
        while self._pending:
            k = min(self._pending)
            if len(self._pending[k]) < len(self.index) and self._newest < k + WAIT_TICKS:
                break
            out.append(self._frame(k, self._pending.pop(k)))
        return out

    def _frame(self, k: int, states: dict[int, StateMsg]) -> ViewFrame:
        for i, msg in states.items():
            a = self.index[i]
            self._x[a], self._z[a], self._u[a] = msg.x, msg.z, msg.u
            self._theta[a], self._status[a] = float(np.linalg.norm(msg.theta)), msg.status
        self._shown = k
        t = next(iter(states.values())).t
        return ViewFrame(k, t, self._x.copy(), self._z.copy(), self._u.copy(), self._theta.copy(), self._status.copy(),
                         self._missed.copy())
