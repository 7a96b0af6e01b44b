"""Simulated neighbour links: delay, seeded loss, scheduled drops and the age limit."""

import math

import numpy as np

from swarm.control.agent_controller import NeighbourData
from swarm.graph import Graph
from swarm.sim.network import LinkDrop, LinkSchedule, NeighbourNetwork

LINE = Graph.from_edges([1, 2, 3], [[1, 2], [2, 3]])


def data(v: float) -> NeighbourData:
    return NeighbourData(np.array([v, 0.0]), np.array([v, 0.0]))


def test_one_period_delay_and_no_wildcard():
    net = NeighbourNetwork(LINE, 1, 0.02, 0.0, 0, None, LinkSchedule())
    net.publish(0, 0.0, 1, data(1.0))
    assert net.view(0.0, 2) == {}  # not in the tick it was produced
    assert net.view(0.02, 2)[1].x[0] == 1.0
    assert net.view(0.02, 3) == {}  # 3 is not a neighbour of 1


def test_delay_longer_than_a_period():
    net = NeighbourNetwork(LINE, 1, 0.05, 0.0, 0, None, LinkSchedule())
    net.publish(0, 0.0, 2, data(2.0))
    assert net.view(0.04, 1) == {}
    assert 2 in net.view(0.05, 1)


def test_loss_is_seeded_and_close_to_its_probability():
    def lost(seed):
        net = NeighbourNetwork(LINE, 1, 0.01, 0.2, seed, None, LinkSchedule())
        for k in range(2000):
            net.publish(k, k * 0.01, 2, data(0.0))
        return net.counters.lost, net.counters.sent

    assert lost(3) == lost(3)
    count, sent = lost(3)
    assert sent == 4000 and 0.17 < count / sent < 0.23


def test_link_drop_and_age_limit():
    drops = LinkSchedule((LinkDrop(frozenset((1, 2)), 0.1, 0.3),))
    net = NeighbourNetwork(LINE, 1, 0.01, 0.0, 0, 0.05, drops)
    for k in range(50):
        t = k * 0.01
        net.publish(k, t, 1, data(t))
        seen = net.view(t + 0.01, 2)
        if t + 0.01 <= 0.09 + 0.05 + 1e-9:  # newest unblocked message (t = 0.09) still young enough
            assert 1 in seen
        elif 0.16 < t + 0.01 < 0.3:
            assert 1 not in seen  # blocked, and the last message is older than the age limit
    assert net.counters.blocked == 20 and net.counters.stale_uses > 0
    assert 1 in net.view(0.5, 2)  # the link is back


def test_publish_every_kth_tick():
    net = NeighbourNetwork(LINE, 4, 0.01, 0.0, 0, None, LinkSchedule((LinkDrop(frozenset((2, 3)), 0.0, math.inf),)))
    for k in range(8):
        net.publish(k, k * 0.01, 2, data(k))
    assert net.counters.sent == 4 and net.counters.blocked == 2
