"""The time steppers of lagpair.model.integrators: each scheme's order of convergence measured on a frozen flow,
its tangent map the derivative of its step, its pair step two tracer steps."""
import numpy as np
import pytest

from lagpair.model.flow import FlowParams, ou_series_reference
from lagpair.model.integrators import (MAX_STAGES, SCHEMES, mid_amplitudes, n_stages, pair_step, scheme_index,
                                       tangent_step)

ORDERS = {"euler": 1, "heun": 2, "rk4": 4}


def _amplitudes(seed=3, n_steps=0):
    fp = FlowParams()
    return fp, ou_series_reference(np.random.default_rng(seed), n_steps, fp.sigma, fp.decay, fp.noise)


def _scratch():
    return np.empty((MAX_STAGES, 2, 1)), np.empty((MAX_STAGES, 4, 1))


def _tracer(scheme, dt, T, A, kappa, x=0.13, y=0.71):
    """X(T) of dX/dt = u(X) in the flow frozen at amplitudes A (an autonomous ODE, so every order shows)."""
    U, G = _scratch()
    for _ in range(int(round(T / dt))):
        x, y, _, _ = tangent_step(scheme_index(scheme), A, A, A, kappa, dt, x, y, U, G)
    return np.array([x, y])


@pytest.mark.parametrize("scheme", SCHEMES)
def test_measured_order_of_convergence(scheme):
    fp, amps = _amplitudes()
    A, T = amps[0], 0.5
    exact = _tracer("rk4", 1e-4, T, A, fp.kappa)  # its own error ~ (1e-4)^4: far below every error measured
    dts = (0.004, 0.002, 0.001) if scheme == "euler" else (0.02, 0.01, 0.005)
    errors = [np.linalg.norm(_tracer(scheme, dt, T, A, fp.kappa) - exact) for dt in dts]
    # e(dt) = C dt^p (1 + D dt + ...): log2 e(dt) / e(dt/2) = p + O(dt); the tolerance 0.25 covers D dt / ln 2 at
    # these dt, and the ratio must approach p as dt halves
    orders = [np.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert orders[1] == pytest.approx(ORDERS[scheme], abs=0.25)
    assert abs(orders[1] - ORDERS[scheme]) <= abs(orders[0] - ORDERS[scheme]) + 0.05
    # and the next order is not reached: the scheme is of order p, not more
    assert orders[1] < ORDERS[scheme] + 0.5


@pytest.mark.parametrize("scheme", SCHEMES)
def test_stages_are_the_tableaus(scheme):
    assert n_stages(scheme_index(scheme)) == {"euler": 1, "heun": 2, "rk4": 4}[scheme]


@pytest.mark.parametrize("scheme", SCHEMES)
def test_tangent_map_is_the_derivative_of_the_step(scheme):
    # M = d X' / d X of one step (the tangent of the discretized dynamics, not of the exact one):
    # a central difference, error h^2 |X'''| ~ 1e-12 plus round-off eps / h ~ 1e-10
    fp, amps = _amplitudes(seed=5, n_steps=1)
    Am = mid_amplitudes(amps[0], amps[1], np.empty((4, 2)))
    code, dt, h = scheme_index(scheme), 0.05, 1e-6
    U, G = _scratch()
    x, y = 0.31, 0.57
    _, _, M, N = tangent_step(code, amps[0], Am, amps[1], fp.kappa, dt, x, y, U, G)
    M = np.array(M).reshape(2, 2)
    for column, d in enumerate((np.array([1.0, 0.0]), np.array([0.0, 1.0]))):
        plus = tangent_step(code, amps[0], Am, amps[1], fp.kappa, dt, x + h * d[0], y + h * d[1], U, G)[:2]
        minus = tangent_step(code, amps[0], Am, amps[1], fp.kappa, dt, x - h * d[0], y - h * d[1], U, G)[:2]
        np.testing.assert_allclose((np.array(plus) - np.array(minus)) / (2 * h), M[:, column], atol=1e-8)
    # in a flow at rest a frozen control b moves R by dt b exactly: N = dt I
    zero = np.zeros((4, 2))
    _, _, M0, N0 = tangent_step(code, zero, zero, zero, fp.kappa, dt, x, y, U, G)
    np.testing.assert_allclose(M0, (1.0, 0.0, 0.0, 1.0), atol=0)
    np.testing.assert_allclose(N0, (dt, 0.0, 0.0, dt), rtol=1e-15, atol=0)


def test_heuns_tangent_map_is_its_closed_form():
    # M = I + dt (G_1 + G_2)/2 + dt^2 G_2 G_1 / 2, N = dt I + dt^2 G_2 / 2 (module docstring)
    fp, amps = _amplitudes(seed=6, n_steps=1)
    U, G = _scratch()
    dt = 0.01
    _, _, M, N = tangent_step(scheme_index("heun"), amps[0], amps[0], amps[1], fp.kappa, dt, 0.4, 0.2, U, G)
    G1, G2 = G[0, :, 0].reshape(2, 2), G[1, :, 0].reshape(2, 2)
    eye = np.eye(2)
    np.testing.assert_allclose(np.reshape(M, (2, 2)), eye + 0.5 * dt * (G1 + G2) + 0.5 * dt**2 * G2 @ G1, rtol=1e-14)
    np.testing.assert_allclose(np.reshape(N, (2, 2)), dt * eye + 0.5 * dt**2 * G2, rtol=1e-14, atol=1e-18)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_pair_step_of_a_pair_is_two_tracer_steps(scheme):
    fp, amps = _amplitudes()
    A = amps[0]
    code = scheme_index(scheme)
    U, G = _scratch()
    V = np.empty((MAX_STAGES, 2, 2))
    x1, y1 = tangent_step(code, A, A, A, fp.kappa, 0.01, 0.2, 0.3, U, G)[:2]
    x2, y2 = tangent_step(code, A, A, A, fp.kappa, 0.01, 0.25, 0.28, U, G)[:2]
    x, y, rx, ry = pair_step(code, A, A, A, fp.kappa, 0.01, 0.2, 0.3, 0.05, -0.02, 0.0, 0.0, 0.0, 0.0, V)
    assert (x, y) == pytest.approx((x1, y1), abs=1e-15)
    assert (rx, ry) == pytest.approx((x2 - x1, y2 - y1), abs=1e-14)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_pair_step_in_a_flow_at_rest_moves_by_the_control_velocities(scheme):
    zero = np.zeros((4, 2))
    V = np.empty((MAX_STAGES, 2, 2))
    x, y, rx, ry = pair_step(scheme_index(scheme), zero, zero, zero, 2 * np.pi, 0.01, 0.2, 0.3, 0.05, -0.02,
                             0.5, -0.25, 1.5, 0.75, V)
    assert (x, y) == pytest.approx((0.2 + 0.005, 0.3 - 0.0025), rel=1e-15)
    assert (rx, ry) == pytest.approx((0.05 + 0.01, -0.02 + 0.01), rel=1e-14)


def test_unknown_scheme():
    with pytest.raises(ValueError, match="integrator"):
        scheme_index("leapfrog")
