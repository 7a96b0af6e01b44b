"""Starts, targets and obstacle transits that lie where the speed limit cannot beat the plant's drift.

Beyond the authority radius r (:mod:`swarm.control.authority`) an agent of an unstable plant is
carried off at its speed limit and never comes back. A scenario is checked before it flies: every
agent's start and target, and every obstacle's far side (its centre's distance plus its radius and
the filter's tube: an agent that goes round it may pass there; half-planes are not gone round), must
lie within r of the origin.
"""

from __future__ import annotations

import numpy as np

from swarm.assembly import Assembly, agents_in_order
from swarm.scenario import CircleSpec, EllipseSpec


def authority_warnings(asm: Assembly) -> list[str]:
    """One line per start, target or obstacle transit outside the authority radius (none within it,
    or for a plant without a radius), naming the agent or obstacle, its distance and the radius."""
    radius = asm.authority_radius
    if radius is None:
        return []
    s = asm.scenario
    out = []
    for a in agents_in_order(s):
        for what, point in (("starts", a.x0), ("has its target", a.target)):
            distance = float(np.linalg.norm(point))
            if distance > radius:
                out.append(f"agent {a.id} {what} {distance:.2f} m from the origin, outside the authority radius "
                           f"{radius:.2f} m: there the drift beats the speed limit ({s.limits.speed:g} m/s)")
    for k, obstacle in enumerate(s.obstacles):
        if isinstance(obstacle, CircleSpec):
            extent = obstacle.radius
        elif isinstance(obstacle, EllipseSpec):
            extent = max(obstacle.semi_axes)
        else:  # a half-plane is not gone round
            continue
        far = float(np.linalg.norm(obstacle.center)) + extent + s.filter.tube
        if far > radius:
            out.append(f"obstacles[{k}]: going round it may take an agent {far:.2f} m from the origin, outside "
                       f"the authority radius {radius:.2f} m")
    return out
