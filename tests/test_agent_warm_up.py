"""An agent's warm-up before its first tick runs the tick's code on a scratch controller only."""

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.runtime.agent import AgentNode
from swarm.scenario import load_scenario

from conftest import SCENARIOS, lone_session

RING_50HZ = SCENARIOS / "rates" / "ring_50hz.toml"  # inter-agent barrier on: the sensed path is warmed too


@pytest.mark.timeout(60)
def test_warm_up_leaves_the_real_controller_as_it_starts():
    scenario = load_scenario(RING_50HZ)
    assert scenario.interagent is not None and scenario.interagent.enabled
    fresh = assemble(scenario).controller(2)
    with lone_session() as session:
        node = AgentNode(session, "warm", scenario, 2, "wallclock")
        try:
            node.warm_up(steps=5)
            np.testing.assert_array_equal(node.ctrl.z, fresh.z)
            np.testing.assert_array_equal(node.ctrl.theta, fresh.theta)
            assert node.ctrl.filter.solves == 0 and not node.counts and not node.rejected
            assert not np.array_equal(node.scratch.z, fresh.z)  # the scratch controller did step
        finally:
            node.close()
