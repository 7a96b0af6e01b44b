"""Inter-agent barrier: two agents swapping places head-on keep the safety radius; without it they do not."""

import tomllib

import pytest

from swarm.assembly import assemble
from swarm.scenario import parse_scenario
from swarm.sim.run import metrics_of
from swarm.sim.simulator import simulate

from conftest import SCENARIOS


def swap(enabled: bool) -> dict:
    doc = tomllib.loads((SCENARIOS / "rates" / "ring_50hz.toml").read_text())
    doc["agents"] = [
        {"id": 1, "x0": [-6.0, 0.0], "target": [6.0, 0.15]},
        {"id": 2, "x0": [6.0, 0.15], "target": [-6.0, 0.0]},
    ]
    doc["graph"] = {"edges": [[1, 2]]}
    doc["obstacles"] = []
    doc["interagent"]["enabled"] = enabled
    doc["simulation"]["duration"] = 15.0
    asm = assemble(parse_scenario(doc))
    return metrics_of(asm, simulate(asm))


@pytest.mark.timeout(120)
def test_head_on_swap_keeps_the_safety_radius():
    guarded = swap(True)
    unguarded = swap(False)
    assert unguarded["min_interagent_distance"] < 0.5 and not unguarded["safe"]
    assert guarded["min_interagent_distance"] >= guarded["safety_radius"] and guarded["safe"]
    assert guarded["final_formation_error"] < 0.05
