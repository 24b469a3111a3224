"""Evaluation of many policies on common random numbers (lagpair.control.evaluation)."""
import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.control import policies as P
from lagpair.control.evaluation import evaluate
from lagpair.model.params import ControlParams
from lagpair.model.sampling import BLOCK, block_generator

POLICIES = np.stack([P.naive(), P.passive(), P.heuristic((2, 2, 0, 0)), P.heuristic((0, 1, 2, 2))])


@pytest.fixture(scope="module")
def ev():
    return evaluate(POLICIES, n_flows=2 * BLOCK + 40, seed=7)


def test_shapes_and_bookkeeping(ev):
    assert ev.R_lambda.shape == ev.R_E.shape == (4, 2 * BLOCK + 40)
    assert ev.n_policies == 4 and ev.n_flows == 2 * BLOCK + 40
    assert ev.seed == 7 and ev.model == "linear"
    assert np.isfinite(ev.R_lambda).all()


def test_same_flows_for_every_policy(ev):
    # evaluating a policy alone, or in another company, or in another order, gives the same per-flow numbers
    alone = evaluate(POLICIES[2], n_flows=ev.n_flows, seed=7)
    np.testing.assert_array_equal(alone.R_lambda[0], ev.R_lambda[2])
    rev = evaluate(POLICIES[::-1], n_flows=ev.n_flows, seed=7)
    np.testing.assert_array_equal(rev.R_lambda[::-1], ev.R_lambda)
    np.testing.assert_array_equal(rev.R_E[::-1], ev.R_E)


def test_same_flows_for_both_models():
    # The two models draw identical realizations: at the default delta0 (conventions.DELTA0 = 1e-11) the
    # pair model follows the linear one flow by flow (median per-flow gap ~1e-6, set by round-off in
    # u(X_2) - u(X_1) at this separation; the curvature term |k| dX(t) is smaller), while other flows
    # differ by O(0.3).
    lin = evaluate(POLICIES[:2], n_flows=200, seed=3)
    assert ControlParams().delta0 == cv.DELTA0
    pair = evaluate(POLICIES[:2], n_flows=200, seed=3, model="pair")
    other = evaluate(POLICIES[:2], n_flows=200, seed=4)
    assert np.median(np.abs(pair.R_lambda - lin.R_lambda)) < 1e-5
    assert np.median(np.abs(other.R_lambda - lin.R_lambda)) > 0.05


def test_split_at_block_boundaries_is_identical(ev):
    a = evaluate(POLICIES, n_flows=BLOCK, seed=7)
    b = evaluate(POLICIES, n_flows=BLOCK + 40, seed=7, start=BLOCK)
    np.testing.assert_array_equal(np.concatenate([a.R_lambda, b.R_lambda], axis=1), ev.R_lambda)
    np.testing.assert_array_equal(np.concatenate([a.R_E, b.R_E], axis=1), ev.R_E)
    # a shorter run is a prefix of a longer one
    c = evaluate(POLICIES, n_flows=100, seed=7)
    np.testing.assert_array_equal(c.R_lambda, ev.R_lambda[:, :100])


def test_seeds_and_streams_differ(ev):
    other = evaluate(POLICIES[1], n_flows=50, seed=8)
    assert not np.allclose(other.R_lambda[0], ev.R_lambda[1, :50])
    learning = evaluate(POLICIES[1], n_flows=50, seed=7, stream="learning")
    assert not np.allclose(learning.R_lambda[0], ev.R_lambda[1, :50])


def test_means_stderrs_and_paired_differences(ev):
    m, s = ev.mean("R_lambda")
    x = ev.R_lambda
    np.testing.assert_allclose(m, x.mean(axis=1))
    np.testing.assert_allclose(s, x.std(axis=1, ddof=1) / np.sqrt(x.shape[1]))
    d, sd = ev.paired_difference(0, 1, what="R_lambda")
    assert d == pytest.approx((x[0] - x[1]).mean())
    assert sd == pytest.approx((x[0] - x[1]).std(ddof=1) / np.sqrt(x.shape[1]))
    # common random numbers: the paired stderr is below the unpaired one (positive correlation between policies)
    assert sd < np.hypot(s[0], s[1])
    beta = 0.3
    mt, st = ev.mean("R_tot", beta)
    np.testing.assert_allclose(mt, m + beta * ev.mean("R_E")[0])
    dt_, _ = ev.paired_difference(2, 3, beta=beta)
    assert dt_ == pytest.approx((ev.R_tot(beta)[2] - ev.R_tot(beta)[3]).mean())
    summary = ev.summary(1, beta=beta)
    assert summary["R_E"] == 0.0 and summary["R_lambda"] == pytest.approx(m[1])
    assert set(summary) == {"R_lambda", "R_lambda_stderr", "R_E", "R_E_stderr", "beta", "R_tot", "R_tot_stderr"}


def test_naive_beats_passive_on_R_lambda(ev):
    d, sd = ev.paired_difference(0, 1, what="R_lambda")
    assert d > 5 * sd


@pytest.mark.parametrize("kwargs,name", [
    (dict(tau=0.0), "tau"), (dict(tau=-0.3), "tau"), (dict(tau=0.305), "tau"),
    (dict(c=0.0), "c"), (dict(c=-1.0), "c"), (dict(f=-0.7), "f"),
])
def test_parameter_errors(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}: must"):
        evaluate(P.naive(), ControlParams(**kwargs), n_flows=10)


@pytest.mark.parametrize("policy,match", [
    (np.zeros(15, dtype=int), "table of 16 actions"),
    (np.zeros((2, 17), dtype=int), "table of 16 actions"),
    (np.full(16, 15), "unknown action 15"),
    (np.full(16, -1), "unknown action -1"),
    (np.full(16, 0.5), "integer action indices"),
    (np.zeros((2, 2, 16), dtype=int), "shape"),
])
def test_policy_errors(policy, match):
    with pytest.raises(ValueError, match=match):
        evaluate(policy, n_flows=10)


@pytest.mark.parametrize("kwargs,name", [
    (dict(n_flows=0), "n_flows"), (dict(seed=-1), "seed"), (dict(model="exact"), "model"),
    (dict(start=10), "start"), (dict(stream="nonsense"), "stream"), (dict(params="tau=0.3"), "params"),
])
def test_other_errors(kwargs, name):
    with pytest.raises(ValueError, match=name):
        evaluate(P.naive(), **{"n_flows": 10, **kwargs})


def test_unknown_stream_is_a_value_error():
    # regression: an unknown stream name used to raise KeyError from the STREAMS lookup
    with pytest.raises(ValueError, match="stream: must be one of"):
        block_generator(0, "nonsense", 0)
    with pytest.raises(ValueError, match="stream"):
        block_generator(0, -1, 0)


def test_f_zero_is_passive_motion():
    ev0 = evaluate(np.stack([P.naive(), P.passive()]), ControlParams(f=0.0), n_flows=30, seed=1)
    np.testing.assert_allclose(ev0.R_lambda[0], ev0.R_lambda[1], rtol=1e-12)
    np.testing.assert_allclose(ev0.R_E[0], -2 * 1.4, rtol=1e-13)  # swimming at f = 0 still counts N_a


def test_beta_must_be_finite(ev):
    with pytest.raises(ValueError, match="beta"):
        ev.R_tot(np.nan)
    with pytest.raises(ValueError, match="what"):
        ev.mean("R_x")
