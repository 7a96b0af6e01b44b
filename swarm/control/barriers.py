"""Barrier functions h(p) >= 0 on an agent's state, each with its gradient.

Every barrier works on points of any dimension n and on batches: ``value`` takes an array of
shape (..., n) and returns shape (...); ``gradient`` returns shape (..., n).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np


class Barrier(Protocol):
    """A continuously differentiable h with the safe set {p : h(p) >= 0}."""

    def value(self, p: np.ndarray) -> np.ndarray:
        """h(p), shape (...) for p of shape (..., n)."""
        ...

    def gradient(self, p: np.ndarray) -> np.ndarray:
        """dh/dp, shape (..., n)."""
        ...

    def inflated(self, margin: float) -> Barrier:
        """The same obstacle grown by ``margin`` metres (a tube for the tracking error)."""
        ...

    def kappa1(self, p: np.ndarray, radius: float) -> float:
        """A Lipschitz constant of h on the ball of ``radius`` (m) around p."""
        ...

    def kappa2(self, p: np.ndarray, radius: float) -> float:
        """A Lipschitz constant of dh/dp on the ball of ``radius`` (m) around p."""
        ...


@dataclass(frozen=True)
class Circle:
    """Ball obstacle (circle in 2-D): centre c (m), radius r (m).

    ``form="squared"`` is the paper's h = ||p - c||^2 - r^2 (m^2); ``form="distance"`` is
    h = ||p - c|| - r (m), whose gradient has unit norm, which keeps alpha_0 in 1/s meaningful
    across obstacle sizes.
    """

    center: np.ndarray
    radius: float
    form: Literal["squared", "distance"] = "squared"

    def kappa2(self, p: np.ndarray, radius: float) -> float:
        if self.form == "squared":
            return 2.0
        gap = float(np.linalg.norm(p - self.center)) - radius
        return 1.0 / gap if gap > 0 else float("inf")

    def value(self, p: np.ndarray) -> np.ndarray:
        d = p - self.center
        if self.form == "squared":
            return np.einsum("...i,...i->...", d, d) - self.radius**2
        return np.linalg.norm(d, axis=-1) - self.radius

    def gradient(self, p: np.ndarray) -> np.ndarray:
        d = p - self.center
        if self.form == "squared":
            return 2.0 * d
        norm = np.linalg.norm(d, axis=-1, keepdims=True)
        return d / np.maximum(norm, 1e-12)

    def inflated(self, margin: float) -> Circle:
        return Circle(self.center, self.radius + margin, self.form)

    def kappa1(self, p: np.ndarray, radius: float) -> float:
        if self.form == "distance":
            return 1.0
        return 2.0 * (float(np.linalg.norm(p - self.center)) + radius)


@dataclass(frozen=True)
class HalfPlane:
    """Wall: the safe side is {p : n^T p >= offset}; h = n^T p - offset (m), n of unit norm."""

    normal: np.ndarray
    offset: float

    def __post_init__(self) -> None:
        norm = float(np.linalg.norm(self.normal))
        if norm == 0.0:
            raise ValueError("half-plane normal must be non-zero")
        object.__setattr__(self, "normal", np.asarray(self.normal, dtype=float) / norm)
        object.__setattr__(self, "offset", float(self.offset) / norm)

    def value(self, p: np.ndarray) -> np.ndarray:
        return p @ self.normal - self.offset

    def gradient(self, p: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.normal, p.shape).copy()

    def inflated(self, margin: float) -> HalfPlane:
        return HalfPlane(self.normal, self.offset + margin)

    def kappa1(self, p: np.ndarray, radius: float) -> float:
        return 1.0

    def kappa2(self, p: np.ndarray, radius: float) -> float:
        return 0.0


@dataclass(frozen=True)
class Ellipse:
    """Ellipsoid obstacle {p : (p - c)^T W (p - c) < 1}, W = R diag(1/a^2) R^T.

    h = (p - c)^T W (p - c) - 1 (dimensionless).  ``semi_axes`` a (m) are along the columns of
    ``rotation`` R (identity for axis-aligned).  Inflating by a margin grows every semi-axis.
    """

    center: np.ndarray
    semi_axes: np.ndarray
    rotation: np.ndarray

    @property
    def weight(self) -> np.ndarray:
        return self.rotation @ np.diag(1.0 / np.asarray(self.semi_axes) ** 2) @ self.rotation.T

    def kappa2(self, p: np.ndarray, radius: float) -> float:
        return 2.0 * float(np.max(1.0 / np.asarray(self.semi_axes) ** 2))

    def value(self, p: np.ndarray) -> np.ndarray:
        d = p - self.center
        return np.einsum("...i,ij,...j->...", d, self.weight, d) - 1.0

    def gradient(self, p: np.ndarray) -> np.ndarray:
        return 2.0 * (p - self.center) @ self.weight

    def inflated(self, margin: float) -> Ellipse:
        return Ellipse(self.center, np.asarray(self.semi_axes) + margin, self.rotation)

    def kappa1(self, p: np.ndarray, radius: float) -> float:
        return self.kappa2(p, radius) * (float(np.linalg.norm(p - self.center)) + radius)


def evaluate_all(barriers: tuple[Barrier, ...], p: np.ndarray) -> np.ndarray:
    """Values of every barrier at p: shape (..., K) for p of shape (..., n)."""
    if not barriers:
        return np.zeros(p.shape[:-1] + (0,))
    return np.stack([b.value(p) for b in barriers], axis=-1)


def gradients_all(barriers: tuple[Barrier, ...], p: np.ndarray) -> np.ndarray:
    """Gradients of every barrier at one point p (n,): shape (K, n)."""
    if not barriers:
        return np.zeros((0, p.shape[-1]))
    return np.stack([b.gradient(p) for b in barriers], axis=0)
