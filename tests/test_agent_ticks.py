"""Which ticks an agent takes in: none older than the newest from the same source, none beyond
the limit that keeps a forged tick from freezing a lockstep run or ending a wall-clock flight."""

import numpy as np
import pytest

from swarm.control.sensed import SensedAgents
from swarm.runtime.agent import AgentNode
from swarm.scenario import load_scenario
from swarm.wire import FUTURE_TICKS, StateMsg, TelemetryMsg, encode_state, encode_telemetry

from conftest import SCENARIOS, lone_session

RING_50HZ = SCENARIOS / "rates" / "ring_50hz.toml"  # 50 Hz, 20 s: 1000 ticks; agent 3's neighbours are 2 and 4


def telemetry(k: int) -> bytes:
    return encode_telemetry(TelemetryMsg(3, k, k * 0.02, np.zeros(2), np.zeros(2), SensedAgents.nobody(2)))


def state(sender: int, k: int) -> bytes:
    return encode_state(StateMsg(sender, k, k * 0.02, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(16), 0))


def take(node: AgentNode, payload: bytes, sender: int = 3) -> str:
    """Feed one message to the node as its channel would; the reason it was rejected, or 'taken'."""
    before = dict(node.rejected)
    node._accept(node._on_telemetry if sender == 3 else node._on_state, payload, sender)
    grew = [reason for reason, count in node.rejected.items() if count > before.get(reason, 0)]
    return grew[0] if grew else "taken"


@pytest.fixture
def node_of():
    nodes = []

    def make(clock: str) -> AgentNode:
        session = lone_session()
        node = AgentNode(session, "ticks", load_scenario(RING_50HZ), 3, clock)
        nodes.append((session, node))
        return node

    yield make
    for session, node in nodes:
        node.close()
        session.close()


@pytest.mark.timeout(60)
def test_lockstep_takes_only_the_next_ticks(node_of):
    node = node_of("lockstep")
    assert take(node, telemetry(FUTURE_TICKS + 1)) == "future_tick"  # the run starts at tick 0
    assert take(node, state(2, 10**9), 2) == "future_tick"
    assert [take(node, telemetry(k)) for k in (0, 1)] == ["taken", "taken"]
    assert take(node, telemetry(1 + FUTURE_TICKS + 1)) == "future_tick"  # would make the real tick 2 "stale"
    assert take(node, telemetry(0)) == "stale"
    assert take(node, state(2, 1 + FUTURE_TICKS), 2) == "taken"


@pytest.mark.timeout(60)
def test_wallclock_takes_a_late_join_and_a_catch_up_but_not_a_tick_past_the_flight(node_of):
    node = node_of("wallclock")
    assert take(node, telemetry(node.ticks + 1)) == "future_tick"  # beyond the flight
    assert take(node, state(4, 600), 4) == "taken"  # a late joiner's query: neighbours are well into the flight
    assert take(node, telemetry(600)) == "taken"
    assert take(node, telemetry(10**9)) == "future_tick"  # would end the flight at once
    assert take(node, telemetry(599)) == "stale"
    # a gateway that fell behind forwards its newest report: ticks jump, however soon after the last one
    assert take(node, telemetry(640)) == "taken"
    assert take(node, state(4, 640 + FUTURE_TICKS + 1), 4) == "future_tick"  # states stay near the agent's own tick
    assert take(node, telemetry(node.ticks)) == "taken"  # the plant's last report
