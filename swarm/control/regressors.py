"""Known nonlinearity omega(x, t) of the plant x' = A x + B (Lambda u + Xi omega)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

OmegaKind = Literal["sign_trig", "constant", "none"]


@dataclass(frozen=True)
class Omega:
    """The regressor omega(x, t), shape (..., p) for x of shape (..., n).

    Kinds
    -----
    ``sign_trig``
        The paper's example: omega_k = sign(x_k) cos(f t) for even k, sign(x_k) sin(f t) for
        odd k (p = n); f is ``frequency`` in rad/s.
    ``constant``
        omega = [1] (p = 1): Xi omega is a constant input bias, e.g. a velocity offset.
    ``none``
        No nonlinearity (p = 0).
    """

    kind: OmegaKind = "sign_trig"
    frequency: float = 5.0

    def dim(self, n: int) -> int:
        """p, the length of omega for states of length n."""
        return {"sign_trig": n, "constant": 1, "none": 0}[self.kind]

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        if self.kind == "sign_trig":
            n = x.shape[-1]
            c, s = math.cos(self.frequency * t), math.sin(self.frequency * t)
            wave = np.array([c, s] * (n // 2) + [c] * (n % 2))
            return np.sign(x) * wave
        if self.kind == "constant":
            return np.ones(x.shape[:-1] + (1,))
        return np.zeros(x.shape[:-1] + (0,))
