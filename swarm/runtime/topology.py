"""Which Zenoh mode the swarm's processes use: a full mesh of peers, or clients of the router.

Measured on a 2-core host at 50 Hz (``swarm bench net``): peers reach each other directly, one hop
and the lowest chain latency, but every peer keeps a link (and its keep-alives) to every other
one, N^2 links in all; clients keep one link each and the router fans messages out. Up to
``PEER_MESH_MAX_AGENTS`` agents the mesh is the faster; beyond it the star costs each process less
and the swarm keeps its rate.
"""

from __future__ import annotations

PEER_MESH_MAX_AGENTS = 8
MODES = ("auto", "peer", "client")


def session_mode(requested: str, agents: int) -> str:
    """``peer`` or ``client`` for a swarm of ``agents``; ``auto`` picks by :data:`PEER_MESH_MAX_AGENTS`."""
    if requested not in MODES:
        raise ValueError(f"session mode must be one of {MODES}, not {requested!r}")
    if requested != "auto":
        return requested
    return "peer" if agents <= PEER_MESH_MAX_AGENTS else "client"
