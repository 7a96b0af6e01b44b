"""A first scenario to start from (``swarm init``): N agents that fly from a block into a polygon,
a ring graph, the paper's uncertain plant, and the default law with the gains of docs/tutorial.md,
every section commented. ``swarm init`` writes it only once it validates and its design holds."""

from __future__ import annotations

import math

SPACING = 2.0  # m between neighbouring starts and between neighbouring targets
START_X = -9.0  # m: the first column of the starts
ROWS = 5  # starts per column: the block stays within the paper plant's authority radius (11.9 m)
CENTRE = (3.0, 0.0)  # m: the formation's centre
MIN_AGENTS, MAX_AGENTS = 2, 16


def _vector(p: tuple[float, float]) -> str:
    return f"[{p[0]:.2f}, {p[1]:.2f}]"


def starts_and_targets(n: int) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Each agent's start (columns of up to :data:`ROWS`, :data:`SPACING` apart, from
    :data:`START_X`) and target (a regular polygon with sides of :data:`SPACING`, or two points for
    two agents), m."""
    radius = SPACING / (2 * math.sin(math.pi / n))
    out = []
    for k in range(n):
        column, row = divmod(k, ROWS)
        rows = min(ROWS, n - column * ROWS)
        start = (START_X + column * SPACING, (rows - 1) * SPACING / 2 - row * SPACING)
        angle = math.pi / 2 - 2 * math.pi * k / n
        out.append((start, (CENTRE[0] + radius * math.cos(angle), CENTRE[1] + radius * math.sin(angle))))
    return out


def scenario_text(name: str, n: int) -> str:
    """The TOML of the first scenario for ``n`` agents (:data:`MIN_AGENTS` to :data:`MAX_AGENTS`)."""
    if not MIN_AGENTS <= n <= MAX_AGENTS:
        raise ValueError(f"--agents: {MIN_AGENTS} to {MAX_AGENTS}, not {n}")
    edges = [[k + 1, (k + 1) % n + 1] for k in range(n)] if n > 2 else [[1, 2]]
    agents = "\n".join(f"[[agents]]\nid = {k + 1}\nx0 = {_vector(s)}\ntarget = {_vector(t)}\n"
                       for k, (s, t) in enumerate(starts_and_targets(n)))
    return f'''# A first scenario: {n} agents fly from a block into a polygon. Every key: docs/scenarios.md;
# choosing the gains: docs/tutorial.md. Try: swarm design {name}.toml, then swarm sim {name}.toml.
name = "{name}"
description = "{n} agents fly from a block into a polygon"

[controller]
law = "default"            # the paper's law plus a reference command to the targets (docs/real_rates.md)

[graph]
edges = {edges}   # a ring: each agent reads two neighbours

{agents}
[plant]                    # the true plant x' = A x + B (Lambda u + Xi omega), unknown to the controller
A = 0.25
B = 1.5
Lambda = 0.7
Xi = [[0.25, -0.1], [-0.1, 0.25]]
omega = {{ kind = "sign_trig", frequency = 5.0 }}

[estimate]                 # what the controller starts from: theta(0) is designed from these
A = 0.16
Lambda = 1.0
Xi = [[0.35, -0.15], [-0.15, 0.35]]

[reference]                # the graph reference model each agent tracks
A_m = -2.0
Q0 = 5.0
Q = 1.0
c = 0.1
feedback = 10.0

[adaptation]
Gamma1 = 200.0
Gamma2 = 200.0
Gamma3 = 200.0
Gamma4 = 200.0
normalise = true
bounds = {{ theta1 = [-20.0, 20.0], theta2 = [-50.0, 50.0], theta3 = [-10.0, 10.0], theta4 = [-20.0, 20.0] }}

[filter]                   # the safety filter: barrier gain, tube around obstacles, buffer
alpha0 = 15.0
tube = 0.2
upsilon = {{ mode = "schedule", before = 0.5, after = 0.05, T_hat = 5.0 }}

[interagent]               # the pair barrier between agents within sensing range
safety_radius = 0.5
margin = 0.3
sensing_radius = 4.0
alpha = 5.0

[limits]
speed = 5.0                # m/s

# An obstacle between the line and the polygon (more: one [[obstacles]] table each):
# [[obstacles]]
# shape = "circle"
# center = [-4.0, 0.0]
# radius = 0.8

[simulation]
duration = 15.0            # s
control_rate = 50.0        # Hz
'''
