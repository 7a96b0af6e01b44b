"""Ports for a run come from below the kernel's ephemeral range, distinct and bindable."""

import socket

import pytest

from swarm.runtime.ports import ephemeral_low, free_ports


@pytest.mark.timeout(30)
@pytest.mark.parametrize("kind", [socket.SOCK_DGRAM, socket.SOCK_STREAM])
def test_ports_are_distinct_bindable_and_never_ephemeral(kind):
    ports = free_ports(kind, 64)
    assert len(set(ports)) == 64
    if ephemeral_low() >= 10000 + 4 * 64:
        assert all(p < ephemeral_low() for p in ports)
    # what binding port 0 hands out (the gateway's sockets, Zenoh's) never collides with them
    ephemeral = [socket.socket(socket.AF_INET, kind) for _ in range(64)]
    chosen = [socket.socket(socket.AF_INET, kind) for _ in ports]
    try:
        for s in ephemeral:
            s.bind(("127.0.0.1", 0))
        for s, p in zip(chosen, ports):
            s.bind(("127.0.0.1", p))
    finally:
        for s in ephemeral + chosen:
            s.close()
