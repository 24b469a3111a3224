"""Coarse coding (conventions.CODING): one update worked by hand, the kernel against the plain reference learner,
the coding's one error line."""
import numpy as np
import pytest

from lagpair._runtime.jit import jit
from lagpair.control.learning import SCHEDULE_EXPONENT, Learners, learn_flow_with, learning_rate, schedule_tables
from lagpair.extensions import learn
from lagpair.extensions.coding import coarse_state, coarse_tile, coarse_update
from lagpair.extensions.kernels import learn_reference
from lagpair.extensions.observations import observe_vorticity
from lagpair.model.params import ControlParams

# per-learner scratch of learning.Learners, by field name (what learn() allocates for B learners)
_SCRATCH = {"R": ((2,), float), "state": ((), np.int64), "greedy": ((), np.int64), "totals": ((2,), float),
            "action": ((), np.int64), "moved": ((2,), float), "ratio": ((), float), "growth": ((), float),
            "scratch": ((), np.int64)}


def _learners(S, tau=0.3, n_max=1000):
    """One "vorticity" learner (S states, Q = 1) as ``learn()`` builds it, and its :class:`Tiling`."""
    alpha_table, eps_table = schedule_tables(n_max, tau, SCHEDULE_EXPONENT)
    given = dict(Q=np.full((1, S, 15), 1.0), visits=np.zeros((1, S, 15), dtype=np.int64),
                 state_visits=np.zeros((1, S), dtype=np.int64), betas=np.zeros(1), alpha_table=alpha_table,
                 eps_table=eps_table, uniforms=np.empty((1, 1, 1, 2)))
    fields = {name: given[name] if name in given else np.empty((1,) + _SCRATCH[name][0], dtype=_SCRATCH[name][1])
              for name in Learners._fields}
    return Learners(**fields), coarse_state(np.ones(1), "vorticity")


@jit
def _learn_flow_vorticity_coarse(model, G, Phi, Psi, theta, lr, tiling, i, out_lambda, out_E, column):
    """``learning.learn_flow_with`` with the coarse-coded "vorticity" learner's functions, as the package's
    wrappers compile it: a module-level kernel, so numba keeps it on disk (the generic body called from Python
    with functions as arguments is compiled again in every process)."""
    learn_flow_with(observe_vorticity, coarse_tile, coarse_update, model, G, Phi, Psi, theta, lr, tiling, i,
                    out_lambda, out_E, column)


def _episode(lr, tiling, uniforms, model, G, Phi, Psi):
    """One episode of the (single) coarse-coded "vorticity" learner on one-decision maps."""
    lr.uniforms[0, 0] = uniforms
    out_lambda, out_E = np.empty((1, 1)), np.empty((1, 1))
    _learn_flow_vorticity_coarse(model, G, Phi, Psi, 0.0, lr, tiling, 0, out_lambda, out_E, 0)


def test_coarse_coding_update_worked_by_hand():
    """One decision of a "vorticity" learner with coarse coding: delta = r - Q(s, a), W0(p, a) += alpha delta / 2,
    W1(s, a) += alpha delta / 2 with alpha of each weight's own count, and every state of the paper state p
    sees the new W0 at action a, no other value moving."""
    S = 64
    lr, tiling = _learners(S)
    # one interval of 30 steps, zero gradient (omega = 0 -> level 2), Phi = 2 I, Psi = 0: growth 2 whatever the action
    model = ControlParams(observation="vorticity").model()._replace(steps=np.array([30]))
    G, Phi, Psi = np.zeros((2, 4)), 2.0 * np.array([[1.0, 0.0, 0.0, 1.0]]), np.zeros((1, 4))
    s, p = 4 * 10 + 2, 10
    r = -np.log(2.0) / 5.5
    a0 = float(learning_rate(0, 0.3))
    _episode(lr, tiling, np.array([[0.9, 0.0]]), model, G, Phi, Psi)  # greedy: action 0
    delta = r - 1.0
    assert tiling.W0[0, p, 0] == 1.0 + 0.5 * a0 * delta and tiling.W1[0, s, 0] == 0.5 * a0 * delta
    assert tiling.coarse_visits[0, p, 0] == 1 and lr.visits[0, s, 0] == 1
    siblings = np.flatnonzero(tiling.parent == p)
    assert siblings.tolist() == [40, 41, 42, 43]
    for c in siblings:  # Q(c, 0) = W0(p, 0) + W1(c, 0): the sibling states learned from the visit of s
        assert lr.Q[0, c, 0] == tiling.W0[0, p, 0] + tiling.W1[0, c, 0]
    assert lr.Q[0, s, 0] == pytest.approx(1.0 + a0 * delta, rel=1e-14)  # the table's step, in two halves
    changed = np.argwhere(lr.Q[0] != 1.0)
    assert changed.tolist() == [[c, 0] for c in siblings]
    # a sibling's visit: its own W1 count is 0 (alpha(0)), the shared W0's is 1 (alpha(1))
    q_before = lr.Q[0, 41, 0]
    lr.Q[0, 41, 1:] = -5.0
    tiling.W1[0, 41, 1:] = -6.0  # keep Q = W0 + W1 (W0 = 1) and action 0 greedy
    G41 = np.zeros((2, 4))  # R = (1, 0): sigma_par = G_00 = 0, sigma_perp = G_10 = 0 (paper state 10)
    G41[:, 1] = 0.5 * model.c  # G_01 = c/2: omega = G_10 - G_01 = -c/2, in [-2c, 0) (level 1): state 41
    _episode(lr, tiling, np.array([[0.9, 0.0]]), model, G41, Phi, Psi)
    assert lr.visits[0, 41, 0] == 1 and tiling.coarse_visits[0, p, 0] == 2
    delta = r - q_before
    w0 = 1.0 + 0.5 * a0 * (r - 1.0)
    assert tiling.W0[0, p, 0] == w0 + 0.5 * float(learning_rate(1, 0.3)) * delta
    assert tiling.W1[0, 41, 0] == 0.5 * a0 * delta


@pytest.mark.parametrize("observation", ["fine", "vorticity", "prev_action", "change"])
def test_coarse_coding_kernel_equals_reference(observation):
    p = ControlParams(tau=0.7, observation=observation)  # 0.7 does not divide 5.5: a truncated last interval
    kernel = learn((0.0, 0.45), p, episodes=40, seed=3, run=1, coding="coarse")
    ref = learn_reference((0.0, 0.45), p, episodes=40, seed=3, run=1, coding="coarse")
    assert kernel.coding == ref.coding == "coarse"
    for name in ("Q", "visits", "R_lambda", "R_E"):
        np.testing.assert_array_equal(getattr(kernel, name), getattr(ref, name), err_msg=name)
    table = learn((0.0, 0.45), p, episodes=40, seed=3, run=1)
    assert table.coding == "table" and not np.array_equal(table.Q, kernel.Q)  # the coding does change the learning


def test_the_tiling_of_each_paper_state():
    for observation, per in (("fine", 4), ("vorticity", 4), ("prev_action", 15), ("change", 4)):
        t = coarse_state(np.array([1.0, -2.0]), observation)
        assert t.children.shape == (16, per) and t.W0.shape == (2, 16, 15) and t.W1.shape == (2, 16 * per, 15)
        assert (t.W0[0] == 1.0).all() and (t.W0[1] == -2.0).all() and not t.W1.any() and not t.coarse_visits.any()
        for p in range(16):
            assert (t.parent[t.children[p]] == p).all()
