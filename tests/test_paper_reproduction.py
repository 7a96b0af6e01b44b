"""The paper's example, reproduced (README table): safety and convergence claims per case."""

import numpy as np
import pytest

from conftest import run_metrics as run


@pytest.mark.slow
@pytest.mark.timeout(200)
@pytest.mark.parametrize("graph", ["ring", "line"])
def test_adaptive_only_collides(graph):
    m = run(f"paper/{graph}_adaptive_only")
    assert not m["safe"]
    assert m["collided_agents"] == [2]
    assert m["min_h"] == pytest.approx(-0.36, abs=0.02)


@pytest.mark.slow
@pytest.mark.timeout(200)
@pytest.mark.parametrize("graph, min_h", [("ring", 0.12), ("line", 0.155)])
def test_adaptive_filter_is_safe_and_reaches_the_reference_equilibrium(graph, min_h):
    m = run(f"paper/{graph}_adaptive_filter")
    assert m["safe"] and m["qp_infeasible"] == 0
    assert m["min_h"] == pytest.approx(min_h, abs=0.01)
    assert m["final_equilibrium_error"] < 0.005
    # The paper law's equilibrium is a shrunken formation, not x*.
    assert m["final_formation_error"] > 0.2


@pytest.mark.slow
@pytest.mark.timeout(200)
@pytest.mark.parametrize("graph", ["ring", "line"])
def test_close_start_is_safe(graph):
    m = run(f"paper/{graph}_close_start")
    assert m["safe"]
    assert m["min_h"] > 0.0


@pytest.mark.slow
@pytest.mark.timeout(200)
@pytest.mark.parametrize("graph", ["ring", "line"])
def test_filter_only_with_frozen_estimates_is_not_safe(graph):
    # The paper claims safety here; the filter acts on z, and with frozen, wrong estimates x does not
    # track z, so x enters an obstacle (README, reproduction table).
    m = run(f"paper/{graph}_filter_only")
    assert not m["safe"]
    assert m["collided_agents"]


@pytest.mark.slow
@pytest.mark.timeout(200)
def test_offset_formation_with_default_law():
    m = run("ring_offset")
    assert m["safe"]
    assert m["final_formation_error"] < 0.05
    assert np.isfinite(m["min_interagent_distance"])


@pytest.mark.slow
@pytest.mark.timeout(200)
def test_eta_bar_buffer_with_distance_barriers_is_safe():
    overrides = ('filter.upsilon={mode="eta_bar", T_hat=5.0, eps_e=0.02, eps_u=0.05, C_theta=3.8, C_Lambda=1.0, A_bar=0.25, C_e=0.0}',)
    m = run("paper/ring_adaptive_filter", overrides=overrides + tuple(f"obstacles.{k}.form=distance" for k in range(3)))
    assert m["safe"] and not m["diverged"]
    assert m["min_h"] > 0.1  # metres of clearance: more conservative than the schedule's
    assert m["final_equilibrium_error"] < 0.01
