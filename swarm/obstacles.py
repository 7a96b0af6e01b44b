"""Obstacle tables of a scenario turned into a :class:`BarrierField`."""

from __future__ import annotations

from itertools import groupby
from typing import Any, Sequence

import numpy as np

from swarm.control.barriers import BarrierField, BarrierGroup, Circles, Ellipses, HalfPlanes


def _rotation(spec: Any, n: int) -> np.ndarray:
    if n != 2:
        return np.eye(n)
    a = np.deg2rad(spec.angle_deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _group(kind: tuple[str, str], specs: list[Any], n: int) -> BarrierGroup:
    shape, form = kind
    if shape == "circle":
        return Circles(np.array([s.center for s in specs], dtype=float), np.array([s.radius for s in specs], dtype=float), form)  # type: ignore[arg-type]
    if shape == "halfplane":
        return HalfPlanes(np.array([s.normal for s in specs], dtype=float), np.array([s.offset for s in specs], dtype=float))
    return Ellipses(np.array([s.center for s in specs], dtype=float), np.array([s.semi_axes for s in specs], dtype=float),
                    np.array([_rotation(s, n) for s in specs]))


def build_barriers(specs: Sequence[Any], n: int) -> BarrierField:
    """Barriers for every obstacle, in scenario order, without any tube margin.

    Parameters
    ----------
    specs : sequence of obstacle tables
        Each with ``shape`` = circle | halfplane | ellipse and its fields.
    n : int
        State dimension.
    """
    def kind(spec: Any) -> tuple[str, str]:
        return (spec.shape, getattr(spec, "form", ""))

    groups = tuple(_group(k, list(run), n) for k, run in groupby(specs, key=kind))
    return BarrierField(groups, n)
