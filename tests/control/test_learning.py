"""The Appendix-A Q-learner: kernel == reference, schedules, seeding, greedy policy, errors, a small learning run."""
import numpy as np
import pytest

from lagpair.control import learning
from lagpair.control.evaluation import evaluate
from lagpair.model.actions import SWIMMERS
from lagpair.control.learning import (Q0, SCHEDULE_EXPONENT, Learners, exploration_rate, greedy_policy, learn,
                                      learn_flow, learn_reference, learning_rate, run_seed, schedule_tables)
from lagpair.model.linear import allocate_realizations, realize
from lagpair.model.params import ControlParams
from lagpair.control.policies import naive, passive
from lagpair.model.sampling import block_generator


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
    n_half = (2 ** (1 / SCHEDULE_EXPONENT) - 1) * 200 ** (1 / SCHEDULE_EXPONENT) / tau
    assert learning_rate(n_half, tau) == pytest.approx(0.0125, rel=1e-12)
    # large n: alpha ~ 5 (tau n)^(-gamma)
    assert learning_rate(1e12, tau) == pytest.approx(5 * (tau * 1e12) ** -0.8, rel=1e-6)


# per-learner scratch of learning.Learners, by field name (what learn() allocates for B learners)
_SCRATCH = {"R": ((2,), float), "state": ((), np.int64), "greedy": ((), np.int64), "totals": ((2,), float),
            "action": ((), np.int64), "moved": ((2,), float), "ratio": ((), float), "growth": ((), float),
            "scratch": ((), np.int64)}


def _learners(Q, visits, state_visits, betas, uniforms, tau=0.3, n_max=1000):
    """A :class:`Learners` bundle around the given tables (B learners), built as ``learn()`` builds it."""
    B = Q.shape[0]
    alpha_table, eps_table = schedule_tables(n_max, tau, SCHEDULE_EXPONENT)
    given = dict(Q=Q, visits=visits, state_visits=state_visits, betas=np.asarray(betas, dtype=float),
                 alpha_table=alpha_table, eps_table=eps_table, uniforms=uniforms)
    fields = {}
    for name in Learners._fields:
        if name in given:
            fields[name] = given[name]
        else:
            shape, dtype = _SCRATCH[name]
            fields[name] = np.empty((B,) + shape, dtype=dtype)
    return Learners(**fields)


def _one_decision(growth=2.0):
    """A one-decision Model (one interval of 30 steps, T_max = 5.5) and its hand-made maps.

    Zero gradient (state 4 * 2 + 2 = 10 at both ends), Phi = growth * I, Psi = 0: the pair grows by
    ``growth`` whatever the action.  Layouts of lagpair.model.linear: G (J + 1, 4), Phi, Psi (J, 4).
    """
    model = ControlParams().model()._replace(steps=np.array([30]))
    G = np.zeros((2, 4))
    Phi = growth * np.array([[1.0, 0.0, 0.0, 1.0]])
    Psi = np.zeros((1, 4))
    return model, G, Phi, Psi


def _episode(lr, uniforms, maps):
    """One episode of the (single) learner of ``lr`` on the one-decision maps; returns (R_lambda, R_E)."""
    model, G, Phi, Psi = maps
    lr.uniforms[0, 0] = uniforms
    out_lambda, out_E = np.empty((1, 1)), np.empty((1, 1))
    learn_flow(model, G, Phi, Psi, 0.0, lr, 0, out_lambda, out_E, 0)
    return out_lambda[0, 0], out_E[0, 0]


def test_kernel_uses_alpha_and_epsilon_of_the_counts_before_the_decision():
    lr = _learners(np.full((1, 16, 15), 1.0), np.zeros((1, 16, 15), dtype=np.int64), np.zeros((1, 16), dtype=np.int64),
                   [0.0], np.empty((1, 1, 1, 2)))
    Q, visits, state_visits = lr.Q[0], lr.visits[0], lr.state_visits[0]
    maps = _one_decision()
    r = -np.log(2.0) / 5.5
    # greedy (u_explore >= 0.025): argmax of equal values is action 0; terminal update: target r alone
    R_l, R_E = _episode(lr, np.array([[0.9, 0.0]]), maps)
    assert R_l == pytest.approx(r) and R_E == 0.0
    assert Q[10, 0] == pytest.approx(1.0 + 0.025 * (r - 1.0), rel=1e-14)
    assert visits[10, 0] == 1 and state_visits[10] == 1 and visits.sum() == 1
    # second visit: alpha of n(s, a) = 1
    q_before = Q[10, 0]
    Q[10, 1:] = -5.0  # keep action 0 greedy
    _episode(lr, np.array([[0.9, 0.0]]), maps)
    assert Q[10, 0] == pytest.approx(q_before + float(learning_rate(1, 0.3)) * (r - q_before), rel=1e-14)
    # exploration: u_explore just below epsilon(n(s) = 2/15) explores, the random action is floor(15 u_action)
    eps = float(exploration_rate(2 / 15, 0.3))
    _, R_E = _episode(lr, np.array([[eps * 0.999, 0.5]]), maps)
    assert visits[10, 7] == 1
    # ... and the swimming cost of action 7 entered R_E: -lambda tau N_a / T_max (Eq. rE)
    assert R_E == pytest.approx(-1.4 * 0.3 * SWIMMERS[7] / 5.5, rel=1e-14) and SWIMMERS[7] > 0
    # ... just above does not: the greedy action 0 again
    _episode(lr, np.array([[eps * 1.001, 0.5]]), maps)
    assert visits[10, 0] == 3


