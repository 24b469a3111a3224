"""Chapter 2's studies of lagpair.analyses.chaos_studies: finite-time exponents, separation histories, tracer paths."""
import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.analyses import chaos_studies as cs
from lagpair.chaos import lyapunov as ly
from lagpair.control.evaluation import evaluate
from lagpair.control.policies import passive
from lagpair.model.flow import FlowParams
from lagpair.model.sampling import BLOCK


def test_ftle_equals_passive_R_lambda_of_the_linear_model():
    """The FTLE over T_max is -R_lambda of the passive policy on the same flows (Eqs. Rtot, totalRlambda)."""
    n = 40
    gamma = cs.ftle_samples(n, seed=5)
    ev = evaluate(passive(), n_flows=n, seed=5, stream="lyapunov", model="linear")
    np.testing.assert_allclose(gamma, -ev.R_lambda[0], rtol=0, atol=1e-11)
    at = cs.ftle_samples(n, seed=5, horizons=[1.0, 2.75, cv.T_MAX])
    np.testing.assert_allclose(at[:, -1], gamma, rtol=0, atol=1e-12)


def test_ftle_validation():
    with pytest.raises(ValueError, match="samples"):
        cs.ftle_samples(0)
    with pytest.raises(ValueError, match="horizons"):
        cs.ftle_samples(2, horizons=[6.0])
    with pytest.raises(ValueError, match="start"):
        cs.ftle_samples(2, start=5)


def test_ftle_invariant_under_splitting():
    f_whole = cs.ftle_samples(BLOCK + 10, seed=7, T_max=0.5)
    f_tail = cs.ftle_samples(10, seed=7, T_max=0.5, start=BLOCK)
    np.testing.assert_array_equal(f_tail, f_whole[BLOCK:])


def test_separation_histories_start_at_delta0_and_match_tangent_when_small():
    h = cs.separation_histories([cv.DELTA0, 1e-2], samples=5, time=2.0, seed=3)
    np.testing.assert_allclose(h["log_sep"][:, :, 0], np.log([[cv.DELTA0] * 5, [1e-2] * 5]))
    np.testing.assert_allclose(h["log_sep"][0] - np.log(cv.DELTA0), h["log_tangent"], atol=1e-3)
    assert np.abs(h["log_sep"][1, :, -1] - np.log(1e-2) - h["log_tangent"][:, -1]).max() > 1e-2
    assert h["t"][-1] == pytest.approx(2.0)


def test_tracer_paths_follow_the_kernel_tracer():
    from lagpair.model.flow import ou_series

    fp = FlowParams()
    amps = ou_series(np.random.default_rng(4), 120, fp.sigma, fp.decay, fp.noise)
    starts = np.array([[0.2, 0.7], [0.9, 0.1]])
    paths = cs.tracer_paths(amps, starts, fp)
    assert paths.shape == (121, 2, 2)
    np.testing.assert_array_equal(paths[0], starts)
    for j, (x0, y0) in enumerate(starts):
        state = np.array([x0, y0, 1.0, 0.0])
        ly.tangent_series(amps, ly.trajectory(fp, "heun", len(amps) - 1), state, 0, np.empty(0))
        np.testing.assert_allclose(paths[-1, j], state[:2], atol=1e-11)
