"""Deadlock resolution on a detected stall: an agent that makes no progress towards its target over a
window drops out of the formation coupling for a while and, optionally, aims at a detour waypoint
along the constraint that holds it.

Why: a barrier filter stops an agent where its nominal motion heads into an active constraint (an
obstacle's tube, a neighbour's pair barrier, or both pushing in nearly opposite directions), and the
formation coupling then holds every graph neighbour of that agent - and theirs - short of its own
target: one blocked agent stalls the swarm. The coupling term of agent i's reference model is
sum_j [(z_j - x*_j) - (z_i - x*_i)]; with agent i held, its neighbours settle where their errors
balance its error against their own anchors.

What each agent does, from what it has (its own reference z_i, its target x*_i, its obstacles and
the agents it senses; nothing global):

1. **Detection.** e(t) = ||z_i - x*_i||. The agent is stalled at t when e(t) > ``distance`` and
   e(t - window) - e(t) < ``progress`` (a full window of history; none while a remedy is on).
   An agent held short by the coupling is stalled by this test just as the one that is blocked.
2. **Decoupling** (``decouple``). For ``hold`` seconds the agent leaves its neighbours out of its
   own coupling (as though its links were dropped: Delta*_i and the sums over none) and reports
   that it does not track (:attr:`ControlOutput.tracking` False), so that its neighbours leave it
   out of theirs: each side flies to its own target on its reference command alone (the default
   law's anchor), and the one that kept a blocker in place moves off.
3. **Detour** (``detour`` > 0, in the plane). On the stall, the agent picks the constraint nearest
   to it (obstacles and sensed agents within ``reach`` of their boundary) and aims, for ``hold``
   seconds or until it is within ``detour / 4`` of it, at the waypoint ``detour`` metres along that
   constraint's tangent, on the side that leads away from the other constraints within reach and
   towards the target (right-hand when the two sides tie), as its reference command in place of
   x*_i (and in Delta*).

When the hold ends the agent rejoins (its neighbours use it again as soon as its report says it
tracks) and the detection starts over with an empty window. The filter keeps the last word: only the
agent's nominal input, its reference command and which neighbours it couples to change, so every
barrier condition holds as without it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

TURN = np.array([[0.0, -1.0], [1.0, 0.0]])  # R(+90 deg): the tangent to the right of a heading -g
TIE = 0.1  # score difference below which the two sides of a detour tie (right-hand then)


@dataclass(frozen=True)
class StallResolution:
    """Settings of the stall-triggered resolution (see the module).

    Attributes
    ----------
    window : float
        Seconds over which the error must shrink by ``progress``.
    progress : float
        m the error must shrink by over the window for the agent not to count as stalled.
    distance : float
        m from the target beyond which a stall counts (nearer, the agent is settling).
    hold : float
        Seconds a remedy lasts.
    decouple : bool
        Drop out of the formation coupling while the remedy lasts.
    detour : float
        m along the blocking constraint's tangent to the detour waypoint; 0: no detour.
    reach : float
        m from a constraint's boundary within which it counts as blocking (detour only).
    """

    window: float = 1.5
    progress: float = 0.1
    distance: float = 0.3
    hold: float = 3.0
    decouple: bool = True
    detour: float = 0.0
    reach: float = 1.0


class StallMonitor:
    """The per-agent state of the resolution: the error history, the remedy's end and the waypoint."""

    def __init__(self, settings: StallResolution, period: float):
        self.settings = settings
        self._errors: deque[float] = deque(maxlen=max(2, int(round(settings.window / period)) + 1))
        self.until = -math.inf  # the remedy lasts while t < until
        self.waypoint: np.ndarray | None = None
        self.stalls = 0  # stalls detected so far

    def active(self, t: float) -> bool:
        return t < self.until

    def update(self, t: float, z: np.ndarray, target: np.ndarray) -> bool:
        """Record this step's error; whether a new stall is detected now (the caller starts the remedy)."""
        s = self.settings
        if self.active(t):
            if self.waypoint is not None:
                gap = z - self.waypoint
                if float(gap @ gap) <= (s.detour / 4.0) ** 2:
                    self.waypoint = None
            return False
        if self.waypoint is not None or self.until > -math.inf:  # a remedy just ended: start over
            self.waypoint = None
            self.until = -math.inf
            self._errors.clear()
        gap = z - target
        error = math.sqrt(float(gap @ gap))
        self._errors.append(error)
        if len(self._errors) < self._errors.maxlen or error <= s.distance:
            return False
        if self._errors[0] - error >= s.progress:
            return False
        self.stalls += 1
        self.until = t + s.hold
        return True


def detour_waypoint(z: np.ndarray, target: np.ndarray, values: np.ndarray, gradients: np.ndarray,
                    length: float, reach: float) -> np.ndarray | None:
    """The detour waypoint of an agent at z (n = 2): ``length`` along the tangent of the nearest
    constraint within ``reach`` (values h_c >= 0 outside, gradients g_c the outward normals), on the
    side leading away from the other constraints within reach and towards the target; None when no
    constraint is within reach."""
    norms = np.linalg.norm(gradients, axis=1)
    usable = norms > 1e-12
    if not usable.any():
        return None
    g = gradients[usable] / norms[usable, None]
    distance = np.maximum(values[usable], 0.0) / norms[usable]
    near = distance <= reach
    if not near.any():
        return None
    nearest = int(np.argmin(np.where(near, distance, np.inf)))
    right = TURN @ g[nearest]  # to the right of heading into the constraint
    others = [k for k in np.flatnonzero(near) if k != nearest]
    heading = target - z
    heading_norm = float(np.linalg.norm(heading))
    score = float(right @ heading) / heading_norm if heading_norm > 1e-12 else 0.0
    if others:
        score += float(right @ g[others].sum(axis=0))
    side = right if score > -TIE else -right
    return z + length * side
