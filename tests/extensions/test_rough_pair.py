"""The controlled rough pair: lagpair.extensions.rough_pair (Eqs. rough-dv, rough-control, rough-states,
rough-rlambda, rough-rE)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtr

from lagpair import conventions as cv
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, all_heuristics, naive, passive
from lagpair.extensions import rough as R
from lagpair.extensions import rough_pair as RP
from lagpair.model.actions import N_ACTIONS
from lagpair.model.sampling import BLOCK, block_generator

#: A small flow and short episodes: the checks of the dynamics, not of the physics' numbers.
SMALL = RP.PairControl(flow=R.RoughParams(n_shells=4), tau=0.7, T_max=2.5)


def _random_policy(seed):
    return np.random.default_rng(seed).integers(0, N_ACTIONS, 16)


def _kernel(control, policy, seed, count):
    """``count`` episodes of ``policy`` from one generator, straight from the kernel."""
    args, durations, times = RP._kernel_args(control)
    out = [np.empty(count), np.empty(count), np.empty(count), np.full(count, -1, dtype=np.int64),
           np.empty(count, dtype=np.int64), np.empty(count, dtype=np.int64), np.zeros(16, dtype=np.int64)]
    sigma = args[6]
    scratch = (np.empty(sigma.shape + (2,)), np.empty(sigma.shape + (2,)), np.empty(sigma.shape[0]))
    RP.episodes_kernel(np.random.default_rng(seed), count, *args, np.asarray(policy, dtype=np.int64),
                       np.ascontiguousarray(RP.RELATIVE, dtype=float),
                       np.ascontiguousarray(RP.AGENT_DIRECTIONS[:, 0], dtype=float), np.asarray(RP.SWIMMERS, dtype=np.int64),
                       control.f, control.c, control.lam, control.T_max, durations, times,
                       RP.PROTOCOL_CODES[control.protocol], control.max_steps, *out, *scratch)
    return out


@pytest.mark.parametrize("protocol, frame", [(p, "pair") for p in cv.ROUGH_PAIR_PROTOCOLS] + [("fixed", "lab")])
def test_kernel_equals_reference(protocol, frame):
    """The same draws, states, actions and steps; returns and separations to round-off."""
    control = SMALL.replace(protocol=protocol, f=0.4, frame=frame)
    policy = _random_policy(3)
    R_lambda, R_E, r_final, first, steps, cut, visits = _kernel(control, policy, 5, 3)
    rng = np.random.default_rng(5)
    ref_visits = np.zeros(16, dtype=np.int64)
    for i in range(3):
        rl, re, rf, s0, n, v = RP.episode_reference(rng, control, policy)
        assert first[i] == s0 and steps[i] == n and cut[i] == 0
        np.testing.assert_allclose([R_lambda[i], R_E[i], r_final[i]], [rl, re, rf], rtol=1e-9, atol=1e-13)
        ref_visits += v
    assert np.array_equal(visits, ref_visits)
    assert np.count_nonzero(visits) > 1  # the policy met several states: the test sees the decisions
    assert np.any(R_E < 0)  # and some of its actions swim


@pytest.mark.parametrize("protocol", cv.ROUGH_PAIR_PROTOCOLS)
def test_results_do_not_depend_on_the_split_into_blocks(protocol):
    control = SMALL.replace(protocol=protocol)
    policies = np.stack([naive(), _random_policy(1)])
    whole = RP.evaluate(policies, control, BLOCK + 20, seed=7)
    first = RP.evaluate(policies, control, BLOCK, seed=7)
    rest = RP.evaluate(policies, control, 20, seed=7, start=BLOCK)
    for name in ("R_lambda", "R_E", "r_final", "first_state", "steps", "cut"):
        joined = np.concatenate([getattr(first, name), getattr(rest, name)], axis=1)
        assert np.array_equal(getattr(whole, name), joined), name
    assert np.array_equal(whole.visits, first.visits + rest.visits)


def test_without_swimming_the_pair_is_the_uncontrolled_rough_pair():
    """f = 0, protocol "fixed": the separations at the decision times are rough.window_pair_kernel's, bit for bit,
    on the same block's flows, for any policy (its actions still cost swimmer time, Eq. rough-rE)."""
    control = SMALL.replace(f=0.0, protocol="fixed")
    n = 6
    ev = RP.evaluate(_random_policy(2), control, n, seed=4)
    (L, k0, _, _, _, k, sigma, tau, dt_shell, below, delta0, frame), _, times = RP._kernel_args(control)
    rng = block_generator(4, cv.ROUGH_STREAM, 0)
    A, A1, last = np.empty(sigma.shape + (2,)), np.empty(sigma.shape + (2,)), np.empty(sigma.shape[0])
    for i in range(n):
        r2 = np.empty(times.size - 1)
        steps = R.window_pair_kernel(rng, L, k0, k, sigma, tau, dt_shell, below, frame, delta0, times[-1],
                                     np.empty(0), times[1:], np.empty(0), r2, A, A1, last)
        r = np.concatenate([[delta0], np.sqrt(r2)])
        assert ev.steps[0, i] == steps
        assert ev.r_final[0, i] == r[-1]
        np.testing.assert_allclose(ev.R_lambda[0, i], -np.log(r[1:] / r[:-1]).sum() / control.T_max, rtol=1e-12)
        np.testing.assert_allclose(ev.R_lambda[0, i], -math.log(r[-1] / delta0) / control.T_max, rtol=1e-9)


