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


def fly(seconds: float, hold: bool, take_over_at: float | None = None, bumpless: bool = True) -> np.ndarray:
    """The paper's four vehicles (ring_50hz) from x0 at 50 Hz with the input held over each period,
    each held at its x0 by the plant's hold (or given zero input when ``hold`` is False); at
    ``take_over_at`` (s) a new hold takes over where each vehicle is, from the velocity it was flying
    (``bumpless``) or from zero. Each vehicle's distance from where it was last told to hold, after
    each period (m)."""
    asm = assemble(load_scenario(SCENARIOS / "rates" / "ring_50hz.toml"))
    state = asm.plant.initial_state(asm.x0)
    x = asm.plant.measured(state).copy()
    holds = [PositionHold(HOLD_GAIN, HOLD_INTEGRAL_GAIN) for _ in asm.ids]
    b, b_pinv = asm.design.b, np.linalg.pinv(asm.design.b)
    u = np.zeros((len(asm.ids), asm.scenario.m))
    points, out = np.array(asm.x0, dtype=float), []
    substeps = int(round(PERIOD / asm.scenario.simulation.dt))
    for k in range(int(round(seconds / PERIOD))):
        if take_over_at is not None and k == int(round(take_over_at / PERIOD)):
            points = x.copy()
            for a, h in enumerate(holds):
                h.hold(x[a], b @ u[a] if bumpless else None)
        if hold:
            u = np.array([b_pinv @ h.velocity(x[a], PERIOD) for a, h in enumerate(holds)])
        state, steps = integrate_held(asm.plant, k * PERIOD, state, u, asm.scenario.simulation.dt, substeps)
        x = steps[-1]
        out.append(np.linalg.norm(x - points, axis=-1).max())
    return np.array(out)


def test_the_velocity_is_the_pi_law_and_a_hold_starts_where_the_vehicle_is():
    hold = PositionHold(2.0, 0.5)
    assert not hold.holding
    assert np.allclose(hold.velocity(np.array([1.0, 2.0]), 0.1), 0.0)  # held at x: no error yet
    assert np.allclose(hold.velocity(np.array([1.5, 2.0]), 0.1), [2.0 * -0.5 + 0.5 * -0.05, 0.0])
    hold.hold(np.array([0.0, 0.0]))
    assert np.allclose(hold.velocity(np.array([1.0, -1.0]), 0.1), [-2.0 - 0.05, 2.0 + 0.05])
    hold.hold(np.array([0.0, 0.0]), velocity=np.array([0.3, -0.4]))  # bumpless: it flies on at 0.3, -0.4
    assert np.allclose(hold.velocity(np.array([0.0, 0.0]), 0.1), [0.3, -0.4])
    hold.release()
    assert not hold.holding


def test_the_plants_hold_keeps_the_papers_vehicles_where_zero_input_lets_them_drift():
    assert fly(10.0, hold=False)[-1] > 10.0  # the unstable plant (A = 0.25/s) with its disturbance (m)
    held = fly(10.0, hold=True)
    # from rest: off by (A p + d) / (Lambda K_p - A) while the integral builds up, then back to within what
    # the time-varying disturbance (Xi omega(x, t), sign_trig at 5 rad/s) leaves (measured 1.21 m, 0.11 m)
    assert held.max() < 1.5 and held[-50:].max() < 0.15


def test_a_hold_that_takes_over_from_the_velocity_flown_keeps_the_vehicle_where_it_is():
    bumpless = fly(15.0, hold=True, take_over_at=10.0)[500:]
    from_zero = fly(15.0, hold=True, take_over_at=10.0, bumpless=False)[500:]
    assert bumpless.max() < 0.25 and from_zero.max() > 1.0  # m (measured 0.17 m and 1.21 m)
