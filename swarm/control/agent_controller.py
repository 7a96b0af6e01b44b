"""One agent's controller: graph reference model, adaptive law and QP-GCBF filter.

Pure computation: the caller supplies the agent's own state and the latest usable data of its
neighbours; the same object runs inside the single-process simulator and the agent process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Literal, Mapping

import numpy as np

from swarm.control.adaptive_law import AdaptiveLaw
from swarm.control.barriers import BarrierField
from swarm.control.gcbf import obstacle_rows
from swarm.control.qp_filter import FilterStatus, GcbfFilter
from swarm.control.reference_model import ReferenceModel
from swarm.control.regressors import Omega
from swarm.control.safety_buffer import BufferInputs, EtaBarBuffer, ScheduleBuffer


@dataclass(slots=True)
class NeighbourData:
    """What agent i uses of neighbour j: plant state x_j and reference state z_j, shape (n,) each (m)."""

    x: np.ndarray
    z: np.ndarray


@dataclass(frozen=True)
class ControllerSettings:
    """Everything one agent's controller needs, fixed for a run.

    Attributes
    ----------
    agent_id : int
    target : ndarray, shape (n,)
        Formation target x*_i (m).
    neighbour_targets : Mapping[int, ndarray]
        x*_j of every graph neighbour (m).
    law : {"paper", "default"}
        ``default`` adds the reference command r = x*_i and its parameter block theta_4.
    reference : ReferenceModel
    adaptive_law : AdaptiveLaw
    adaptation : bool
        Whether theta is updated (False freezes theta(0)).
    omega : Omega
        Known regressor omega(x, t).
    barriers : BarrierField
        Obstacles as the filter sees them (inflated by any tube margin).
    filter_enabled : bool
    alpha0 : float
        Class-K gain of the barrier constraint (1/s).
    buffer : ScheduleBuffer or EtaBarBuffer
        Safety buffer upsilon.
    """

    agent_id: int
    target: np.ndarray
    neighbour_targets: Mapping[int, np.ndarray]
    law: Literal["paper", "default"]
    reference: ReferenceModel
    adaptive_law: AdaptiveLaw
    adaptation: bool
    omega: Omega
    barriers: BarrierField
    filter_enabled: bool
    alpha0: float
    buffer: ScheduleBuffer | EtaBarBuffer


@dataclass(slots=True)
class ControlOutput:
    """Result of one control step.

    Attributes
    ----------
    u : ndarray, shape (m,)
        Plant input u_i to hold over the period.
    z : ndarray, shape (n,)
        Reference state at the start of the step (pairs with the measured x).
    delta : ndarray, shape (n,)
        Filtered reference input Delta^psi (m).
    h_z : ndarray, shape (K,)
        Filter barrier values at z.
    status : FilterStatus or None
        None when the filter is off.
    """

    u: np.ndarray
    z: np.ndarray
    delta: np.ndarray
    h_z: np.ndarray
    status: FilterStatus | None


class AgentController:
    """Stateful controller of agent i: holds z_i, theta_i and the PIQP workspace.

    Parameters
    ----------
    settings : ControllerSettings
    z0 : ndarray, shape (n,)
        Initial reference state (normally x_i(t0)).
    theta0 : ndarray, shape (m, q)
        Initial parameter estimate [theta_1 theta_2 theta_3 (theta_4)].
    """

    def __init__(self, settings: ControllerSettings, z0: np.ndarray, theta0: np.ndarray):
        self.settings = settings
        self.z = np.array(z0, dtype=float)
        self.theta = np.array(theta0, dtype=float)
        self.filter = GcbfFilter(self.z.size)
        n = self.z.size
        self._last_drift = np.zeros(n)
        self._last_regressor_norm = 0.0
        self._zero = np.zeros(n)
        self._target_sums: dict[frozenset[int], np.ndarray] = {}

    def step(self, t: float, x: np.ndarray, neighbours: Mapping[int, NeighbourData]) -> ControlOutput:
        """Advance one control period.

        Parameters
        ----------
        t : float
            Time of the measurement (s).
        x : ndarray, shape (n,)
            Own plant state x_i(t) (m).
        neighbours : Mapping[int, NeighbourData]
            Usable data of the graph neighbours; a neighbour missing here counts as a dropped
            link for this step (left out of every sum and of Delta*).
        """
        s = self.settings
        ref = s.reference
        z = self.z
        k = len(neighbours)
        sum_x, sum_z = self._zero, self._zero
        for data in neighbours.values():
            sum_x = sum_x + data.x
            sum_z = sum_z + data.z
        coupling_x = sum_x - k * x
        coupling_z = sum_z - k * z
        delta_star = self._nominal_delta(neighbours.keys())
        r = s.target if s.law == "default" else self._zero

        h_z = s.barriers.value(z)
        status: FilterStatus | None = None
        delta = delta_star
        if s.filter_enabled and len(s.barriers):
            drift0 = ref.drift_without_delta(z, x, r, coupling_z)
            grad_z = s.barriers.gradient(z)
            inputs = BufferInputs(t, x, self._last_drift, self._last_regressor_norm)
            upsilon = s.buffer(inputs, s.barriers, s.alpha0)
            g_mat, g_vec = obstacle_rows(h_z, grad_z, drift0, ref.b_theta, s.alpha0, upsilon)
            result = self.filter.solve(delta_star, g_mat, g_vec)
            delta, status = result.delta, result.status
            self._last_drift = drift0 - ref.b_theta @ delta

        xi = coupling_x - delta
        parts = [x, xi, s.omega(x, t)]
        if s.law == "default":
            parts.append(r)
        regressor = np.concatenate(parts)
        u = self.theta @ regressor
        self._last_regressor_norm = math.sqrt(float(regressor @ regressor))
        if s.adaptation:
            self.theta = self.theta + ref.period * s.adaptive_law.rate(x - z, regressor)
        self.z = ref.step(z, x, r, coupling_z, delta)
        return ControlOutput(u=u, z=z, delta=delta, h_z=h_z, status=status)

    def _nominal_delta(self, present: Iterable[int]) -> np.ndarray:
        """Delta*_i = sum_j (x*_j - x*_i) over the neighbours present, cached per neighbour set."""
        key = frozenset(present)
        cached = self._target_sums.get(key)
        if cached is None:
            s = self.settings
            cached = sum((s.neighbour_targets[j] - s.target for j in key), np.zeros_like(s.target))
            self._target_sums[key] = cached
        return cached
