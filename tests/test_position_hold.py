"""The position hold against its closed form and on the paper's unstable plant, in simulated time."""

import numpy as np
import pytest

from sim_plant.integrator import integrate_held
from sim_plant.position_hold import PositionHold
from sim_plant.server import HOLD_GAIN, HOLD_INTEGRAL_GAIN
from swarm.assembly import assemble
from swarm.scenario import load_scenario

from conftest import SCENARIOS

pytestmark = pytest.mark.timeout(60)
PERIOD = 0.02  # s: ring_50hz's control period


def fly(seconds: float, hold: bool, take_over_at: float | None = None, speed: float = 0.0) -> np.ndarray:
    """The paper's four vehicles (ring_50hz) from x0 at 50 Hz with the input held over each period,
    each held at its x0 by the plant's hold (or given zero input when ``hold`` is False); with
    ``take_over_at`` (s) they first fly at ``speed`` (m/s, along x) until then, and a hold takes over
    where each vehicle is. Each vehicle's distance from where it was last told to hold, after each
    period (m)."""
    asm = assemble(load_scenario(SCENARIOS / "rates" / "ring_50hz.toml"))
    state = asm.plant.initial_state(asm.x0)
    x = asm.plant.measured(state).copy()
    holds = [PositionHold(HOLD_GAIN, HOLD_INTEGRAL_GAIN) for _ in asm.ids]
    b_pinv = np.linalg.pinv(asm.design.b)
    flying = take_over_at is not None
    points, out = np.array(asm.x0, dtype=float), []
    substeps = int(round(PERIOD / asm.scenario.simulation.dt))
    for k in range(int(round(seconds / PERIOD))):
        if flying and k == int(round(take_over_at / PERIOD)):
            flying, points = False, x.copy()
            for a, h in enumerate(holds):
                h.hold(x[a])
        if flying:  # the velocity command that flies at ``speed`` against the plant's true A x + d is
            u = np.array([b_pinv @ np.array([speed, 0.0]) for _ in asm.ids])  # not known: it flies what it flies
        elif hold:
            u = np.array([b_pinv @ h.velocity(x[a], PERIOD) for a, h in enumerate(holds)])
        else:
            u = np.zeros((len(asm.ids), asm.scenario.m))
        state, steps = integrate_held(asm.plant, k * PERIOD, state, u, asm.scenario.simulation.dt, substeps)
        x = steps[-1]
        out.append(np.linalg.norm(x - points, axis=-1).max())
    return np.array(out)


def test_the_velocity_is_the_pi_law_and_a_hold_starts_where_the_vehicle_is():
    hold = PositionHold(2.0, 0.5)
    assert not hold.holding
    assert np.allclose(hold.velocity(np.array([1.0, 2.0]), 0.1), 0.0)  # held at x: no error yet
    assert np.allclose(hold.velocity(np.array([1.5, 2.0]), 0.1), [2.0 * -0.5 + 0.5 * -0.05, 0.0])
    hold.hold(np.array([0.0, 0.0]))  # a new hold starts from zero integral
    assert np.allclose(hold.velocity(np.array([1.0, -1.0]), 0.1), [-2.0 - 0.05, 2.0 + 0.05])
    hold.release()
    assert not hold.holding


def test_the_plants_hold_keeps_the_papers_vehicles_where_zero_input_lets_them_drift():
    assert fly(10.0, hold=False)[-1] > 10.0  # the unstable plant (A = 0.25/s) with its disturbance (m)
    held = fly(10.0, hold=True)
    # from rest, about 10 m from the origin: off by at most (A p + d) / (Lambda K_p - A) = 0.28 m while the
    # integral builds up, then within what the time-varying disturbance (sign_trig at 5 rad/s) leaves
    assert held.max() < 0.3 and held[-50:].max() < 0.07  # measured 0.25 m, 0.051 m


def test_a_hold_stops_a_vehicle_in_motion_where_it_took_over():
    stopped = fly(4.0, hold=True, take_over_at=1.0, speed=5.0)[50:]
    # first order: its velocity is its input, so it stops at once; the fall-off is the one from rest's
    assert stopped.max() < 0.3 and stopped[-25:].max() < 0.07  # m (measured 0.25 m, 0.053 m)
