"""The Appendix-A Q-learner: kernel == reference, schedules, seeding, greedy policy, errors, a small learning run."""
import numpy as np
import pytest

from lagpair import learning
from lagpair.evaluation import evaluate
from lagpair.learning import (GAMMA, Q0, exploration_rate, greedy_policy, learn,
                              learn_reference, learning_rate, run_seed)
from lagpair.params import ControlParams
from lagpair.policies import naive, passive


def test_kernel_equals_reference_bit_for_bit():
    # two betas on shared flows, crossing a block boundary (BLOCK = 256) with the first block not full
    kernel = learn([0.0, 0.3], episodes=300, seed=5, run=2)
    ref = learn_reference([0.0, 0.3], episodes=300, seed=5, run=2)
    assert np.array_equal(kernel.Q, ref.Q)
    assert np.array_equal(kernel.visits, ref.visits)
    assert np.array_equal(kernel.R_lambda, ref.R_lambda)
    assert np.array_equal(kernel.R_E, ref.R_E)
    # the learner actually moved Q away from Q0 and explored several actions
    assert (kernel.Q != Q0).sum() > 50


def test_kernel_equals_reference_other_tau_and_q0():
    params = ControlParams(tau=0.5)  # 5.5 / 0.5 = 11 whole intervals
    kernel = learn(1.0, params, episodes=40, seed=1, q0=-3.0)
    ref = learn_reference(1.0, params, episodes=40, seed=1, q0=-3.0)
    assert np.array_equal(kernel.Q, ref.Q)


def test_schedules_formulas():
    tau = 0.3
    # both start at 5 / 200 = 0.025
    assert learning_rate(0, tau) == pytest.approx(0.025, rel=1e-14)
    assert exploration_rate(0, tau) == pytest.approx(0.025, rel=1e-14)
    n = np.array([0, 10, 1000, 10**6])
    expected = 5.0 / (200.0 ** (1 / 0.8) + tau * n) ** 0.8
    np.testing.assert_allclose(learning_rate(n, tau), expected, rtol=1e-14)
    # half of the start value when tau n = (2^(1/gamma) - 1) 200^(1/gamma)
    n_half = (2 ** (1 / GAMMA) - 1) * 200 ** (1 / GAMMA) / tau
    assert learning_rate(n_half, tau) == pytest.approx(0.0125, rel=1e-12)
    # large n: alpha ~ 5 (tau n)^(-gamma)
    assert learning_rate(1e12, tau) == pytest.approx(5 * (tau * 1e12) ** -0.8, rel=1e-6)


def _one_decision_maps(growth=2.0):
    # one decision interval; zero gradient (state 4*2 + 2 = 10), Phi = growth * I, Psi = 0
    G = np.zeros((1, 2, 2))
    Phi = growth * np.eye(2)[None]
    Psi = np.zeros((1, 2, 2))
    return G, Phi, Psi


def _episode(Q, visits, state_visits, uniforms, maps, beta=0.0, tau=0.3):
    from lagpair.actions import RELATIVE, SWIMMERS

    G, Phi, Psi = maps
    return learning.learn_episode(G, Phi, Psi, 0.0, Q, visits, state_visits, uniforms, beta, RELATIVE, SWIMMERS,
                                  np.array([30]), 0.01, 0.7, 2.8, 1.4, 5.5, tau, GAMMA, 5.0, 200.0 ** (1 / GAMMA))


