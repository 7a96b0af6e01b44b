"""The GCBF rows, the held reference model and the adaptive law against their defining equations."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from swarm.control.adaptive_law import AdaptiveLaw
from swarm.control.barriers import BarrierField, Circles
from swarm.control.gcbf import barrier_rows
from swarm.control.qp_filter import GcbfFilter
from swarm.control.reference_model import ReferenceModel

I2 = np.eye(2)
FIELD = BarrierField((Circles(np.array([[-4.0, -0.8], [0.0, 0.0], [-3.0, -5.2]]), np.array([0.6, 0.5, 0.6])),), 2)


def model(feedback=0.0, period=1e-3, b_r=None):
    return ReferenceModel(-2 * I2, 1.5 * I2, 6 * I2, np.zeros((2, 2)) if b_r is None else b_r, feedback, period)


@given(st.integers(0, 2**31 - 1))
def test_filtered_delta_satisfies_the_barrier_condition(seed):
    rng = np.random.default_rng(seed)
    ref = model(feedback=rng.uniform(0, 5), b_r=2 * I2)
    z = rng.uniform(-6, 3, size=2)
    if np.any(FIELD.value(z) <= 0):
        return
    x, r, coupling = z + rng.normal(size=2) * 0.1, rng.normal(size=2), rng.normal(size=2) * 3
    alpha0, upsilon = 15.0, np.full(3, 0.5)
    drift0, _ = ref.free_motion(z, x, r, coupling)
    g_mat, g_vec = barrier_rows(FIELD.value(z), FIELD.gradient(z), drift0, ref.b_theta, alpha0, upsilon)
    res = GcbfFilter(2).solve(rng.normal(size=2) * 4, g_mat, g_vec)
    z_dot = drift0 - ref.b_theta @ res.delta
    lhs = FIELD.gradient(z) @ z_dot
    if res.violation == 0.0:
        assert np.all(lhs >= -alpha0 * FIELD.value(z) + upsilon - 1e-6 * (1 + np.abs(lhs)))


def test_held_step_is_the_exact_solution_with_held_input():
    ref = model(feedback=3.0, period=0.05, b_r=2 * I2)
    z, x, r, c, d = np.array([1.0, -2.0]), np.array([0.5, 0.1]), np.array([-2.0, 2.0]), np.array([0.3, 0.2]), np.array([0.1, -0.4])
    u_bar = ref.theta @ (c - d)
    rhs = lambda t, zz: ref.a_m @ zz + ref.b @ u_bar + ref.b_r @ r + ref.feedback * (x - zz)  # noqa: E731
    sol = solve_ivp(rhs, (0, ref.period), z, rtol=1e-12, atol=1e-12)
    assert np.allclose(ref.step(z, x, r, c, d), sol.y[:, -1], atol=1e-9)
    assert np.allclose(ref.free_motion(z, x, r, c)[0] - ref.b_theta @ d, rhs(0, z))


def test_reference_command_equilibrium_is_the_target():
    ref = model(b_r=2 * I2)
    target = np.array([3.0, 1.0])
    assert np.allclose(ref.step(target, target, target, np.zeros(2), np.zeros(2)), target)


def test_adaptive_law_blocks_with_matrix_gains():
    gains = (np.array([[2.0, 0.5], [0.5, 1.0]]), 3 * I2, 0.5 * I2)
    omega_map = np.array([[1.0, 0.2], [0.0, -1.0]])
    law = AdaptiveLaw(gains, (2, 2, 1), omega_map)
    e, phi = np.array([0.3, -0.7]), np.array([1.0, 2.0, -1.0, 0.5, 4.0])
    om = omega_map @ e
    expected = np.hstack([-np.outer(gains[0] @ om, phi[:2]), -np.outer(gains[1] @ om, phi[2:4]), -np.outer(gains[2] @ om, phi[4:])])
    assert np.allclose(law.rate(e, phi), expected)


def test_normalised_law_rate_is_capped_by_the_floor_where_the_regressor_is_small():
    """theta' = -Gamma Omega phi^T / max(floor, 1 + phi^T phi / m0^2): below the floor the law is the
    plain gradient law divided by the floor; above it the floor changes nothing."""
    gains = (2 * I2, 3 * I2, 0.5 * I2)
    omega_map = np.array([[1.0, 0.2], [0.0, -1.0]])
    plain = AdaptiveLaw(gains, (2, 2, 1), omega_map)
    floored = AdaptiveLaw(gains, (2, 2, 1), omega_map, normaliser=2.0, floor=40.0)
    normalised = AdaptiveLaw(gains, (2, 2, 1), omega_map, normaliser=2.0)
    e = np.array([0.3, -0.7])
    small = np.array([1.0, 2.0, -1.0, 0.5, 1.0])  # 1 + |phi|^2 / 4 = 2.8 < 40
    assert np.allclose(floored.rate(e, small), plain.rate(e, small) / 40.0)
    large = 5.0 * np.array([3.0, 2.0, -4.0, 0.5, 1.0])  # 1 + |phi|^2 / 4 = 188.8 > 40
    assert np.allclose(floored.rate(e, large), normalised.rate(e, large))
    assert np.allclose(normalised.rate(e, large), plain.rate(e, large) / (1.0 + large @ large / 4.0))


def test_normalised_per_block_each_block_is_divided_by_its_own_regressor():
    """theta_k' = -Gamma_k Omega phi_k^T / max(floor, 1 + phi_k^T phi_k / m0^2): the block of a bounded
    regressor (omega = 1) learns at the same rate however large the positions in the other blocks."""
    gains = (2 * I2, 3 * I2, 0.5 * I2)
    omega_map = np.array([[1.0, 0.2], [0.0, -1.0]])
    plain = AdaptiveLaw(gains, (2, 2, 1), omega_map)
    blocks = AdaptiveLaw(gains, (2, 2, 1), omega_map, normaliser=2.0, floor=1.0, per_block=True)
    joint = AdaptiveLaw(gains, (2, 2, 1), omega_map, normaliser=2.0)
    e = np.array([0.3, -0.7])
    for far in (1.0, 30.0):
        phi = np.array([3.0 * far, -far, 2.0 * far, 0.5, 1.0])
        rate, bare = blocks.rate(e, phi), plain.rate(e, phi)
        for cols in (slice(0, 2), slice(2, 4), slice(4, 5)):
            assert np.allclose(rate[:, cols], bare[:, cols] / (1.0 + phi[cols] @ phi[cols] / 4.0))
        assert np.allclose(rate[:, 4], bare[:, 4] / 1.25)  # theta_3's rate: the same near and far
        assert np.allclose(joint.rate(e, phi)[:, 4], bare[:, 4] / (1.0 + phi @ phi / 4.0))  # falls with the positions


def test_eta_bar_buffer_matches_the_formula():
    from swarm.control.safety_buffer import BufferInputs, EtaBarBuffer

    field = BarrierField((Circles(np.array([[0.0, 0.0]]), np.array([1.0])),), 2)
    buf = EtaBarBuffer(error_bound=0.5, eps_e=0.01, eps_u=0.02, c_theta=2.0, c_lambda=0.8,
                       a_bar=0.25 * I2, b_abs_ones=np.array([1.5, 1.5]), t_hat=5.0)
    x, drift = np.array([3.0, 4.0]), np.array([1.0, -2.0])
    grad = 2 * x
    # t < T_hat: (xi_e, xi_u) = (E, C_theta ||phi||); kappa1 = 2(||x - c|| + E), kappa2 = 2.
    xi_e, xi_u = 0.5, 2.0 * 3.0
    expected = (15 * 2 * (5 + xi_e) * xi_e + 2 * xi_e * 2.0
                + np.abs(grad) @ (xi_e * 0.25 * np.ones(2) + 0.8 * xi_u * 1.5 * np.ones(2)))
    assert buf(BufferInputs(1.0, x, drift, 3.0), field, 15.0)[0] == pytest.approx(expected)
    xi_e, xi_u = 0.01, 0.02
    late = 15 * 2 * (5 + xi_e) * xi_e + 2 * xi_e * 2.0 + np.abs(grad) @ (xi_e * 0.25 * np.ones(2) + 0.8 * xi_u * 1.5 * np.ones(2))
    assert buf(BufferInputs(6.0, x, drift, 3.0), field, 15.0)[0] == pytest.approx(late)
