"""Random feasible crowd scenarios for ``swarm bench crowds``: the paper's unstable plant, the default
law, N agents flying from a block of starts past circular obstacles into a grid formation.

The generator, for a seed, a size N and an index (each triple its own random stream):

- **Rate and network**: 20 or 50 Hz control, each with its template's gains
  (``rates/ring_20hz_lossy.toml``, ``rates/ring_50hz.toml``); half of the scenarios lose 10 % of the
  neighbour messages and deliver the rest 50 ms late, the other half have a clean network.
- **Starts**: columns of at most :data:`ROWS` agents, :data:`START_SPACING` apart, the first column
  at x = :data:`START_X`, centred on y = 0 (within 9 m of the origin for N <= 16, where the drift
  0.25 ||x|| is below the 3.5 m/s the speed limit leaves: the authority region).
- **Targets**: a grid of :data:`TARGET_SPACING` m, columns of at most ``ceil(sqrt(N))``, from
  x = :data:`TARGET_X`; an agent is given the target of the same rank in y (a formation planner's
  assignment without crossings: the crowd comes from the obstacles and the neighbours' pulls).
- **Graph**: a random spanning tree (each agent joins a random earlier one, in a random order) plus
  each other pair with probability 2 / N; always connected.
- **Obstacles**: 2-5 circles of radius 0.4-0.8 m with centres in the band between the starts and the
  targets (x in [-4, -1], |y| <= 4). A circle is kept only if every start and target is at least its
  radius + :data:`CLEARANCE` from it (the pair spacing, 0.8 m, plus the tube, 0.2 m, plus 0.5 m), and
  every gap it leaves to a kept circle is at least :data:`MIN_GAP` wide (two agents abreast with their
  pair spacing and tubes); 200 draws at most. Circles do not overlap: the concave junction of two
  overlapping circles is a trap for any reactive law (docs/crowds.md).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from swarm.scenario import Scenario, parse_scenario

RATES = Path(__file__).resolve().parents[2] / "deploy" / "scenarios" / "rates"
TEMPLATES = {20.0: RATES / "ring_20hz_lossy.toml", 50.0: RATES / "ring_50hz.toml"}
ROWS = 6
START_SPACING = 1.6  # m: twice the pair spacing
START_X = -8.0  # m
TARGET_SPACING = 2.5  # m: an agent passes between two in formation with 0.45 m to spare each side
TARGET_X = 0.0  # m
CLEARANCE = 1.5  # m: pair spacing + tube + 0.5 m, from every start and target to an obstacle's edge
MIN_GAP = 2.0  # m: narrowest open gap between two obstacles
DURATION = 30.0  # s


def crowd_scenario(seed: int, size: int, index: int) -> Scenario:
    """Scenario ``index`` of ``size`` agents for ``seed`` (see the module for how it is drawn)."""
    rng = np.random.default_rng([seed, size, index])
    rate = float(rng.choice(sorted(TEMPLATES)))
    doc = tomllib.loads(TEMPLATES[rate].read_text())
    starts = _columns(size, ROWS, START_SPACING, START_X)
    targets = _columns(size, math.ceil(math.sqrt(size)), TARGET_SPACING, TARGET_X)
    doc["name"] = f"crowds/s{seed}-n{size}-{index}"
    doc["description"] = f"generated crowd: {size} agents, {rate:g} Hz"
    doc["agents"] = [{"id": i + 1, "x0": [float(v) for v in starts[i]], "target": [float(v) for v in targets[i]]}
                     for i in range(size)]
    doc["graph"] = {"edges": _graph(rng, size)}
    doc["obstacles"] = [{"shape": "circle", "center": [float(c[0]), float(c[1])], "radius": float(r)}
                        for c, r in _obstacles(rng, np.vstack([starts, targets]))]
    network = {"age_limit": 0.5, "seed": int(rng.integers(1 << 31))}
    if rng.random() < 0.5:
        network.update(delay=0.05, drop_probability=0.1)
    doc["network"] = network
    doc["simulation"] = {**doc["simulation"], "duration": DURATION}
    return parse_scenario(doc, doc["name"])


def _columns(size: int, rows: int, spacing: float, x: float) -> np.ndarray:
    """``size`` points in columns of at most ``rows``, ``spacing`` apart, the first column at ``x``,
    each centred on y = 0, sorted by y (:func:`_by_y`); shape (N, 2) (m)."""
    points = []
    for i in range(size):
        column, row = divmod(i, rows)
        in_column = min(rows, size - column * rows)
        points.append((x + column * spacing, (row - (in_column - 1) / 2) * spacing))
    return _by_y(np.array(points))


def _by_y(points: np.ndarray) -> np.ndarray:
    """Points sorted by y, then x: the rank that pairs an agent's start with its target."""
    return points[np.lexsort((points[:, 0], points[:, 1]))]


def _graph(rng: np.random.Generator, size: int) -> list[list[int]]:
    """A random spanning tree plus each other pair with probability 2 / size; edges as [i, j], i < j."""
    order = rng.permutation(size) + 1
    edges = {tuple(sorted((int(order[k]), int(order[rng.integers(k)])))) for k in range(1, size)}
    for i in range(1, size + 1):
        for j in range(i + 1, size + 1):
            if (i, j) not in edges and rng.random() < 2.0 / size:
                edges.add((i, j))
    return [list(e) for e in sorted(edges)]


def _obstacles(rng: np.random.Generator, keep_clear: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """2-5 circles (centre (2,), radius) clear of ``keep_clear`` (K, 2), every gap between them >= MIN_GAP."""
    wanted = int(rng.integers(2, 6))
    kept: list[tuple[np.ndarray, float]] = []
    for _ in range(200):
        if len(kept) == wanted:
            break
        center = np.array([rng.uniform(-4.0, -1.0), rng.uniform(-4.0, 4.0)])
        radius = float(rng.uniform(0.4, 0.8))
        if np.linalg.norm(keep_clear - center, axis=1).min() < radius + CLEARANCE:
            continue
        gaps = [float(np.linalg.norm(center - c)) - radius - r for c, r in kept]
        if all(gap >= MIN_GAP for gap in gaps):
            kept.append((center, radius))
    return kept


def describe(scenario: Scenario) -> dict[str, Any]:
    """The drawn parameters of a generated scenario, for the benchmark's table."""
    network = scenario.network
    return {"name": scenario.name, "agents": len(scenario.agents), "rate": scenario.simulation.control_rate,
            "edges": len(scenario.graph.edges), "obstacles": len(scenario.obstacles),
            "lossy": bool(network is not None and network.drop_probability > 0)}