def _level_probabilities(control, component):
    """P(level 0..3) of sigma_par (component 0) or sigma_perp (1) at the first decision (Eq. rough-states).

    Given the direction e of R(0), the window's velocity difference is a sum of independent Gaussian modes:
    each w = A_r sin(k.x) + A_i cos(k.x) differs across R by a normal of variance 2 sigma^2 (1 - cos(k.R)),
    and moves u by (-k_y, k_x) w; averaged over e on a fine uniform grid.
    """
    flow = control.flow
    r = control.delta0
    n_hi = min(flow.n_shells - 1, int(round(math.log2(1.0 / (flow.k0 * r)))) + control.window)
    k, s2 = flow.k[:n_hi + 1].reshape(-1, 2), flow.sigma[:n_hi + 1].reshape(-1) ** 2
    phi = (np.arange(3600) + 0.5) * 2.0 * np.pi / 3600
    e = np.stack([np.cos(phi), np.sin(phi)], -1)
    axis = e if component == 0 else np.stack([-e[:, 1], e[:, 0]], -1)
    k_perp = np.stack([-k[:, 1], k[:, 0]], -1)
    var = (2.0 * s2 * (1.0 - np.cos(r * e @ k.T)) * (axis @ k_perp.T) ** 2).sum(-1)
    cut = control.c * float(control.velocity_scale(r))
    below = ndtr(-cut / np.sqrt(var)).mean()
    return np.array([below, 0.5 - below, 0.5 - below, below])


def test_first_states_against_their_gaussian_frequencies():
    """The levels of sigma_par and sigma_perp at the first decision within 4 binomial stderr of the Gaussian
    field's; the states (l_par, l_perp) and (3 - l_par, 3 - l_perp) are equally frequent (R -> -R)."""
    control = RP.PairControl(tau=0.05, T_max=0.05)
    n = 4096
    first = RP.evaluate(passive(), control, n, seed=2).first_state[0]
    counts = np.bincount(first, minlength=16).reshape(4, 4)
    for component, observed in ((0, counts.sum(1)), (1, counts.sum(0))):
        p = _level_probabilities(control, component)
        assert np.all(np.abs(observed / n - p) < 4.0 * np.sqrt(p * (1 - p) / n)), (component, observed / n, p)
    pairs = counts.ravel()[:8] - counts.ravel()[::-1][:8]
    totals = counts.ravel()[:8] + counts.ravel()[::-1][:8]
    assert np.all(np.abs(pairs) <= 4.0 * np.sqrt(np.maximum(totals, 1)))


