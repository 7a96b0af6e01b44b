"""Obstacle specifications of a scenario turned into barrier functions."""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from swarm.control.barriers import Barrier, Circle, Ellipse, HalfPlane


def build_barrier(spec: Any) -> Barrier:
    """One barrier from an obstacle table (``shape`` = circle | halfplane | ellipse)."""
    if spec.shape == "circle":
        return Circle(np.asarray(spec.center, dtype=float), float(spec.radius), spec.form)
    if spec.shape == "halfplane":
        return HalfPlane(np.asarray(spec.normal, dtype=float), float(spec.offset))
    n = len(spec.center)
    rot = np.eye(n)
    if n == 2:
        a = np.deg2rad(spec.angle_deg)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return Ellipse(np.asarray(spec.center, dtype=float), np.asarray(spec.semi_axes, dtype=float), rot)


def build_barriers(specs: Iterable[Any]) -> tuple[Barrier, ...]:
    """Barriers for every obstacle, in order, without any tube margin."""
    return tuple(build_barrier(s) for s in specs)
