"""The integrators of lagpair.model.integrators: their order of convergence, measured on a frozen flow."""
import numpy as np
import pytest

from lagpair.model.flow import FlowParams, ou_series_reference
from lagpair.model.integrators import MAX_STAGES, SCHEMES, pair_step, scheme_index, tangent_step

ORDERS = {"euler": 1, "heun": 2, "rk4": 4}


def _frozen_amplitudes():
    fp = FlowParams()
    return fp, ou_series_reference(np.random.default_rng(3), 0, fp.sigma, fp.decay, fp.noise)[0]


def _tracer(scheme, dt, T, A, kappa):
    x, y = 0.13, 0.71
    U, G = np.empty((MAX_STAGES, 2, 1)), np.empty((MAX_STAGES, 4, 1))
    for _ in range(int(round(T / dt))):
        x, y, _, _ = tangent_step(scheme_index(scheme), A, A, A, kappa, dt, x, y, U, G)
    return np.array([x, y])


@pytest.mark.parametrize("scheme", SCHEMES)
def test_measured_order_of_convergence(scheme):
    fp, A = _frozen_amplitudes()
    T = 0.5
    exact = _tracer("rk4", 1e-4, T, A, fp.kappa)
    dts = (0.002, 0.001, 0.0005) if scheme == "euler" else (0.01, 0.005, 0.0025)
    errors = [np.linalg.norm(_tracer(scheme, dt, T, A, fp.kappa) - exact) for dt in dts]
    # halving dt divides the error by 2^p (asymptotically; the tolerance covers the next term at these dt)
    assert errors[0] > errors[1] > errors[2]
    assert np.log2(errors[1] / errors[2]) == pytest.approx(ORDERS[scheme], abs=0.2)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_pair_step_of_a_pair_is_two_tracer_steps(scheme):
    fp, A = _frozen_amplitudes()
    code = scheme_index(scheme)
    U, G, V = np.empty((MAX_STAGES, 2, 1)), np.empty((MAX_STAGES, 4, 1)), np.empty((MAX_STAGES, 2, 2))
    x1, y1 = tangent_step(code, A, A, A, fp.kappa, 0.01, 0.2, 0.3, U, G)[:2]
    x2, y2 = tangent_step(code, A, A, A, fp.kappa, 0.01, 0.25, 0.28, U, G)[:2]
    x, y, rx, ry = pair_step(code, A, A, A, fp.kappa, 0.01, 0.2, 0.3, 0.05, -0.02, 0.0, 0.0, 0.0, 0.0, V)
    assert (x, y) == pytest.approx((x1, y1), abs=1e-15)
    assert (rx, ry) == pytest.approx((x2 - x1, y2 - y1), abs=1e-14)


def test_unknown_scheme():
    with pytest.raises(ValueError, match="integrator"):
        scheme_index("leapfrog")
