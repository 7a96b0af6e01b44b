"""Barrier functions h(p) >= 0 on an agent's state, with gradients, for groups of obstacles (and the
ball an agent is kept in).

A group holds K obstacles of one shape and evaluates them together: ``value`` maps points of
shape (..., n) to (..., K) and ``gradient`` to (..., K, n).  A :class:`BarrierField` chains
groups in scenario order; it is what the filter and the safety monitor use.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np


class BarrierGroup(Protocol):
    """K continuously differentiable h_k with safe sets {p : h_k(p) >= 0}."""

    def __len__(self) -> int: ...

    def value(self, p: np.ndarray) -> np.ndarray:
        """h(p), shape (..., K) for p of shape (..., n)."""
        ...

    def gradient(self, p: np.ndarray) -> np.ndarray:
        """dh/dp, shape (..., K, n)."""
        ...

    def inflated(self, margin: float) -> BarrierGroup:
        """The same obstacles grown by ``margin`` metres (a tube for the tracking error)."""
        ...

    def kappa1(self, p: np.ndarray, radius: float) -> np.ndarray:
        """Lipschitz constants of each h_k on the ball of ``radius`` (m) around p (n,), shape (K,)."""
        ...

    def kappa2(self, p: np.ndarray, radius: float) -> np.ndarray:
        """Lipschitz constants of each dh_k/dp on that ball, shape (K,)."""
        ...


@dataclass(frozen=True)
class Circles:
    """Ball obstacles (circles in 2-D): centres c_k (K, n) and radii r_k (K,) in metres.

    ``form="squared"`` is the paper's h = ||p - c||^2 - r^2 (m^2); ``form="distance"`` is
    h = ||p - c|| - r (m), whose gradient has unit norm, so that alpha_0 keeps one meaning
    across obstacle sizes.
    """

    centers: np.ndarray
    radii: np.ndarray
    form: Literal["squared", "distance"] = "squared"

    def __len__(self) -> int:
        return len(self.radii)

    def _offset(self, p: np.ndarray) -> np.ndarray:
        return p[..., None, :] - self.centers

    def value(self, p: np.ndarray) -> np.ndarray:
        d = self._offset(p)
        if self.form == "squared":
            return np.einsum("...ki,...ki->...k", d, d) - self.radii**2
        return np.linalg.norm(d, axis=-1) - self.radii

    def gradient(self, p: np.ndarray) -> np.ndarray:
        d = self._offset(p)
        if self.form == "squared":
            return 2.0 * d
        return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)

    def inflated(self, margin: float) -> Circles:
        return Circles(self.centers, self.radii + margin, self.form)

    def radii_at(self, levels: np.ndarray) -> np.ndarray:
        """The radii (K,) of the level sets {h_k = levels_k >= 0} (m; levels in the units of h)."""
        if self.form == "squared":
            return np.sqrt(self.radii**2 + levels)
        return self.radii + levels

    def kappa1(self, p: np.ndarray, radius: float) -> np.ndarray:
        if self.form == "distance":
            return np.ones(len(self))
        return 2.0 * (np.linalg.norm(self._offset(p), axis=-1) + radius)

    def kappa2(self, p: np.ndarray, radius: float) -> np.ndarray:
        if self.form == "squared":
            return np.full(len(self), 2.0)
        gap = np.linalg.norm(self._offset(p), axis=-1) - radius
        return np.where(gap > 0, 1.0 / np.maximum(gap, 1e-300), np.inf)


@dataclass(frozen=True)
class HalfPlanes:
    """Walls: the safe side of wall k is {p : n_k^T p >= o_k}; h = n_k^T p - o_k (m), n_k unit."""

    normals: np.ndarray
    offsets: np.ndarray

    def __post_init__(self) -> None:
        norms = np.linalg.norm(self.normals, axis=1)
        if np.any(norms == 0.0):
            raise ValueError("half-plane normals must be non-zero")
        object.__setattr__(self, "normals", np.asarray(self.normals, dtype=float) / norms[:, None])
        object.__setattr__(self, "offsets", np.asarray(self.offsets, dtype=float) / norms)

    def __len__(self) -> int:
        return len(self.offsets)

    def value(self, p: np.ndarray) -> np.ndarray:
        return p @ self.normals.T - self.offsets

    def gradient(self, p: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.normals, p.shape[:-1] + self.normals.shape).copy()

    def inflated(self, margin: float) -> HalfPlanes:
        return HalfPlanes(self.normals, self.offsets + margin)

    def kappa1(self, p: np.ndarray, radius: float) -> np.ndarray:
        return np.ones(len(self))

    def kappa2(self, p: np.ndarray, radius: float) -> np.ndarray:
        return np.zeros(len(self))


@dataclass(frozen=True)
class Ellipses:
    """Ellipsoids {p : (p - c_k)^T W_k (p - c_k) < 1} with W_k = R_k diag(1/a_k^2) R_k^T.

    h = (p - c)^T W (p - c) - 1 (dimensionless).  ``semi_axes`` a_k (K, n) in metres lie along
    the columns of ``rotations`` R_k (K, n, n).  Inflating by a margin grows every semi-axis.
    """

    centers: np.ndarray
    semi_axes: np.ndarray
    rotations: np.ndarray

    @property
    def weights(self) -> np.ndarray:
        """W_k, shape (K, n, n)."""
        inv_sq = 1.0 / np.asarray(self.semi_axes) ** 2
        return np.einsum("kij,kj,klj->kil", self.rotations, inv_sq, self.rotations)

    def __len__(self) -> int:
        return len(self.centers)

    def value(self, p: np.ndarray) -> np.ndarray:
        d = p[..., None, :] - self.centers
        return np.einsum("...ki,kij,...kj->...k", d, self.weights, d) - 1.0

    def gradient(self, p: np.ndarray) -> np.ndarray:
        d = p[..., None, :] - self.centers
        return 2.0 * np.einsum("...ki,kij->...kj", d, self.weights)

    def inflated(self, margin: float) -> Ellipses:
        return Ellipses(self.centers, np.asarray(self.semi_axes) + margin, self.rotations)

    def kappa1(self, p: np.ndarray, radius: float) -> np.ndarray:
        return self.kappa2(p, radius) * (np.linalg.norm(p - self.centers, axis=-1) + radius)

    def kappa2(self, p: np.ndarray, radius: float) -> np.ndarray:
        return 2.0 * np.max(1.0 / np.asarray(self.semi_axes) ** 2, axis=1)


@dataclass(frozen=True)
class KeepIn:
    """The inside of a ball: h = R^2 - ||p - c||^2 (m^2), safe within R (m) of the centre c (n,).

    One barrier (K = 1) that keeps an agent in, where the obstacles keep it out: the authority region
    of :mod:`swarm.control.authority`. The squared form has no kink at the centre, where agents fly.
    Inflating it by a margin shrinks R.
    """

    center: np.ndarray
    radius: float

    def __len__(self) -> int:
        return 1

    def value(self, p: np.ndarray) -> np.ndarray:
        d = p - self.center
        return (self.radius**2 - np.einsum("...i,...i->...", d, d))[..., None]

    def gradient(self, p: np.ndarray) -> np.ndarray:
        return (-2.0 * (p - self.center))[..., None, :]

    def inflated(self, margin: float) -> KeepIn:
        return KeepIn(self.center, self.radius - margin)

    def kappa1(self, p: np.ndarray, radius: float) -> np.ndarray:
        return np.array([2.0 * (float(np.linalg.norm(p - self.center)) + radius)])

    def kappa2(self, p: np.ndarray, radius: float) -> np.ndarray:
        return np.full(1, 2.0)


@dataclass(frozen=True)
class BarrierField:
    """All obstacles of a scenario, as consecutive groups in scenario order.

    Attributes
    ----------
    groups : tuple of BarrierGroup
    dim : int
        State dimension n.
    """

    groups: tuple[BarrierGroup, ...]
    dim: int
    count: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "count", sum(len(g) for g in self.groups))

    def __len__(self) -> int:
        return self.count

    def _join(self, parts: list[np.ndarray], shape: tuple[int, ...], axis: int) -> np.ndarray:
        if not parts:
            return np.zeros(shape)
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=axis)

    def value(self, p: np.ndarray) -> np.ndarray:
        """h of every obstacle, shape (..., K)."""
        return self._join([g.value(p) for g in self.groups], p.shape[:-1] + (0,), -1)

    def gradient(self, p: np.ndarray) -> np.ndarray:
        """dh/dp of every obstacle, shape (..., K, n)."""
        return self._join([g.gradient(p) for g in self.groups], p.shape[:-1] + (0, self.dim), -2)

    def inflated(self, margin: float) -> BarrierField:
        """Every obstacle grown by ``margin`` metres."""
        return BarrierField(tuple(g.inflated(margin) for g in self.groups), self.dim)

    def kappa1(self, p: np.ndarray, radius: float) -> np.ndarray:
        """Lipschitz constants of each h on the ball of ``radius`` around p, shape (K,)."""
        return self._join([g.kappa1(p, radius) for g in self.groups], (0,), 0)

    def kappa2(self, p: np.ndarray, radius: float) -> np.ndarray:
        """Lipschitz constants of each gradient on that ball, shape (K,)."""
        return self._join([g.kappa2(p, radius) for g in self.groups], (0,), 0)