def test_kernel_uses_alpha_and_epsilon_of_the_counts_before_the_decision():
    Q = np.full((16, 15), 1.0)
    visits = np.zeros((16, 15), dtype=np.int64)
    state_visits = np.zeros(16, dtype=np.int64)
    maps = _one_decision_maps()
    r = -np.log(2.0) / 5.5
    # greedy (u_explore >= 0.025): argmax of equal values is action 0; terminal update: target r alone
    R_l, R_E = _episode(Q, visits, state_visits, np.array([[0.9, 0.0]]), maps)
    assert R_l == pytest.approx(r) and R_E == 0.0
    assert Q[10, 0] == pytest.approx(1.0 + 0.025 * (r - 1.0), rel=1e-14)
    assert visits[10, 0] == 1 and state_visits[10] == 1 and visits.sum() == 1
    # second visit: alpha of n(s, a) = 1
    q_before = Q[10, 0]
    Q[10, 1:] = -5.0  # keep action 0 greedy
    _episode(Q, visits, state_visits, np.array([[0.9, 0.0]]), maps)
    assert Q[10, 0] == pytest.approx(q_before + float(learning_rate(1, 0.3)) * (r - q_before), rel=1e-14)
    # exploration: u_explore just below epsilon(n(s) = 2/15) explores, the random action is floor(15 u_action)
    eps = float(exploration_rate(2 / 15, 0.3))
    _episode(Q, visits, state_visits, np.array([[eps * 0.999, 0.5]]), maps)
    assert visits[10, 7] == 1
    # ... just above does not: the greedy action 0 again; and the swimming cost of action 7 entered R_E
    _episode(Q, visits, state_visits, np.array([[eps * 1.001, 0.5]]), maps)
    assert visits[10, 0] == 3


def test_played_rewards_equal_the_evaluated_ones_when_greedy():
    from lagpair.actions import RELATIVE, SWIMMERS
    from lagpair.linear import interval_maps, linear_episode
    from lagpair.sampling import block_generator, draw_realization

    p = ControlParams()
    fp, steps = p.flow, p.steps
    amps = np.empty((p.n_steps + 1, 4, 2))
    G, Phi, Psi = (np.empty((steps.size, 2, 2)) for _ in range(3))
    rng = block_generator(7, "learning", 0)
    for beta in (0.0, 0.5):
        x0, y0, theta = draw_realization(rng, fp.L, fp.sigma, fp.decay, fp.noise, amps)
        interval_maps(amps, fp.k, fp.dt, x0, y0, steps, G, Phi, Psi)
        Q = np.zeros((16, 15))
        Q[:, 2] = 10.0  # greedy = naive, and stays so: updates move Q by ~0.025 per visit
        visits = np.zeros((16, 15), dtype=np.int64)
        got = learning.learn_episode(G, Phi, Psi, theta, Q, visits, np.zeros(16, dtype=np.int64),
                                     np.full((steps.size, 2), 0.99), beta, RELATIVE, SWIMMERS, steps, fp.dt, p.f,
                                     p.c, p.lam_norm, p.T_max, p.tau, GAMMA, 5.0, 200.0 ** (1 / GAMMA))
        want = linear_episode(G, Phi, Psi, theta, naive(), RELATIVE, SWIMMERS, steps, fp.dt, p.f, p.c,
                              p.lam_norm, p.T_max)
        assert got == pytest.approx(want, rel=1e-13, abs=1e-15)
        assert visits[:, 2].sum() == steps.size


def test_greedy_policy():
    Q = np.zeros((16, 15))
    Q[3, 7] = 1.0
    Q[5, 2] = Q[5, 9] = 0.5  # tie: first maximum
    pol = greedy_policy(Q)
    assert pol.shape == (16,) and pol.dtype == np.int64
    assert pol[3] == 7 and pol[5] == 2 and pol[0] == 0
    stacked = greedy_policy(np.stack([Q, -Q]))
    assert stacked.shape == (2, 16) and stacked[1, 3] != 7
    with pytest.raises(ValueError, match="Q must have shape"):
        greedy_policy(np.zeros((16, 14)))


def test_reproducible_and_independent_of_companions():
    a = learn(0.3, episodes=600, seed=11, run=1)
    b = learn(0.3, episodes=600, seed=11, run=1)
    c = learn([0.0, 0.3, 1.0], episodes=600, seed=11, run=1)
    assert np.array_equal(a.Q, b.Q)
    assert np.array_equal(a.Q[0], c.Q[1])
    assert np.array_equal(a.R_lambda[0], c.R_lambda[1])
    other_run = learn(0.3, episodes=600, seed=11, run=2)
    assert not np.array_equal(a.R_lambda, other_run.R_lambda)
    assert run_seed(11, 1) != run_seed(11, 2) and run_seed(11, 1) != run_seed(12, 1)


