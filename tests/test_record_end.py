"""`swarm record` ends on the agents' closing counters, not on their live ones, and waits again for
an agent that a supervisor restarted."""

from types import SimpleNamespace

import pytest

from swarm.runtime.record import closed_agents
from swarm.scenario import load_scenario
from swarm.wire import StatsMsg, encode_stats, stats_key

from conftest import SCENARIOS


@pytest.mark.timeout(30)
def test_an_agent_counts_as_closed_while_its_newest_counters_are_its_closing_ones():
    scenario = load_scenario(SCENARIOS / "rates" / "ring_50hz.toml")
    rec = SimpleNamespace(latest={})

    def counters(agent: int, **extra: int) -> None:
        rec.latest[stats_key("s", agent)] = encode_stats(StatsMsg(agent, {"ticks": 5, **extra}))

    for agent in (1, 2, 3, 4):
        counters(agent)  # live, every second from tick 0
    assert closed_agents(rec, "s", scenario) == set()
    for agent in (1, 2, 3, 4):
        counters(agent, closed=1)
    assert closed_agents(rec, "s", scenario) == {1, 2, 3, 4}
    counters(3, resumed_from_tick=40)  # agent 3 restarted by its supervisor: flying again
    rec.latest[stats_key("s", 2)] = b"\xc1 not counters"
    assert closed_agents(rec, "s", scenario) == {1, 4}
