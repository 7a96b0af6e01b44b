"""Past the paper: the default law at real rates, with delay, loss, link faults, copters, mixed plants."""

import pytest

from conftest import run_metrics as run


@pytest.mark.slow
@pytest.mark.timeout(200)
@pytest.mark.parametrize("name, bound", [("rates/ring_50hz", 0.05), ("rates/line_50hz", 0.05), ("rates/ring_20hz_lossy", 0.1)])
def test_sampled_control_is_safe_and_converges(name, bound):
    m = run(name)
    assert m["safe"] and m["qp_infeasible"] == 0
    assert m["final_formation_error"] < bound
    assert m["max_command_speed"] <= 5.0 + 1e-6
    assert m["min_interagent_distance"] >= m["safety_radius"]
    if "lossy" in name:
        sent = m["neighbour_messages"]["sent"]
        assert 0.17 < m["neighbour_messages"]["lost"] / sent < 0.23


@pytest.mark.timeout(60)
@pytest.mark.parametrize("name", ["rates/ring_50hz", "rates/ring_20hz_lossy"])
def test_paper_law_fails_at_these_rates(name):
    m = run(name, paper=True)
    assert m["diverged"] and not m["safe"]


@pytest.mark.slow
@pytest.mark.timeout(200)
def test_line_split_keeps_agents_apart():
    m = run("faults/line_split")
    assert m["safe"] and not m["collided_agents"]
    assert m["min_interagent_distance"] >= m["safety_radius"]
    assert m["neighbour_messages"]["blocked"] > 0
    # Each half stays anchored to its own targets.
    assert m["final_formation_error"] < 0.05


@pytest.mark.slow
@pytest.mark.timeout(200)
def test_line_split_with_the_paper_law_makes_the_halves_meet():
    m = run("faults/line_split", paper=True, overrides=("simulation.control_rate=1000",))
    assert not m["diverged"]
    assert m["min_interagent_distance"] < 0.01 and not m["safe"]


@pytest.mark.slow
@pytest.mark.timeout(200)
def test_link_blip_recovers():
    m = run("faults/ring_link_drop")
    assert m["safe"]
    assert m["final_formation_error"] < 0.05
    assert m["neighbour_messages"]["stale_uses"] > 0  # the age limit dropped the dead link


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_copters_are_safe_and_reach_the_formation():
    """copter_4: safe with its clearances, each copter within 0.5 m of its target from 25 s on at the
    latest, on a path at most 1.15 times the straight line and without a loop (docs/crowds.md,
    flight quality)."""
    m = run("copter_4")
    assert m["safe"] and not m["collided_agents"]
    assert m["min_interagent_distance"] >= m["safety_radius"]
    assert m["max_command_speed"] <= 5.0 + 1e-6
    assert m["final_formation_error"] < 0.2
    assert m["formation_tolerance"] == 0.5
    assert max(m["time_to_formation"].values()) < 25.0, m["time_to_formation"]
    assert max(m["path_ratio"].values()) <= 1.15, m["path_ratio"]
    assert not any(m["loops"].values()), m["loops"]


@pytest.mark.slow
@pytest.mark.timeout(200)
@pytest.mark.parametrize("floor, settles", [(None, True), (1.0, False)])
def test_copters_in_formation_about_the_frame_origin_settle_only_with_the_rate_floor(floor, settles):
    """copter_4's law on a formation 2 m either side of the origin (sitl/frames_2 on the bundled plant):
    there phi is small and, without the floor, theta_3 learns at Gamma_3 / (1 + phi^T phi) = 1.7/s, and
    the copters circle their targets ever wider against their lag; at most Gamma_3 / 40 they settle."""
    m = run("sitl/frames_2", overrides=() if floor is None else (f"adaptation.floor={floor}",))
    assert m["safe"] and m["min_interagent_distance"] >= m["safety_radius"]
    if settles:
        assert m["converged"] and m["final_formation_error"] < 0.05
        assert max(m["time_to_formation"].values()) < 20.0, m["time_to_formation"]
    else:  # circling: never within 0.5 m for good, on paths six times the straight line
        assert not m["converged"] and set(m["time_to_formation"].values()) == {None}
        assert min(m["path_ratio"].values()) > 3.0, m["path_ratio"]


@pytest.mark.slow
@pytest.mark.timeout(200)
def test_heterogeneous_swarm_is_safe_and_converges():
    m = run("hetero_6")
    assert m["safe"]
    assert m["min_interagent_distance"] >= m["safety_radius"]
    assert m["final_formation_error"] < 0.05
