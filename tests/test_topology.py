"""The Zenoh mode a swarm's processes use."""

import pytest

from swarm.runtime.topology import PEER_MESH_MAX_AGENTS, session_mode


@pytest.mark.timeout(10)
def test_auto_is_a_mesh_for_small_swarms_and_a_star_beyond():
    assert session_mode("auto", 4) == "peer"
    assert session_mode("auto", PEER_MESH_MAX_AGENTS) == "peer"
    assert session_mode("auto", PEER_MESH_MAX_AGENTS + 1) == "client"
    assert session_mode("peer", 64) == "peer" and session_mode("client", 2) == "client"
    with pytest.raises(ValueError, match="session mode"):
        session_mode("router", 4)