def test_played_rewards_equal_the_evaluated_ones_when_greedy():
    # flows 0 and 1 of (seed 7, stream "learning"), one per beta, as evaluate() sees them
    p = ControlParams()
    model = p.model()
    J = p.n_decisions
    re = allocate_realizations(model, lanes=1)
    rng = block_generator(7, "learning", 0)
    want = evaluate(naive(), p, n_flows=2, seed=7, stream="learning")
    for v, beta in enumerate((0.0, 0.5)):
        realize(rng, model, re, 1)
        Q = np.zeros((1, 16, 15))
        Q[0, :, 2] = 10.0  # greedy = naive, and stays so: updates move Q by ~0.025 per visit
        lr = _learners(Q, np.zeros((1, 16, 15), dtype=np.int64), np.zeros((1, 16), dtype=np.int64), [beta],
                       np.full((1, 1, J, 2), 0.99))
        out_lambda, out_E = np.empty((1, 1)), np.empty((1, 1))
        learn_flow(model, re.G[0], re.Phi[0], re.Psi[0], re.theta[0], lr, 0, out_lambda, out_E, 0)
        # the learner sums r_lambda decision by decision, the evaluation reads R_lambda off the final length
        # (Eq. totalRlambda): equal to round-off
        assert out_lambda[0, 0] == pytest.approx(want.R_lambda[0, v], rel=1e-13, abs=1e-15)
        assert out_E[0, 0] == pytest.approx(want.R_E[0, v], rel=1e-13, abs=1e-15)
        assert lr.visits[0, :, 2].sum() == J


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
    ({"betas": 0.0, "schedule_exponent": 0.0}, "schedule_exponent"),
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
    assert np.isfinite(Q0) and SCHEDULE_EXPONENT == pytest.approx(4 / 5)
    assert not hasattr(learning, "GAMMA")  # renamed: the schedule exponent is not a discount factor


def test_coding_bad_input_one_line():
    with pytest.raises(ValueError, match=r"^coding: must be 'table' with observation 'paper' \('coarse' needs a "
                                         r"richer observation: fine, vorticity, prev_action, change\), got 'coarse'$"):
        learn(0.0, ControlParams(), episodes=2, coding="coarse")
    with pytest.raises(ValueError, match=r"^coding: must be one of table, coarse, got 'tiles'$"):
        learn(0.0, ControlParams(observation="fine"), episodes=2, coding="tiles")
    from lagpair.study.config import StudyConfig

    with pytest.raises(ValueError, match=r"^coding: must be 'table' with observation 'paper'"):
        StudyConfig(coding="coarse")
    assert StudyConfig(coding="coarse", observation="change").coding == "coarse"


def test_the_core_learns_the_paper_table_only_and_names_the_layer_of_the_others():
    # the core's table of kernels holds the paper's learner; the others are added by lagpair.extensions, which
    # the core never imports (run where it is not loaded: a fresh interpreter)
    import subprocess
    import sys

    code = ("import sys\n"
            "from lagpair.control.learning import LEARNING_KERNELS, learn\n"
            "from lagpair.model.params import ControlParams\n"
            "print(sorted(LEARNING_KERNELS), 'lagpair.extensions' in sys.modules)\n"
            "try:\n"
            "    learn(0.0, ControlParams(observation='fine'), episodes=2)\n"
            "except ValueError as e:\n"
            "    print(e)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    kernels, message = proc.stdout.strip().splitlines()
    assert kernels == "[('paper', 'table')] False"
    assert message.startswith("observation: with coding 'table' is an extension of the paper's model: learn it "
                              "with lagpair.extensions.learn")
    assert message.endswith("got 'fine'")
