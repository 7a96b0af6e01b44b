"""The pair condition between copters in file: the braking class-K function (its closed form, its
class-K properties, a follower) and the condition in the pair's own frame (interagent.reciprocal)."""

import numpy as np
import pytest

from swarm.assembly import assemble
from swarm.control.braking import Braking
from swarm.scenario import ScenarioError, load_scenario
from swarm.sim.simulator import simulate
from swarm.sim.run import metrics_of

from conftest import SCENARIOS

pytestmark = pytest.mark.timeout(120)

BRAKING = Braking(accel=1.5, reaction=1.0)
DISTANCES = np.concatenate([np.linspace(1e-6, 1.0, 50), np.linspace(1.0, 60.0, 200)[1:]])


@pytest.mark.parametrize("braking", [BRAKING, Braking(accel=0.5, reaction=0.2), Braking(accel=4.0, reaction=2.5)])
def test_the_closing_speed_is_the_one_that_stops_in_the_distance_left(braking):
    # v = s rate(s) solves s = v tau + v^2 / (2 a): react for tau, then brake at a, and stop at the boundary
    v = DISTANCES * braking.rate(DISTANCES)
    a, tau = braking.accel, braking.reaction
    assert np.allclose(v * tau + v**2 / (2 * a), DISTANCES, rtol=1e-9, atol=1e-12)


def test_it_is_class_k_linear_at_the_boundary_and_never_asks_more_than_its_deceleration():
    v = DISTANCES * BRAKING.rate(DISTANCES)
    assert np.all(np.diff(v) > 0) and v[0] < 1e-5  # increasing, zero at zero
    assert BRAKING.rate(np.array([1e-8]))[0] == pytest.approx(1.0 / BRAKING.reaction, rel=1e-6)
    assert np.all(BRAKING.rate(np.array([0.0, -0.5, -3.0])) == 1.0 / BRAKING.reaction)  # its slope below zero
    assert BRAKING.slope(0.3) == 1.0 and BRAKING.slope(2.0) == 2.0
    # along the curve the deceleration it asks for is dv/ds * v (numerically), below a
    decel = np.gradient(v, DISTANCES) * v
    assert np.all(decel < BRAKING.accel) and decel[-1] > 0.8 * BRAKING.accel
    # far from the boundary it grows as sqrt(2 a s), where the linear condition grows as alpha s
    assert v[-1] == pytest.approx(np.sqrt(2 * BRAKING.accel * DISTANCES[-1]), rel=0.15)


def fly(overrides: list[str], braking: bool, reciprocal: bool = False) -> tuple:
    """copter_4's copters and gains with other agents, no planned transit, no wind or bias; with its
    braking pair condition or with the linear one, on the agent's own motion or in the pair's frame."""
    s = load_scenario(SCENARIOS / "copter_4.toml", overrides + ["simulation.duration=15.0", "plant.copter.wind=[0.0, 0.0]",
                                                                "plant.Xi=[[0.0], [0.0]]", "graph.edges=[[1, 2]]",
                                                                f"interagent.reciprocal={str(reciprocal).lower()}"])
    update = {"reference": s.reference.model_copy(update={"transit": None})}
    if not braking:
        update["interagent"] = s.interagent.model_copy(update={"braking": None})
    asm = assemble(s.model_copy(update=update))
    result = simulate(asm)
    return result.series, metrics_of(asm, result)


IN_FILE = ['agents=[{id=1, x0=[-30.0, 0.0], target=[10.0, 0.0]}, {id=2, x0=[-22.0, 0.0], target=[18.0, 0.0]}]', "obstacles=[]"]


def test_a_follower_is_not_held_back_as_far_by_the_one_ahead():
    """Two copters in file 8 m apart fly the same way: with the linear pair condition on the
    follower's own motion it may close on the one ahead at 0.075 (d^2 - 9) / d m/s and is 21 m short
    after 15 s; braking, under half that. Neither comes within the pair distance."""
    overrides = IN_FILE
    short = {}
    for braking in (False, True):
        series, m = fly(overrides, braking)
        assert m["safe"] and m["min_interagent_distance"] >= m["safety_radius"]
        short[braking] = float(np.linalg.norm(series.x[-1, 0] - [10.0, 0.0]))
    assert short[True] < 0.5 * short[False], short


def test_in_the_pairs_frame_a_follower_flies_as_though_alone():
    """The same file in the frame of the pair's mean velocity: the follower is held back by nothing
    but its own flight (its shortfall after 15 s within 0.1 m of the one with no pair condition at
    all, where on its own motion it is 21 m short), and neither comes within the pair distance."""
    series, m = fly(IN_FILE, braking=False, reciprocal=True)
    assert m["safe"] and m["min_interagent_distance"] >= m["safety_radius"]
    alone, _ = fly(IN_FILE + ["interagent.enabled=false"], braking=False)
    short = [float(np.linalg.norm(run.x[-1, 0] - [10.0, 0.0])) for run in (series, alone)]
    assert short[0] < short[1] + 0.1, short


def test_the_pairs_frame_and_the_others_velocity_in_full_cannot_both_be_asked_for():
    with pytest.raises(ScenarioError) as err:
        load_scenario(SCENARIOS / "copter_4.toml", ["interagent.use_velocity=true", "interagent.reciprocal=true"])
    assert "interagent" in str(err.value) and "use_velocity" in str(err.value) and "reciprocal" in str(err.value)