def test_recorded_episode_rewards():
    run = learn(0.3, episodes=50, seed=2)
    # R_E of an episode sums -lambda tau_j N_a / T_max: within [-2 lambda, 0]
    assert np.all(run.R_E <= 0) and np.all(run.R_E >= -2 * 1.4 - 1e-12)
    np.testing.assert_array_equal(run.R_tot, run.R_lambda + 0.3 * run.R_E)
    assert run.episodes == 50 and run.policies.shape == (1, 16)


@pytest.mark.parametrize("kwargs, name", [
    ({"betas": -0.1}, "beta"),
    ({"betas": [0.0, -1.0]}, "beta"),
    ({"betas": float("nan")}, "beta"),
    ({"betas": 0.0, "episodes": 0}, "episodes"),
    ({"betas": 0.0, "episodes": 2.5}, "episodes"),
    ({"betas": 0.0, "q0": float("inf")}, "q0"),
    ({"betas": 0.0, "q0": float("nan")}, "q0"),
    ({"betas": 0.0, "seed": -1}, "seed"),
    ({"betas": 0.0, "run": -1}, "run"),
    ({"betas": 0.0, "gamma": 0.0}, "gamma"),
])
def test_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        learn(**kwargs)
    with pytest.raises(ValueError, match=name):
        learn_reference(**kwargs)


@pytest.mark.slow
def test_small_learning_run_improves_on_passive_and_nearly_matches_naive():
    # 16,000 episodes at tau = 0.3, beta = 0 (about 6 s), with the barely optimistic Q0 = 0, which drains
    # fastest (the default Q0 = 1 needs ~20,000 episodes more; chapter 6 compares them).  The greedy policy
    # must beat passive clearly and be no worse than naive beyond 3 paired standard errors (the paper's
    # learned policy beats naive by ~12% after 50,000 episodes; chapter 7 checks that claim at full length).
    run = learn(0.0, episodes=16_000, seed=0, q0=0.0)
    ev = evaluate(np.vstack([run.policies, naive(), passive()]), n_flows=4000, seed=123)
    d_passive, se_passive = ev.paired_difference(0, 2, beta=0.0)
    d_naive, se_naive = ev.paired_difference(0, 1, beta=0.0)
    assert d_passive > 4 * se_passive
    assert d_naive > -3 * se_naive
    # and learning happened: the last 2000 training episodes beat the first 2000
    first, last = run.R_tot[0, :2000], run.R_tot[0, -2000:]
    se = np.sqrt(first.var() / first.size + last.var() / last.size)
    assert last.mean() - first.mean() > 4 * se


def test_checkpoints_and_per_learner_q0():
    a = learn([0.0, 0.3], episodes=700, seed=2, checkpoints=[100, 256, 300, 700])
    b = learn([0.0, 0.3], episodes=300, seed=2)
    assert np.array_equal(a.extra["checkpoints"], [100, 256, 300, 700])
    assert np.array_equal(a.extra["checkpoint_policies"][2], b.policies)
    assert np.array_equal(a.extra["checkpoint_policies"][3], a.policies)
    assert np.array_equal(a.R_lambda[:, :300], b.R_lambda)
    # learners with the same beta and different Q0 share flows and exploration numbers
    c = learn([0.3, 0.3], episodes=300, seed=2, q0=[Q0, -1.0])
    assert np.array_equal(c.Q[0], b.Q[1])
    assert np.array_equal(c.q0, [Q0, -1.0])
    with pytest.raises(ValueError, match="q0"):
        learn([0.0, 0.3], episodes=10, q0=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="checkpoints"):
        learn(0.0, episodes=10, checkpoints=[11])


def test_module_constants_documented():
    assert learning.SCHEDULE_SCALE / learning.SCHEDULE_START == pytest.approx(0.025)
    assert np.isfinite(Q0) and GAMMA == pytest.approx(4 / 5)
