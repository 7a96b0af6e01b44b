"""Closed-loop properties the theory predicts, checked on the simulator (not against its own output)."""

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.scenario import load_scenario
from swarm.sim.simulator import simulate

from conftest import SCENARIOS

RING = SCENARIOS / "paper" / "ring_adaptive_filter.toml"
TRUE_ESTIMATES = ["estimate.A=0.25", "estimate.Lambda=0.7", "estimate.Xi=[[0.25, -0.1], [-0.1, 0.25]]"]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("law", ["paper", "default"])
def test_matching_parameters_make_the_plant_follow_the_reference_model(law):
    # theta(0) = theta*: the closed loop equals the reference model, so x = z up to the sampling error.
    common = ["adaptation.enabled=false", "simulation.duration=4", f'controller.law="{law}"', "adaptation.Gamma4=1.0"]
    matched = simulate(assemble(load_scenario(RING, TRUE_ESTIMATES + common)))
    wrong = simulate(assemble(load_scenario(RING, common)))
    assert np.abs(matched.series.x - matched.series.z).max() < 0.01
    assert np.abs(wrong.series.x - wrong.series.z).max() > 0.1


@pytest.mark.timeout(120)
def test_reference_state_stays_in_the_buffered_safe_set():
    # The CBF constraint keeps {h(z) >= upsilon / alpha0} invariant (DESIGN 3.4), here upsilon >= 0.05.
    asm = assemble(load_scenario(SCENARIOS / "paper" / "ring_close_start.toml", ["simulation.duration=8"]))
    res = simulate(asm)
    h_z = asm.barriers.value(res.series.z)
    h_z0 = asm.barriers.value(asm.x0)
    floor = np.minimum(h_z0, 0.05 / 15.0)
    assert np.all(h_z >= floor[None] - 1e-3)
    assert h_z.min() > 0


@pytest.mark.timeout(120)
def test_one_step_delay_of_neighbour_data():
    # At tick 0 no neighbour data has arrived, so Delta = Delta* over no neighbours = 0.
    res = simulate(assemble(load_scenario(RING, ["simulation.duration=0.01", "filter.enabled=false"])))
    assert np.allclose(res.series.delta[0], 0.0)
    assert not np.allclose(res.series.delta[1], 0.0)
