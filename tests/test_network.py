"""Simulated neighbour links: delay, seeded loss, scheduled link faults and the age limit."""

import math

import numpy as np

from swarm.control.agent_controller import NeighbourData
from swarm.graph import Graph
from swarm.link_faults import LinkFault, LinkFaults, unit_draw
from swarm.sim.network import NeighbourNetwork

LINE = Graph.from_edges([1, 2, 3], [[1, 2], [2, 3]])


def data(v: float) -> NeighbourData:
    return NeighbourData(np.array([v, 0.0]), np.array([v, 0.0]))


def test_one_period_delay_and_no_wildcard():
    net = NeighbourNetwork(LINE, 1, 0.02, 0.0, 0, None, LinkFaults())
    net.publish(0, 0.0, 1, data(1.0))
    assert net.view(0.0, 2) == {}  # not in the tick it was produced
    assert net.view(0.02, 2)[1].x[0] == 1.0
    assert net.view(0.02, 3) == {}  # 3 is not a neighbour of 1


def test_delay_longer_than_a_period():
    net = NeighbourNetwork(LINE, 1, 0.05, 0.0, 0, None, LinkFaults())
    net.publish(0, 0.0, 2, data(2.0))
    assert net.view(0.04, 1) == {}
    assert 2 in net.view(0.05, 1)


def test_loss_is_seeded_and_close_to_its_probability():
    def lost(seed):
        net = NeighbourNetwork(LINE, 1, 0.01, 0.2, seed, None, LinkFaults())
        for k in range(2000):
            net.publish(k, k * 0.01, 2, data(0.0))
        return net.counters.lost, net.counters.sent

    assert lost(3) == lost(3)
    count, sent = lost(3)
    assert sent == 4000 and 0.17 < count / sent < 0.23


def test_link_drop_and_age_limit():
    drops = LinkFaults((LinkFault(frozenset((1, 2)), 0.1, 0.3, fraction=1.0),))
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
    net = NeighbourNetwork(LINE, 4, 0.01, 0.0, 0, None, LinkFaults((LinkFault(frozenset((2, 3)), 0.0, math.inf, fraction=1.0),)))
    for k in range(8):
        net.publish(k, k * 0.01, 2, data(k))
    assert net.counters.sent == 4 and net.counters.blocked == 2


def test_unit_draw_is_fixed_and_uniform():
    draws = np.array([unit_draw(2, 3, k) for k in range(10_000)])
    assert unit_draw(2, 3, 17) == draws[17] and unit_draw(3, 2, 17) != draws[17]  # each direction its own
    assert ((0.0 <= draws) & (draws < 1.0)).all()
    for p in (0.1, 0.2, 0.5, 0.9):  # the share below p is p, to within sampling error (sd 0.005 at p = 0.5)
        assert abs((draws < p).mean() - p) < 0.01
    assert np.histogram(draws, bins=10, range=(0, 1))[0].min() > 900  # no empty stretch


def test_link_loss_takes_its_fraction_in_its_window_only():
    faults = LinkFaults((LinkFault(frozenset((1, 2)), 1.0, 3.0, fraction=0.2),))
    net = NeighbourNetwork(LINE, 1, 0.01, 0.0, 0, None, faults)
    for k in range(400):
        net.publish(k, k * 0.01, 1, data(0.0))
    # 200 messages to agent 2 in [1, 3) s, a fifth of them lost; none outside, none of edge 2-3
    expected = sum(unit_draw(1, 2, k) < 0.2 for k in range(100, 300))
    assert net.counters.blocked == expected and 25 < expected < 55
    assert faults.lost(1, 2, 150, 1.5) == (unit_draw(1, 2, 150) < 0.2)
    assert not any(faults.lost(1, 2, k, k * 0.01) for k in range(100))


def test_link_delay_delivers_later_then_newest_first():
    delay = LinkFaults((LinkFault(frozenset((1, 2)), 0.1, 0.2, delay=0.05),))
    net = NeighbourNetwork(LINE, 1, 0.01, 0.0, 0, None, delay)
    seen = []
    for k in range(30):
        t = k * 0.01
        net.publish(k, t, 1, data(t))
        seen.append(net.view(t + 0.01, 2)[1].x[0])
    # before the window: the previous tick's message; in it the newest usable is 0.09 until the
    # delayed ones arrive (0.1 + 0.01 + 0.05 = 0.16), then 0.05 s old; after it, one period again
    assert np.allclose(seen[:10], np.arange(10) * 0.01)
    assert np.allclose(seen[10:15], 0.09)
    assert np.allclose(seen[15:20], np.arange(15, 20) * 0.01 - 0.05)
    assert np.allclose(seen[20:], np.arange(20, 30) * 0.01)  # undelayed ones overtake the last delayed
    assert delay.delay(2, 1, 0.15) == 0.05 and delay.delay(2, 1, 0.2) == 0.0 and delay.kept_ticks(0.01) == 7
