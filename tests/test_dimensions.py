"""The control code is dimension-generic: a 3-D heterogeneous swarm with every obstacle shape."""

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.scenario import parse_scenario
from swarm.sim.run import metrics_of
from swarm.sim.simulator import simulate


def scenario_3d() -> dict:
    return {
        "name": "test/3d",
        "controller": {"law": "default"},
        "graph": {"edges": [[1, 2], [2, 3]]},
        "agents": [
            {"id": 1, "x0": [-6.0, 0.0, 0.0], "target": [2.0, 1.0, 1.0]},
            {"id": 2, "x0": [-6.0, 2.0, 0.5], "target": [2.0, 3.0, 1.0], "plant": {"Lambda": 1.3}},
            {"id": 3, "x0": [-6.0, -2.0, -0.5], "target": [2.0, -1.0, 1.0], "plant": {"A": 0.1, "Lambda": 0.6}},
        ],
        "plant": {"A": 0.2, "B": 1.0, "Lambda": 0.8, "Xi": [[0.3], [0.0], [-0.2]], "omega": {"kind": "constant"}},
        "estimate": {"A": 0.0, "Lambda": 1.0, "Xi": [[0.0], [0.0], [0.0]]},
        "reference": {"A_m": -2.0, "Q0": 3.0, "Q": 1.0},
        "adaptation": {"Gamma1": 50.0, "Gamma2": 50.0, "Gamma3": 50.0, "Gamma4": 50.0},
        "filter": {"alpha0": 5.0, "upsilon": {"mode": "schedule", "before": 0.2, "after": 0.02, "T_hat": 3.0}},
        "obstacles": [
            {"shape": "circle", "center": [-2.0, 0.5, 0.2], "radius": 0.7, "form": "distance"},
            {"shape": "ellipse", "center": [-1.0, -1.8, 0.0], "semi_axes": [0.4, 0.6, 2.0]},
            {"shape": "halfplane", "normal": [0.0, 0.0, 1.0], "offset": -1.5},
        ],
        "simulation": {"dt": 0.001, "duration": 8.0, "control_rate": 500.0},
    }


@pytest.mark.timeout(120)
def test_three_dimensional_heterogeneous_swarm_is_safe_and_converges():
    asm = assemble(parse_scenario(scenario_3d()))
    assert asm.plant.lam[1, 0, 0] == pytest.approx(1.3) and asm.plant.a[2, 0, 0] == pytest.approx(0.1)
    res = simulate(asm)
    m = metrics_of(asm, res)
    assert m["safe"], m
    assert m["final_formation_error"] < 0.05
    assert res.series.x.shape[-1] == 3
    assert np.all(asm.barriers.value(res.series.x) > 0)