@settings(max_examples=60, deadline=None)
@given(log_r=st.floats(-14.0, 3.0), n_shells=st.integers(1, 16))
def test_velocity_scale_kernel_equals_numpy_and_is_continuous(log_r, n_shells):
    """delta v(r) of Eq. (rough-dv): the numba helper equals the NumPy one; positive, increasing, continuous at
    the range's ends (the eddy time constant outside the range)."""
    control = RP.PairControl(flow=R.RoughParams(n_shells=n_shells))
    args = (control.flow.k0, control.flow.u_rms, control.r_min, control.r_max)
    r = 10.0**log_r
    dv = RP.velocity_scale.py_func(r, *args)
    np.testing.assert_allclose(dv, control.velocity_scale(r), rtol=1e-14)
    assert dv > 0 and RP.velocity_scale.py_func(1.001 * r, *args) > dv
    for edge in (control.r_min, control.r_max):
        np.testing.assert_allclose(RP.velocity_scale.py_func(edge * (1 - 1e-12), *args),
                                   RP.velocity_scale.py_func(edge * (1 + 1e-12), *args), rtol=1e-9)


def test_one_shell_is_the_papers_problem_in_eddy_units():
    """One shell: delta v(r) / r = k_0 u_rms = 1 / t_0 at every r, so the cut, the speed and the costs are the
    paper's (ROUGH_PAIR_EDDY_UNIT)."""
    control = RP.PairControl(flow=R.RoughParams(n_shells=1))
    for r in (1e-6, 1e-2, 0.5):
        rate = control.velocity_scale(r) / r
        np.testing.assert_allclose(control.c * rate, cv.C_STATE, rtol=1e-12)
        np.testing.assert_allclose(control.f * rate, cv.F_SWIM, rtol=1e-12)
        np.testing.assert_allclose(control.lam * rate, cv.LAMBDA_NORM, rtol=1e-12)
        np.testing.assert_allclose(control.tau / rate, cv.TAU, rtol=1e-12)


def test_the_rewards_are_the_papers_sums():
    """Naive swims both agents at every decision: R_E = -2 lambda T_max / T_max in the proportional protocol;
    passive never swims; R_lambda of the proportional protocol is -ln(r_final / delta0) / T_max."""
    ev = RP.evaluate(np.stack([naive(), passive()]), SMALL, 8, seed=3)
    np.testing.assert_allclose(ev.R_E[0], -2.0 * SMALL.lam, rtol=1e-12)
    assert np.all(ev.R_E[1] == 0.0)
    np.testing.assert_allclose(ev.R_lambda, -np.log(ev.r_final / SMALL.delta0) / SMALL.T_max, rtol=1e-9)
    np.testing.assert_allclose(ev.visits.sum(1), 8 * RP.decision_durations(SMALL.tau, SMALL.T_max).size)


@pytest.mark.parametrize("field, value, name", [
    ("f", -0.1, "f"), ("c", 0.0, "c"), ("lam", -1.0, "lam"), ("tau", 0.0, "tau"), ("T_max", math.nan, "T_max"),
    ("tau", 3.0, "tau"), ("protocol", "adaptive", "protocol"), ("delta0", 0.0, "delta0"),
    ("delta0", 2.0, "delta0"), ("window", -1, "window"), ("max_steps", 0, "max_steps"), ("flow", 12, "flow"),
    ("frame", "midpoint", "frame"),
])
def test_bad_parameters_are_refused_by_name(field, value, name):
    with pytest.raises(ValueError, match=name):
        SMALL.replace(**{field: value})


@pytest.mark.parametrize("kwargs, name", [
    (dict(policies=np.full(16, 15)), "polic"), (dict(policies=np.zeros(15, dtype=int)), "polic"),
    (dict(n_episodes=0), "n_episodes"), (dict(seed=-1), "seed"), (dict(start=3), "start"),
    (dict(control="paper"), "control"),
])
def test_bad_evaluation_input_is_refused_by_name(kwargs, name):
    args = dict(policies=naive(), control=SMALL, n_episodes=4, seed=0) | kwargs
    with pytest.raises(ValueError, match=name):
        RP.evaluate(**args)


