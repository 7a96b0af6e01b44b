"""Inter-agent barrier: two agents swapping places head-on keep the safety radius; without it they do not."""

import tomllib

import pytest

from swarm.assembly import assemble
from swarm.scenario import parse_scenario
from swarm.sim.run import metrics_of
from swarm.sim.simulator import simulate

from conftest import SCENARIOS


def swap(enabled: bool, reciprocal: bool = False) -> dict:
    doc = tomllib.loads((SCENARIOS / "rates" / "ring_50hz.toml").read_text())
    doc["agents"] = [
        {"id": 1, "x0": [-6.0, 0.0], "target": [6.0, 0.15]},
        {"id": 2, "x0": [6.0, 0.15], "target": [-6.0, 0.0]},
    ]
    doc["graph"] = {"edges": [[1, 2]]}
    doc["obstacles"] = []
    doc["interagent"]["enabled"] = enabled
    doc["interagent"]["reciprocal"] = reciprocal
    doc["simulation"]["duration"] = 15.0
    asm = assemble(parse_scenario(doc))
    return metrics_of(asm, simulate(asm))


@pytest.mark.timeout(120)
@pytest.mark.parametrize("reciprocal", [False, True])
def test_head_on_swap_keeps_the_safety_radius(reciprocal):
    """Two agents swap places head on: without the pair condition they collide; with it, on each
    agent's own motion or in the pair's frame (each takes half of the closing it sees), they keep the
    safety radius and reach the swapped formation."""
    guarded = swap(True, reciprocal)
    unguarded = swap(False)
    assert unguarded["min_interagent_distance"] < 0.5 and not unguarded["safe"]
    assert guarded["min_interagent_distance"] >= guarded["safety_radius"] and guarded["safe"]
    assert guarded["final_formation_error"] < 0.05
