"""The tau -> 0 analysis of lagpair.chaos.theory: time budget kernel, Sec. 4.2 identities (line fits: test_stats.py)."""
import numpy as np
import pytest

from lagpair.control import policies
from lagpair.conventions import F_SWIM, LAMBDA_NORM, T_MAX
from lagpair.control.evaluation import evaluate
from lagpair.model.params import ControlParams
from lagpair.chaos.theory import (
    R_E_from_times,
    R_tot_linear,
    beta_c,
    direction_memory,
    lambda_c_estimate,
    linear_law,
    swimming_efficiency,
    time_budget,
    time_budget_reference,
)

# a few heuristics, the baselines and two policies with transverse actions (N_a from the 15 joint actions)
POLICIES = np.vstack([
    policies.all_heuristics()[[0, 13, 40, 54, 80]],
    np.arange(16) % 15,
    (np.arange(16) * 7 + 3) % 15,
])


@pytest.mark.parametrize("tau", [0.01, 0.3, 1.0])
def test_kernel_equals_reference(tau):
    params = ControlParams(tau=tau)
    fast = time_budget(POLICIES, params, n_flows=4, seed=5)
    slow = time_budget_reference(POLICIES, params, n_flows=4, seed=5)
    # the NumPy interval maps differ from the kernel by round-off, amplified by the chaotic growth
    np.testing.assert_allclose(fast.R_lambda, slow.R_lambda, rtol=0, atol=1e-8)
    np.testing.assert_allclose(fast.R_E, slow.R_E, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.T, slow.T, rtol=0, atol=1e-12)


@pytest.mark.parametrize("tau", [0.01, 0.3, 1.0])
def test_rewards_equal_evaluate_on_the_same_flows(tau):
    params = ControlParams(tau=tau)
    tb = time_budget(POLICIES, params, n_flows=300, seed=2)  # spans two blocks of 256
    ev = evaluate(POLICIES, params, n_flows=300, seed=2)
    np.testing.assert_array_equal(tb.R_lambda, ev.R_lambda)
    np.testing.assert_array_equal(tb.R_E, ev.R_E)


@pytest.mark.parametrize("tau", [0.01, 0.3, 1.0])
def test_times_sum_to_T_max_and_R_E_identity_is_exact(tau):
    params = ControlParams(tau=tau)
    tb = time_budget(POLICIES, params, n_flows=64, seed=1)
    np.testing.assert_allclose(tb.T.sum(axis=-1), T_MAX, rtol=0, atol=1e-11)
    assert np.all(tb.T >= 0)
    # Sec. 4.2: R_E = -(lam_norm / T_max)(2 T_2 + T_1), per episode, for every tau
    np.testing.assert_allclose(R_E_from_times(tb.T[..., 1], tb.T[..., 2], LAMBDA_NORM, T_MAX), tb.R_E,
                               rtol=0, atol=1e-12)
    # baselines: passive never swims, naive always with two
    np.testing.assert_allclose(tb.T[0, :, 0], T_MAX, atol=1e-11)
    np.testing.assert_allclose(tb.T[4, :, 2], T_MAX, atol=1e-11)
    mean, se = tb.mean_times()
    assert mean.shape == se.shape == (len(POLICIES), 3)


def test_formulas():
    lam, f = 1.42, F_SWIM
    assert beta_c(f, LAMBDA_NORM) == pytest.approx(0.5)
    # naive: T_2 = T_max -> lambda_c = lam - 2 f ; one agent all the time -> lam - f (the corrected sign)
    assert lambda_c_estimate(0.0, T_MAX, lam, f, T_MAX) == pytest.approx(lam - 2 * f)
    assert lambda_c_estimate(T_MAX, 0.0, lam, f, T_MAX) == pytest.approx(lam - f)
    T1, T2 = np.array([0.5, 2.0, 1.0]), np.array([3.0, 0.0, 4.0])
    R_E = R_E_from_times(T1, T2, LAMBDA_NORM, T_MAX)
    # the linear law is the lambda_c estimate rewritten with R_E
    np.testing.assert_allclose(linear_law(R_E, lam, f, LAMBDA_NORM), -lambda_c_estimate(T1, T2, lam, f, T_MAX))
    # R_tot at beta_c is -lam whatever the policy
    np.testing.assert_allclose(R_tot_linear(R_E, beta_c(f, LAMBDA_NORM), lam, f, LAMBDA_NORM), -lam)
    with pytest.raises(ValueError, match="lam_norm"):
        beta_c(f, 0.0)
    with pytest.raises(ValueError, match="f: must"):
        lambda_c_estimate(0.0, 1.0, lam, -0.1, T_MAX)


def test_swimming_efficiency_is_one_on_the_line():
    ev = evaluate(policies.all_heuristics()[[0, 40, 80]], ControlParams(tau=0.01), n_flows=512, seed=0)
    for i in (1, 2):
        eta, se = swimming_efficiency(ev, i, passive_index=0)
        # at tau = dt the law holds up to an O(dt) bias (about 1 %, chapter 5) and the noise
        assert abs(eta - 1) < 0.02 + 4 * se
        assert se < 0.02
    with pytest.raises(ValueError, match="never swims"):
        swimming_efficiency(ev, 0, passive_index=0)


def test_direction_memory():
    mem = direction_memory(n_flows=32, s_max=0.5, seed=0)
    assert mem.lags.shape == mem.alignment.shape == mem.push.shape == (51,)
    assert mem.alignment[0] == pytest.approx(1.0) and mem.push[0] == pytest.approx(1.0)
    assert np.all(np.abs(mem.alignment) <= 1 + 1e-12)
    # the separation turns away: the memory at s = 0.5 is well below 1 (many stderrs)
    assert mem.push[-1] + 4 * mem.push_err[-1] < 0.9
    assert mem.predicted_efficiency(0.01) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="tau"):
        mem.predicted_efficiency(0.6)
    with pytest.raises(ValueError, match="s_max"):
        direction_memory(n_flows=4, s_max=6.0)


def test_bad_input():
    with pytest.raises(ValueError, match="n_flows"):
        time_budget(POLICIES, ControlParams(), n_flows=0)
    with pytest.raises(ValueError, match="seed"):
        time_budget(POLICIES, ControlParams(), n_flows=2, seed=-1)
    with pytest.raises(ValueError, match="unknown action"):
        time_budget(np.full(16, 15), ControlParams(), n_flows=2)
    with pytest.raises(ValueError, match="params"):
        time_budget(POLICIES, params=0.3, n_flows=2)