def test_max_steps_cuts_an_episode_and_says_so():
    ev = RP.evaluate(naive(), SMALL.replace(max_steps=5), 3, seed=0)
    assert np.all(ev.cut == 1) and np.all(ev.steps == 5)


@pytest.mark.slow
def test_naive_keeps_the_pair_closer_than_passive():
    """<R_lambda> of naive above passive's by more than 4 stderr of the difference (independent samples)."""
    ev = RP.evaluate(all_heuristics()[[PASSIVE_ROW, NAIVE_ROW]], RP.PairControl(), 1024, seed=1)
    (mp, mn), (sp, sn) = ev.mean("R_lambda")
    assert mn - mp > 4.0 * math.hypot(sp, sn)


@pytest.mark.slow
def test_one_shell_in_the_lab_frame_is_the_smooth_problem():
    """One shell, the lab frame, the "fixed" protocol, the paper's delta0, tau and T_max: <R_lambda> and <R_E>
    of naive, passive and a policy that reads the states are the two-particle model's
    (:mod:`lagpair.model.pair`) times t_0 (the rewards are per eddy time), within 3 stderr of the difference
    (independent samples: other streams)."""
    from lagpair.control.evaluation import evaluate
    from lagpair.model.params import ControlParams

    t0 = cv.ROUGH_PAIR_EDDY_UNIT
    policies = np.stack([naive(), passive(), _random_policy(11)])
    params = ControlParams()
    smooth = evaluate(policies, params, 512, seed=1, model="pair")
    control = RP.PairControl(flow=R.RoughParams(n_shells=1), frame="lab", protocol="fixed", delta0=params.delta0,
                             T_max=cv.T_MAX / t0)
    rough = RP.evaluate(policies, control, 512, seed=1)
    for name in ("R_lambda", "R_E"):
        (m, s), (mr, sr) = smooth.mean(name), rough.mean(name)
        se = np.hypot(s, sr / t0) + 1e-12 * np.abs(m)  # naive's and passive's R_E are exact
        assert np.all(np.abs(mr / t0 - m) <= 3.0 * se), (name, m, mr / t0, se)


@pytest.mark.slow
def test_passive_pairs_follow_the_rough_flows_separation():
    """f = 0: <ln(r / delta0)> and <r^2> at the horizon of the "fixed" protocol equal those of
    rough.pair_samples (the window kernel the rough flow's laws were measured with) on another seed, within 3
    stderr of the difference; and the proportional protocol's passive pair grows by the measured 0.28 +- 0.01
    e-folds per eddy time of its separation (``conventions.ROUGH_PAIR_T_MAX``), within 3 stderr."""
    from lagpair.control.stats import mean_stderr

    control = RP.PairControl(f=0.0, protocol="fixed")
    T = float(control.T_max * control.eddy_time(control.delta0))
    ev = RP.evaluate(passive(), control, 256, seed=1)
    pairs = R.pair_samples(control.flow, 256, 2, delta0=control.delta0, t_max=T, record_times=[T],
                           window=control.window)
    log_a, log_b = np.log(ev.r_final[0] / control.delta0), 0.5 * np.log(pairs.r2[:, 0] / control.delta0**2)
    for a, b in ((log_a, log_b), (np.exp(2 * log_a), np.exp(2 * log_b))):
        (ma, sa), (mb, sb) = mean_stderr(a), mean_stderr(b)
        assert abs(ma - mb) < 3.0 * math.hypot(sa, sb), (ma, mb)
    m, s = RP.evaluate(passive(), RP.PairControl(), 256, seed=3).mean("R_lambda")
    assert abs(-m[0] - 0.28) < 3.0 * math.hypot(s[0], 0.01), m
