"""The safety buffer upsilon(t) of the QP-GCBF constraint (eqs. upsilon_t, eta_bar, U_bar)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.control.barriers import BarrierField


@dataclass(slots=True)
class BufferInputs:
    """What the buffer may look at in one control step.

    Attributes
    ----------
    t : float
        Time since the start (s).
    x : ndarray, shape (n,)
        Plant state of the agent.
    drift : ndarray, shape (n,)
        A_m z + B u_bar of the reference model (previous filter solution), m/s.
    regressor_norm : float
        Euclidean norm of the adaptive regressor (x, xi, omega[, r]).
    """

    t: float
    x: np.ndarray
    drift: np.ndarray
    regressor_norm: float


@dataclass(frozen=True)
class ScheduleBuffer:
    """The paper's two-level buffer: ``before`` for t < T_hat, ``after`` from then on (units of h/s)."""

    before: float
    after: float
    t_hat: float

    def __call__(self, inputs: BufferInputs, barriers: BarrierField, alpha0: float) -> np.ndarray:
        level = self.before if inputs.t < self.t_hat else self.after
        return np.full(len(barriers), level)


@dataclass(frozen=True)
class EtaBarBuffer:
    """The paper's bound eta_bar (eq. eta_bar) as the buffer, per barrier.

    eta_bar(xi_e, xi_u) = alpha0 kappa1 xi_e + kappa2 xi_e ||A_m z + B u_bar||_inf
                          + |dh/dx|^T (xi_e A_bar 1_n + C_Lambda xi_u |B| 1_m)

    with (xi_e, xi_u) = (E, U_bar(t)) for t < T_hat and (eps_e, eps_u) after.  U_bar(t) is taken
    as C_theta ||phi||_2, a valid bound on ||theta_tilde phi|| whenever ||theta_tilde||_F <= C_theta
    (the paper's ||x + sum(x_j - x_i) - Delta + omega||_inf mixes vectors of different lengths).

    Attributes
    ----------
    error_bound : float
        E of Corollary 1 (m).
    eps_e, eps_u : float
        Error and input-error levels after T_hat (m, and input units).
    c_theta, c_lambda : float
        Bounds on ||theta_tilde(t0)||_F and ||Lambda||_F.
    a_bar : ndarray, shape (n, n)
        Element-wise bound on |A|.
    b_abs_ones : ndarray, shape (n,)
        |B| 1_m.
    t_hat : float
        Adaptation window (s).
    """

    error_bound: float
    eps_e: float
    eps_u: float
    c_theta: float
    c_lambda: float
    a_bar: np.ndarray
    b_abs_ones: np.ndarray
    t_hat: float

    def __call__(self, inputs: BufferInputs, barriers: BarrierField, alpha0: float) -> np.ndarray:
        early = inputs.t < self.t_hat
        xi_e = self.error_bound if early else self.eps_e
        xi_u = self.c_theta * inputs.regressor_norm if early else self.eps_u
        drift_inf = float(np.max(np.abs(inputs.drift))) if inputs.drift.size else 0.0
        plant_term = xi_e * self.a_bar.sum(axis=1) + self.c_lambda * xi_u * self.b_abs_ones
        return (alpha0 * barriers.kappa1(inputs.x, xi_e) * xi_e
                + barriers.kappa2(inputs.x, xi_e) * xi_e * drift_inf
                + np.abs(barriers.gradient(inputs.x)) @ plant_term)


def corollary1_error_bound(p_mat: np.ndarray, c_e: float, c_lambda: float, c_theta: float, gamma_max: float) -> float:
    """E of Corollary 1: sqrt((lmax(P) C_e^2 + C_Lambda C_theta^2 / gamma) / lmin(P)) (m)."""
    eig = np.linalg.eigvalsh(p_mat)
    return float(np.sqrt((eig[-1] * c_e**2 + c_lambda * c_theta**2 / gamma_max) / eig[0]))
