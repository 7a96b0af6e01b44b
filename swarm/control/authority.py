"""Where a speed-limited agent can still beat its plant's drift: the authority radius.

For the plant x' = A x + B (Lambda u + Xi omega) with the command limited to ||B u|| <= v_max, the
input moves the agent at up to sigma_min(B Lambda B^+) v_max whatever the direction, the known
nonlinearity pushes it by at most ||B Xi|| ||omega||_max, and the drift is at most ||A|| ||x||. The
agent can hold against the drift, in every direction, while

    ||A|| ||x|| < sigma_min(B Lambda B^+) v_max - ||B Xi|| ||omega||_max,

that is within the radius r = (sigma_min(B Lambda B^+) v_max - ||B Xi|| ||omega||_max) / ||A|| of the
origin (0 when the right-hand side is not positive). Beyond r an unstable drift (the paper's
A = 0.25 I) can carry it away at the limit: it cannot come back. The formula takes the true
parameters - the scenario's plant, per agent - so it is a design-time figure, for the simulator and
for validation; the swarm's radius is the smallest agent's.
"""

from __future__ import annotations

import math

import numpy as np

from swarm.control.regressors import Omega


def omega_bound(omega: Omega, n: int) -> float:
    """max over x and t of ||omega(x, t)|| for states of length n."""
    if omega.kind == "sign_trig":
        return math.sqrt(math.ceil(n / 2))
    return 1.0 if omega.kind == "constant" else 0.0


def authority_radius(a: np.ndarray, b: np.ndarray, lam: np.ndarray, xi: np.ndarray, omega: Omega,
                     speed: float | None) -> float | None:
    """The smallest agent's authority radius (m), or None when no drift can beat the limit (no
    speed limit, or A = 0 for every agent).

    Parameters
    ----------
    a : ndarray, shape (N, n, n)
    b : ndarray, shape (N, n, m)
    lam : ndarray, shape (N, m, m)
    xi : ndarray, shape (N, m, p)
    omega : Omega
    speed : float or None
        The limit on ||B u|| (m/s).
    """
    if speed is None:
        return None
    n = a.shape[-1]
    radii = []
    for a_i, b_i, lam_i, xi_i in zip(a, b, lam, xi):
        drift = float(np.linalg.norm(a_i, 2))
        if drift == 0.0:
            continue
        drive = float(np.linalg.svd(b_i @ lam_i @ np.linalg.pinv(b_i), compute_uv=False).min())
        push = float(np.linalg.norm(b_i @ xi_i, 2)) * omega_bound(omega, n) if xi_i.size else 0.0
        radii.append(max(0.0, drive * speed - push) / drift)
    return min(radii) if radii else None
