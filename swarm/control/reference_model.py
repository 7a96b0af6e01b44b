"""Graph reference model z' = A_m z + B u_bar + B_r r + l (x - z), held over one control period."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class ReferenceModel:
    """Reference model of one agent with u_bar = Theta (sum_j (z_j - z_i) - Delta).

    Over a control period T the inputs are held and the linear part A_z = A_m - l I is
    integrated exactly: z_{k+1} = Phi z_k + Psi w_k with w = B u_bar + B_r r + l x,
    Phi = exp(A_z T), Psi = int_0^T exp(A_z s) ds.

    Attributes
    ----------
    a_m : ndarray, shape (n, n)
    b : ndarray, shape (n, m)
    theta : ndarray, shape (m, n)
        Coupling gain Theta.
    b_r : ndarray, shape (n, n)
        Reference-command matrix (zero for the paper law).
    feedback : float
        Closed-loop reference gain l (1/s); 0 is the paper's open-loop model.
    period : float
        Control period T (s).
    """

    a_m: np.ndarray
    b: np.ndarray
    theta: np.ndarray
    b_r: np.ndarray
    feedback: float
    period: float
    phi: np.ndarray = field(init=False, repr=False)
    psi: np.ndarray = field(init=False, repr=False)
    b_theta: np.ndarray = field(init=False, repr=False)
    step_map: np.ndarray = field(init=False, repr=False)
    free_map: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.a_m.shape[0]
        a_z = self.a_m - self.feedback * np.eye(n)
        aug = np.zeros((2 * n, 2 * n))
        aug[:n, :n] = a_z
        aug[:n, n:] = np.eye(n)
        ex = expm(aug * self.period)
        object.__setattr__(self, "phi", ex[:n, :n])
        object.__setattr__(self, "psi", ex[:n, n:])
        object.__setattr__(self, "b_theta", self.b @ self.theta)
        object.__setattr__(self, "step_map", self.psi @ self.b_theta)
        eye_l = self.feedback * np.eye(n)
        drift = np.hstack([a_z, self.b_theta, self.b_r, eye_l])  # z' at Delta = 0 from [z, coupling, r, x]
        held = np.hstack([self.phi, self.psi @ self.b_theta, self.psi @ self.b_r, self.psi @ eye_l])  # z_{k+1}
        object.__setattr__(self, "free_map", np.vstack([drift, held]))

    def free_motion(self, z: np.ndarray, x: np.ndarray, r: np.ndarray, coupling: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The reference model's motion at Delta = 0, from one product with ``free_map`` (shape
        (2n, 4n)) of the stacked inputs [z, coupling, r, x].

        Parameters
        ----------
        z, x, r : ndarray, shape (n,)
            Reference state, plant state and reference command (m).
        coupling : ndarray, shape (n,)
            sum_j (z_j - z_i) over the neighbours whose data is in use (m).

        Returns
        -------
        drift0 : ndarray, shape (n,)
            z' = A_m z + B Theta coupling + B_r r + l (x - z) (m/s); at Delta, z' = drift0 - B Theta Delta.
        z_free : ndarray, shape (n,)
            z after one held period, Phi z + Psi (B Theta coupling + B_r r + l x) (m); at Delta,
            z_{k+1} = z_free - step_map Delta.
        """
        both = self.free_map @ np.concatenate((z, coupling, r, x))
        n = z.size
        return both[:n], both[n:]

    def step(self, z: np.ndarray, x: np.ndarray, r: np.ndarray, coupling: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """z after one period with every input held, for reference input Delta (n,) in metres."""
        return self.free_motion(z, x, r, coupling)[1] - self.step_map @ delta
