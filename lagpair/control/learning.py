r"""Tabular Q-learning of the pair's policy (paper Sec. 3 and Appendix A), in the exact linear model.

The learner, to the letter of Appendix A:

* **epsilon-greedy** choice: with probability epsilon a uniformly random joint
  action (any of the 15, the greedy one included), otherwise argmax_a Q(s, a);
* **schedules**, Eqs. (alpha) and (eps), with gamma = 4/5:

  .. math::  \alpha = 5/[200^{1/\gamma} + \tau\, n(s,a)]^\gamma, \qquad
             \epsilon = 5/[200^{1/\gamma} + \tau\, n(s)]^\gamma, \qquad
             n(s) = \textstyle\sum_a n(s,a)/|\mathcal A|,

  where n(s, a) counts the earlier decisions taken in state s with action a.
  Both start at 5/200 = 0.025 (n = 0) and decay like (tau n)^(-4/5): the
  exploration is *small from the first episode*, so the systematic
  exploration comes from the optimistic start, not from epsilon;
* the **same optimistic initial value** Q0 for every (s, a) (``Q0``, a
  parameter; see below);
* the **undiscounted update** of Appendix A,
  Q(s_j, a_j) += alpha [r_tot(t_{j+1}) + max_a Q(s_{j+1}, a) - Q(s_j, a_j)],
  with r_tot = r_lambda + beta r_E (Eqs. rlambda, rE, rtot); at the terminal
  time T_max there is no further reward and no bootstrap: the last update of
  an episode uses the target r_tot alone;
* **each episode a new flow realization**: a new place, orientation and OU
  history, the same (infinitesimal) initial separation -- the linear model of
  :mod:`lagpair.model.linear`, in which the pair's separation is renormalized at
  each decision.

Choices the paper leaves open, made here (named constants below; Q0 is ``conventions.Q0``):

``Q0 = 1.0``
    "large (optimistic)": every return of the problem is <= 0 on average
    (R_lambda ~ -0.5 ... -1.4 and R_E <= 0), so Q0 = 1 is above every
    achievable value by about 1.5 to 2.5 cumulative-reward units.  With
    alpha ~ 0.025 an untried action keeps its Q0 until tried, so the greedy
    choice sweeps through all 15 actions of a state before settling; the
    optimism then drains out through the terminal updates (the only
    updates without a bootstrap), which takes about 20,000-30,000 episodes at
    tau = 0.3: Q0 = 1 is made for the paper's 50,000-episode runs.  Chapter 6
    shows what Q0 = 0 (barely optimistic: fastest), larger values and a
    pessimistic start do.
``ties``
    argmax returns the first maximal action (NumPy's rule): the lowest action
    index, i.e. passive first.  A state never visited therefore has the
    passive action in the greedy policy.
``counts``
    alpha and epsilon of a decision use the counts *before* that decision,
    so the first visit has alpha = epsilon = 0.025 exactly.
``random numbers``
    each decision consumes exactly two uniforms (u_explore, u_action) from the
    learner's exploration generator, whether it explores or not; the random
    action is floor(15 u_action).  The flows come from
    ``sampling.block_generator(run_seed, "learning", b)``; one realization
    serves every beta learning together (each with its own exploration
    generator), so a multi-beta run costs little more than a single one.

Seeds: a learning run is identified by (seed, run); its flows and its
exploration numbers depend on nothing else (not on the other betas learning
alongside, not on how runs are split over processes).  The exploration
generator of beta is keyed by round(beta * 1e9).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from lagpair import conventions as cv
from lagpair._runtime.jit import jit, jit_inline
from lagpair.model.actions import N_ACTIONS, RELATIVE
from lagpair.model.flow import ou_series_reference
from lagpair.conventions import N_OBSERVATION_STATES
from lagpair.model.linear import (LANES, advance, allocate_maps, allocate_realizations, interval_maps_reference,
                                  observe_paper, pass_maps, pass_unit, realize, rescale)
from lagpair._runtime.mathfn import log, log_array
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import check_policy
from lagpair.model.rewards import separation_reward, total_reward
from lagpair.model.sampling import BLOCK, block_generator, blocks
from lagpair.model.states import N_LEVELS, N_STATES, state_of_sigmas
from lagpair._runtime.checks import (MAX_Q0, SCHEDULE_EXPONENT_RANGE, check_beta, check_choice, check_count,
                         check_in_range, check_int, check_memory, check_seed,
                         fail)

__all__ = [
    "SCHEDULE_EXPONENT",
    "SCHEDULE_SCALE",
    "SCHEDULE_START",
    "Q0",
    "Learners",
    "LearningRun",
    "check_betas",
    "schedule",
    "schedule_table",
    "schedule_tables",
    "learn_flow",
    "learn_flow_with",
    "learn_block",
    "learn_block_with",
    "table_tile",
    "table_update",
    "LEARNING_KERNELS",
    "CODING_STATES",
    "learning_kernel",
    "learn",
    "learn_taus",
    "check_pass",
    "learn_reference",
    "learning_rate",
    "exploration_rate",
    "greedy_policy",
    "run_seed",
    "exploration_generator",
    "counter_rotation",
]

#: The exponent gamma = 4/5 of the schedules, Eqs. (alpha) and (eps) (not a discount factor: the update is undiscounted).
SCHEDULE_EXPONENT = cv.SCHEDULE_EXPONENT
#: The numerator 5 of Eqs. (alpha) and (eps).
SCHEDULE_SCALE = 5.0
#: The 200 of Eqs. (alpha) and (eps): alpha = epsilon = SCHEDULE_SCALE / SCHEDULE_START at n = 0.
SCHEDULE_START = 200.0
#: The optimistic initial value of every Q(s, a) (``conventions.Q0``; see the module docstring).
Q0 = cv.Q0

# spawn-key tags of the seed sequences derived here (sampling.STREAMS uses small integers with a block index)
_RUN_TAG = 101
_EXPLORATION_TAG = 102


def check_betas(betas) -> np.ndarray:
    """``betas`` (one number or a 1-d list) as a float array of weights in [0, MAX_BETA] (no strings, no bools)."""
    items = [betas] if np.ndim(betas) == 0 else betas
    if isinstance(betas, (str, bytes)) or np.ndim(betas) > 1 or len(items) < 1:
        fail("beta", "must be a number or a 1-d list of numbers in [0, 1e+06]", betas)
    return np.array([check_beta("beta", b) for b in np.atleast_1d(np.asarray(items, dtype=object))])


def run_seed(seed: int, run: int = 0) -> int:
    """The 63-bit seed of learning run ``run`` of study seed ``seed`` (its flows: stream "learning")."""
    seed = check_seed("seed", seed)
    run = check_int("run", run, 0)
    state = np.random.SeedSequence(seed, spawn_key=(_RUN_TAG, run)).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1]))


def exploration_generator(seed: int, run: int, beta: float) -> np.random.Generator:
    """The exploration generator of the learner for ``beta`` in run (seed, run)."""
    beta = check_beta("beta", beta)
    key = int(round(beta * 1e9))
    ss = np.random.SeedSequence(run_seed(seed, run), spawn_key=(_EXPLORATION_TAG, key))
    return np.random.Generator(np.random.PCG64(ss))


@jit
def schedule(n, tau, schedule_exponent):
    """5 / [200^(1/gamma) + tau n]^gamma: the form of Eqs. (alpha) and (eps) (scalars, or arrays from Python)."""
    return SCHEDULE_SCALE / (SCHEDULE_START ** (1.0 / schedule_exponent) + tau * n) ** schedule_exponent


def learning_rate(n_sa, tau: float, schedule_exponent: float = SCHEDULE_EXPONENT):
    """alpha = 5 / [200^(1/gamma) + tau n(s,a)]^gamma, Eq. (alpha), gamma = ``schedule_exponent``; ``n_sa`` may be an array."""
    return schedule(np.asarray(n_sa, dtype=float), float(tau), float(schedule_exponent))


def exploration_rate(n_s, tau: float, schedule_exponent: float = SCHEDULE_EXPONENT):
    """epsilon = 5 / [200^(1/gamma) + tau n(s)]^gamma, Eq. (eps), with n(s) = sum_a n(s,a) / |A|."""
    return schedule(np.asarray(n_s, dtype=float), float(tau), float(schedule_exponent))


def greedy_policy(Q) -> np.ndarray:
    """The greedy policy a(s) = argmax_a Q(s, a) (first maximum on ties); Q (..., S, 15) -> (..., S) ints, S the
    states of an observation model (16 for the paper's)."""
    Q = np.asarray(Q, dtype=float)
    sizes = sorted(set(N_OBSERVATION_STATES.values()))
    if Q.ndim < 2 or Q.shape[-1] != N_ACTIONS or Q.shape[-2] not in sizes:
        raise ValueError(f"Q must have shape (..., S, {N_ACTIONS}) with S in {sizes}, got {Q.shape}")
    return np.argmax(Q, axis=-1).astype(np.int64)


def counter_rotation(policy, paper=None) -> np.ndarray:
    """Where a policy swims against the flow's rotation: (S,) ints, +1, -1 or 0 per state.

    +1: the action turns the pair anticlockwise (U_2 - U_1 has a +n_perp part)
    in a state where the flow turns it clockwise (sigma_perp < 0, levels 0, 1);
    -1: a clockwise action where the flow turns the pair anticlockwise
    (sigma_perp >= 0, levels 2, 3); 0 otherwise.  (Paper Sec. 4.1, Fig. 6.)
    ``paper`` (S,): the paper state of each state of the policy's observation model
    (``extensions.observations.paper_state``); default: the paper's 16 states themselves.
    """
    paper = np.arange(N_STATES) if paper is None else np.asarray(paper)
    pol = check_policy(policy, n_states=paper.size)
    turn = np.sign(RELATIVE[pol, 1]).astype(np.int64)
    flow_turn = np.where(paper % N_LEVELS < 2, -1, 1)
    return np.where(turn == -flow_turn, turn, 0)


# ---------------------------------------------------------------------------
# numba kernels
# ---------------------------------------------------------------------------

class Learners(NamedTuple):
    """The state of B learners that learn side by side on the same flows (one per beta).

    Q, visits (B, S, 15): action values and the counts n(s, a) over the S states of the model's observation
    model (16 for "paper"); state_visits (B, S) = sum_a n(s, a); betas (B,); alpha_table[n], eps_table[m]:
    the schedules of Eqs. (alpha), (eps) tabulated at n(s, a) = n and sum_a n(s, a) = m (computed by the
    same expression as :func:`learning_rate` and :func:`exploration_rate`, so the same bits); uniforms
    (B, BLOCK, J, 2): the (u_explore, u_action) of each decision of the current segment; the rest is
    per-learner scratch.
    """

    Q: np.ndarray
    visits: np.ndarray
    state_visits: np.ndarray
    betas: np.ndarray
    alpha_table: np.ndarray
    eps_table: np.ndarray
    uniforms: np.ndarray
    R: np.ndarray
    state: np.ndarray
    greedy: np.ndarray
    totals: np.ndarray
    action: np.ndarray
    moved: np.ndarray
    ratio: np.ndarray
    growth: np.ndarray
    scratch: np.ndarray


@jit
def schedule_table(n_max, tau, schedule_exponent, per_action):
    """[:func:`schedule` (n) for n = 0..n_max], n = count / 15 if ``per_action`` (Eqs. alpha, eps)."""
    out = np.empty(n_max + 1)
    for m in range(n_max + 1):
        out[m] = schedule(m / N_ACTIONS if per_action else float(m), tau, schedule_exponent)
    return out


_TABLES: dict = {}
#: Schedule tables a process keeps (one pair per (tau, gamma)): every tau of a grid learning together.
_MAX_TABLES = 32


def schedule_tables(n_max: int, tau: float, schedule_exponent: float):
    """(alpha_table, eps_table) of :class:`Learners` for counts 0..n_max, kept for the process's later runs.

    The tables depend on (tau, schedule_exponent) only; a longer table serves a
    shorter run, so the paper's 100 runs of 50,000 episodes build them once
    per tau of the grid.
    """
    key = (float(tau), float(schedule_exponent))
    have = _TABLES.get(key)
    if have is None or have[0].shape[0] <= n_max:
        have = (schedule_table(n_max, tau, schedule_exponent, False), schedule_table(n_max, tau, schedule_exponent, True))
        if len(_TABLES) >= _MAX_TABLES:
            _TABLES.clear()
        _TABLES[key] = have
    return have


@jit_inline
def _pick(i, v, j, w):
    """The better of (action i, value v) and (j, w) for j > i: j only if strictly larger (first maximum wins)."""
    better = w > v
    return (j if better else i), (w if better else v)


@jit_inline
def _argmax_row(Q, b, s):
    """(first a maximizing Q[b, s, a], that maximum) over the 15 actions: NumPy's argmax rule, ties to the lowest.

    A tournament of pairs (4 rounds instead of a chain of 14 comparisons), written
    with selects rather than branches (the comparisons are unpredictable); a
    pair's right member wins only when strictly larger, so the first maximum wins.
    """
    q = Q[b, s]
    i0, v0 = _pick(0, q[0], 1, q[1])
    i1, v1 = _pick(2, q[2], 3, q[3])
    i2, v2 = _pick(4, q[4], 5, q[5])
    i3, v3 = _pick(6, q[6], 7, q[7])
    i4, v4 = _pick(8, q[8], 9, q[9])
    i5, v5 = _pick(10, q[10], 11, q[11])
    i6, v6 = _pick(12, q[12], 13, q[13])
    i0, v0 = _pick(i0, v0, i1, v1)
    i2, v2 = _pick(i2, v2, i3, v3)
    i4, v4 = _pick(i4, v4, i5, v5)
    i6, v6 = _pick(i6, v6, 14, q[14])
    i0, v0 = _pick(i0, v0, i2, v2)
    i4, v4 = _pick(i4, v4, i6, v6)
    return _pick(i0, v0, i4, v4)


@jit_inline
def table_tile(coding, s):
    """The rows of Q that an update in state s changes, named by one state: the table's, s itself."""
    return s


@jit_inline
def table_update(lr, coding, b, s, a, alpha, target):
    """The update of Appendix A in the table: Q(s, a) += alpha [target - Q(s, a)]."""
    lr.Q[b, s, a] += alpha * (target - lr.Q[b, s, a])


@jit_inline
def learn_flow_with(observe, tile, update, model, G, Phi, Psi, theta, lr, coding, i, out_lambda, out_E, column):
    """One episode of every learner of ``lr`` on one realization's maps (Appendix A), the learners side by side.

    ``observe`` the kernel of the observation model (the paper's: :func:`lagpair.model.linear.observe_paper`),
    ``tile``, ``update`` and ``coding`` how Q is held (the paper's table: :func:`table_tile`,
    :func:`table_update` and an empty array); the one generic body that every wrapper of
    :data:`LEARNING_KERNELS` compiles with its own functions.

    Decision j of learner b: epsilon-greedy choice with epsilon of Eq. (eps) at the
    counts before the decision and the uniforms lr.uniforms[b, i, j]; the pair
    moves (:func:`lagpair.model.linear.advance`, as in :func:`lagpair.model.linear.decision`);
    rewards of Eqs. (rlambda), (rE), (rtot), the logarithms of the growths of all
    learners at once (:func:`lagpair._runtime.mathfn.log_array`); the undiscounted update
    Q(s, a) += alpha [r_tot + max_a' Q(s', a') - Q(s, a)] with alpha of Eq. (alpha),
    no bootstrap at T_max.  The greedy action of the next state, found for the
    bootstrap, is reused at the next decision unless the update changed that
    row (its tile).  Writes the played (R_lambda, R_E) of learner b to out_lambda[b, column],
    out_E[b, column].
    """
    B = lr.betas.shape[0]
    J = model.steps.shape[0]
    Q = lr.Q
    n_actions = Q.shape[2]
    c0 = np.cos(theta)
    s0 = np.sin(theta)
    first = observe(model, G, 0, c0, s0, cv.FIRST_PREV_ACTION, c0, s0)
    action, moved, ratio, growth = lr.action, lr.moved, lr.ratio, lr.growth
    for b in range(B):
        lr.R[b, 0] = c0
        lr.R[b, 1] = s0
        lr.state[b] = first
        lr.greedy[b] = -1
        lr.totals[b, 0] = 0.0
        lr.totals[b, 1] = 0.0
    for j in range(J):
        for b in range(B):
            s = lr.state[b]
            if lr.uniforms[b, i, j, 0] < lr.eps_table[lr.state_visits[b, s]]:
                a = min(int(lr.uniforms[b, i, j, 1] * n_actions), n_actions - 1)
            elif lr.greedy[b] >= 0:
                a = lr.greedy[b]
            else:
                a, _ = _argmax_row(Q, b, s)
            rx, ry = lr.R[b, 0], lr.R[b, 1]
            nx, ny = advance(model, Phi, Psi, j, rx, ry, a)
            action[b] = a
            moved[b, 0] = nx
            moved[b, 1] = ny
            ratio[b] = (nx * nx + ny * ny) / (rx * rx + ry * ry)
        log_array(ratio, growth, lr.scratch)
        for b in range(B):
            s = lr.state[b]
            a = action[b]
            # the state at t_{j+1}: lr.R[b] still holds R(t_j), a the action just taken (the memory models')
            s_next = observe(model, G, j + 1, moved[b, 0], moved[b, 1], a, lr.R[b, 0], lr.R[b, 1])
            rx, ry, _ = rescale(moved[b, 0], moved[b, 1])
            r_lambda = separation_reward(0.5 * growth[b], model.T_max)
            r_E = model.energy[j, a]
            lr.totals[b, 0] += r_lambda
            lr.totals[b, 1] += r_E
            alpha = lr.alpha_table[lr.visits[b, s, a]]
            lr.visits[b, s, a] += 1
            lr.state_visits[b, s] += 1
            target = total_reward(r_lambda, r_E, lr.betas[b])
            lr.greedy[b] = -1
            if j + 1 < J:
                a_next, q_next = _argmax_row(Q, b, s_next)
                target += q_next
                # the update below changes the rows of s's tile only (s itself for a table)
                if tile(coding, s_next) != tile(coding, s):
                    lr.greedy[b] = a_next
            update(lr, coding, b, s, a, alpha, target)
            lr.R[b, 0] = rx
            lr.R[b, 1] = ry
            lr.state[b] = s_next
    for b in range(B):
        out_lambda[b, column] = lr.totals[b, 0]
        out_E[b, column] = lr.totals[b, 1]


@jit
def learn_flow(model, G, Phi, Psi, theta, lr, i, out_lambda, out_E, column):
    """:func:`learn_flow_with` for the paper's learner: its 16 states in a table."""
    learn_flow_with(observe_paper, table_tile, table_update, model, G, Phi, Psi, theta, lr, _TABLE, i, out_lambda,
                    out_E, column)


@jit_inline
def learn_block_with(observe, tile, update, rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E,
                     first):
    """``count`` episodes of every learner of ``lrs[t]`` at the decision time of ``models[t]``, for every t,
    on the next realizations of ``rng``: one flow pass at ``unit`` steps (:func:`lagpair.model.linear.draw_lanes`),
    the interval maps of each tau composed from it (:func:`lagpair.model.linear.compose`), each episode
    :func:`learn_flow_with` with the functions of the observation model and the coding."""
    for g in range(0, count, LANES):
        lanes = min(LANES, count - g)
        pass_maps(rng, models, unit, re, maps, lanes)
        for t in range(len(models)):
            G, Phi, Psi = maps[t]
            for w in range(lanes):
                learn_flow_with(observe, tile, update, models[t], G[w], Phi[w], Psi[w], re.theta[w], lrs[t],
                                codings[t], g + w, out_lambda[t], out_E[t], first + g + w)


@jit
def learn_block(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """:func:`learn_block_with` for the paper's learner (its 16 states in a table): compiled once, kept on disk."""
    learn_block_with(observe_paper, table_tile, table_update, rng, models, unit, count, lrs, codings, re, maps,
                     out_lambda, out_E, first)


#: The ``coding`` argument of the table's kernels: the table keeps nothing beyond :class:`Learners`.
_TABLE = np.zeros(0, dtype=np.int64)
#: The learning kernel of each (observation model, coding): a module-level wrapper of :func:`learn_block_with`
#: (so that numba keeps it on disk), the paper's here; :mod:`lagpair.extensions.kernels` adds the others.
LEARNING_KERNELS = {("paper", "table"): learn_block}


def table_state(q0, observation: str):
    """The ``coding`` argument of the table's kernels for the learners of ``q0`` (B,): nothing to keep."""
    return _TABLE


#: coding -> the function (q0 (B,), observation) -> the ``coding`` argument of its kernels.
CODING_STATES = {"table": table_state}


def learning_kernel(observation: str, coding: str):
    """The kernel of :data:`LEARNING_KERNELS` for (observation, coding), chosen once per call of :func:`learn_taus`.

    A model the core does not hold (every one but the paper's table) is added by :mod:`lagpair.extensions`;
    without it a ValueError names ``observation``.
    """
    kernel = LEARNING_KERNELS.get((observation, coding))
    if kernel is None:
        fail("observation", f"with coding {coding!r} is an extension of the paper's model: learn it with "
                            "lagpair.extensions.learn (importing lagpair.extensions adds its kernels)", observation)
    return kernel, CODING_STATES[coding]


# ---------------------------------------------------------------------------
# results and drivers
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class LearningRun:
    """What one learning run (seed, run) produced for each of its betas.

    betas (B,); Q (B, S, 15) final action values; visits (B, S, 15) the
    counts n(s, a); R_lambda, R_E (B, E) per-episode cumulative rewards of the
    episodes *as played* (with exploration); q0 (B,) the initial values;
    schedule_exponent the gamma of Eqs. (alpha), (eps); coding how Q was held (``conventions.CODING``; Q is
    then the effective Q(s, a)).
    """

    betas: np.ndarray
    Q: np.ndarray
    visits: np.ndarray
    R_lambda: np.ndarray
    R_E: np.ndarray
    params: ControlParams
    seed: int
    run: int
    q0: np.ndarray
    schedule_exponent: float = SCHEDULE_EXPONENT
    extra: dict = field(default_factory=dict)
    coding: str = cv.CODING

    @property
    def episodes(self) -> int:
        return self.R_lambda.shape[1]

    @property
    def R_tot(self) -> np.ndarray:
        """Per-episode R_tot = R_lambda + beta R_E (Eq. totreward), (B, E)."""
        return total_reward(self.R_lambda, self.R_E, self.betas[:, None])

    @property
    def policies(self) -> np.ndarray:
        """Greedy policies from the final Q tables, (B, S) (S = ``params.n_states``)."""
        return greedy_policy(self.Q)


def _validated(betas, params, episodes, seed, run, q0, schedule_exponent):
    betas = check_betas(betas)
    params = check_params(params)
    episodes = check_count("episodes", episodes)
    seed = check_seed("seed", seed)
    run = check_int("run", run, 0)
    q0s = [q0] if np.ndim(q0) == 0 else list(np.ravel(np.asarray(q0, dtype=object)))
    if isinstance(q0, (str, bytes)) or len(q0s) not in (1, betas.size):
        fail("q0", f"must be one number or one per beta ({betas.size})", q0)
    q0 = np.array([check_in_range("q0", v, -MAX_Q0, MAX_Q0) for v in q0s * (betas.size // len(q0s))])
    schedule_exponent = check_in_range("schedule_exponent", schedule_exponent, *SCHEDULE_EXPONENT_RANGE)
    return betas, params, episodes, seed, run, q0, schedule_exponent


def _initial_tables(q0, n_betas, n_states=N_STATES):
    Q = np.repeat(q0[:, None, None], n_states, 1).repeat(N_ACTIONS, 2)
    return Q, np.zeros((n_betas, n_states, N_ACTIONS), dtype=np.int64), np.zeros((n_betas, n_states), dtype=np.int64)


def _scratch(B):
    """The per-learner scratch of :class:`Learners` (R, state, greedy, totals, action, moved, ratio, growth, scratch)."""
    return (np.empty((B, 2)), np.empty(B, dtype=np.int64), np.empty(B, dtype=np.int64), np.empty((B, 2)),
            np.empty(B, dtype=np.int64), np.empty((B, 2)), np.empty(B), np.empty(B), np.empty(B, dtype=np.int64))


def _segments(episodes, marks):
    """(block, first, count, new_block): blocks of BLOCK realizations, cut further at the checkpoints.

    A block's generator continues across a cut, and so do the exploration
    generators, so the cuts change no number.
    """
    out = []
    for b_index, first, count in blocks(episodes, block=BLOCK):
        cuts = [first] + [m for m in marks if first < m < first + count] + [first + count]
        out += [(b_index, lo, hi - lo, lo == first) for lo, hi in zip(cuts[:-1], cuts[1:])]
    return out


def episode_bytes(n_betas: int, n_decisions: int) -> int:
    """Bytes a learning run holds per episode: R_lambda, R_E and R_tot (B each) and the two schedule tables
    (J counts each), float64."""
    return 8 * (3 * n_betas + 2 * n_decisions)


def run_fixed_bytes(n_betas: int, n_decisions: int, n_states: int = N_STATES) -> int:
    """Bytes of a learning run that do not grow with the episodes: the uniforms of a block and the tables."""
    return 8 * n_betas * (2 * BLOCK * n_decisions + 4 * n_states * N_ACTIONS) + 2**20


def check_pass(params_list, same_observation: bool = False) -> list:
    """``params_list`` (ControlParams, one per tau) checked to share one flow pass: the same flow, integrator and
    episode length in steps (they may differ in tau and, under "truncate", in nothing else that the flow sees);
    with ``same_observation`` also the observation model (one kernel serves the pass)."""
    params_list = [check_params(p) for p in params_list]
    if not params_list:
        fail("params", "must hold at least one ControlParams", params_list)
    first = params_list[0]
    for p in params_list[1:]:
        if (p.flow, p.integrator, p.n_steps) != (first.flow, first.integrator, first.n_steps):
            fail("params", "must share the flow, the integrator and the episode length in steps to learn on one "
                           "flow pass (learn separately otherwise)", p)
        if same_observation and p.observation != first.observation:
            fail("params", "must share the observation model on one flow pass (lagpair.extensions.learn_taus "
                           "and evaluate_taus split the others)", p.observation)
    return params_list


def learn(betas, params: ControlParams | None = None, episodes: int = 50_000, seed: int = 0, run: int = 0,
          q0: float = Q0, schedule_exponent: float = SCHEDULE_EXPONENT, checkpoints=(),
          progress: bool = False, coding: str = cv.CODING) -> LearningRun:
    """Learn with the Appendix-A Q-learner, one learner per beta, all on the same flows.

    ``betas`` is one beta >= 0 or a list of them; ``episodes`` >= 1 episodes,
    each on a new realization of stream "learning" of :func:`run_seed` (seed, run).
    ``q0`` is the optimistic initial value, one for all or one per learner
    (learners with equal beta then share the exploration numbers too: they
    differ only by Q0).  ``checkpoints``: episode counts (1..episodes) after
    which the greedy policies are stored in ``run.extra["checkpoints"]``
    (episodes,) and ``run.extra["checkpoint_policies"]`` (C, B, S).  The states are those of
    ``params.observation`` (S = ``params.n_states``; ``conventions.OBSERVATION``); ``coding`` how Q is
    held ("table", the paper's, or "coarse" for a richer observation, ``conventions.CODING``).
    Returns a :class:`LearningRun`; the result for a given (beta, q0) does not
    depend on which other learners learn alongside, nor on the checkpoints,
    nor on other decision times learning on the same flows (:func:`learn_taus`).

    Parameters
    ----------
    betas : float or sequence of float
        The weights beta >= 0 of Eq. (totreward), one learner each.
    params : ControlParams, optional
        The control problem (default: the paper's values).
    episodes : int, default 50,000
        Learning episodes, >= 1 (the schedules of Eqs. (alpha), (eps) run over them).
    seed, run : int, default 0
        The study's seed and the run's index: the flows are those of ``run_seed(seed, run)``.
    q0 : float or sequence of float, default 1.0
        The optimistic initial value of every Q(s, a), one for all learners or one each.
    schedule_exponent : float, default 0.8
        The exponent gamma of Eqs. (alpha), (eps).
    checkpoints : sequence of int, default ()
        Episode counts after which the greedy policies are stored.
    progress : bool, default False
        Show a progress bar.
    coding : {"table", "coarse"}
        How Q is held (``conventions.CODING``).

    Returns
    -------
    LearningRun
        ``betas`` (B,), ``Q`` and ``visits`` (B, S, 15), the per-episode rewards as played ``R_lambda``,
        ``R_E`` (B, episodes), and ``policies`` (B, S), the greedy tables.

    Raises
    ------
    ValueError
        If a beta, a count, q0, the schedule exponent, a checkpoint or the coding is invalid, or the run would
        not fit in memory (the message names the parameter).

    Examples
    --------
    >>> import lagpair as lp
    >>> run = lp.learn([0.0, 0.5], lp.ControlParams(tau=0.3), episodes=200, seed=1)
    >>> run.Q.shape, run.R_lambda.shape, run.policies.shape
    ((2, 16, 15), (2, 200), (2, 16))
    """
    return learn_taus(betas, [check_params(params)], episodes, seed, run, q0, schedule_exponent, checkpoints,
                      progress, coding)[0]


def learn_taus(betas, params_list, episodes: int = 50_000, seed: int = 0, run: int = 0, q0: float = Q0,
               schedule_exponent: float = SCHEDULE_EXPONENT, checkpoints=(), progress: bool = False,
               coding: str = cv.CODING) -> list:
    """:func:`learn` at several decision times on one flow pass: one :class:`LearningRun` per ControlParams.

    Every episode's flow is integrated once, at the common unit of the taus
    (:func:`lagpair.model.linear.pass_unit`); each tau's interval maps are composed
    from it, and its learners (one per beta, with their own exploration
    generators, as in :func:`learn`) learn on them.  Run ``i`` of the result is
    bit for bit ``learn(betas, params_list[i], ...)``: the pass only saves the
    flow integration of all but one tau.
    """
    params_list = check_pass(params_list, same_observation=True)
    betas, _, episodes, seed, run, q0, schedule_exponent = _validated(
        betas, params_list[0], episodes, seed, run, q0, schedule_exponent)
    marks = sorted({check_int("checkpoints", c, 1, episodes) for c in np.atleast_1d(checkpoints)})
    coding = cv.check_coding(coding, params_list[0].observation)
    kernel, coding_state = learning_kernel(params_list[0].observation, coding)
    models = tuple(p.model() for p in params_list)
    Js = [p.n_decisions for p in params_list]
    B, T = betas.size, len(params_list)
    check_memory("episodes", episodes, sum(episode_bytes(B, J) for J in Js),
                 sum(run_fixed_bytes(B, J, p.n_states) for J, p in zip(Js, params_list)),
                 split="learn fewer episodes (or fewer betas or taus) per run")
    lrs = []
    for p, J in zip(params_list, Js):
        Q, visits, state_visits = _initial_tables(q0, B, p.n_states)
        lrs.append(Learners(Q, visits, state_visits, betas, *schedule_tables(episodes * J, p.tau, schedule_exponent),
                            np.empty((B, BLOCK, J, 2)), *_scratch(B)))
    lrs = tuple(lrs)
    codings = tuple(coding_state(q0, p.observation) for p in params_list)
    unit = pass_unit(models)
    re = allocate_realizations(models[0], unit=unit)
    maps = tuple(allocate_maps(m) for m in models)
    out_lambda = tuple(np.empty((B, episodes)) for _ in range(T))
    out_E = tuple(np.empty((B, episodes)) for _ in range(T))
    explorers = [[exploration_generator(seed, run, b) for b in betas] for _ in range(T)]
    rs = run_seed(seed, run)
    segments = _segments(episodes, marks)
    if progress:
        from tqdm.auto import tqdm

        segments = tqdm(segments, desc="learn", unit="block", leave=False)
    snapshots = []
    rng = None
    for b_index, first, count, new_block in segments:
        for t in range(T):
            for b in range(B):
                explorers[t][b].random(out=lrs[t].uniforms[b, :count])
        if new_block:
            rng = block_generator(rs, "learning", b_index)
        kernel(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first)
        if first + count in marks:
            snapshots.append([greedy_policy(lr.Q) for lr in lrs])
    out = []
    for t, p in enumerate(params_list):
        extra = {}
        if marks:
            extra = {"checkpoints": np.array(marks), "checkpoint_policies": np.stack([snap[t] for snap in snapshots])}
        out.append(LearningRun(betas, lrs[t].Q, lrs[t].visits, out_lambda[t], out_E[t], p, seed, run, q0,
                               schedule_exponent, extra, coding))
    return out


# ---------------------------------------------------------------------------
# plain-Python reference
# ---------------------------------------------------------------------------

def learn_reference(betas, params: ControlParams | None = None, episodes: int = 10, seed: int = 0, run: int = 0,
                    q0: float = Q0, schedule_exponent: float = SCHEDULE_EXPONENT,
                    maps: str = "kernel", state_of=None, update=None) -> LearningRun:
    """Plain-Python reference of :func:`learn`, consuming the same random numbers (slow; for tests).

    The states, the epsilon-greedy choice, the rewards and the Q update are
    written out here in plain Python/NumPy, statement by statement from
    Appendix A, with the separation advanced as the kernel does (unnormalized R,
    the same arithmetic), so that ``maps="kernel"`` (the realization's maps from
    :func:`lagpair.model.linear.realize`) agrees with :func:`learn` bit for bit.
    ``maps="numpy"`` draws each realization with NumPy
    (:func:`lagpair.model.flow.ou_series_reference`) and reduces it with
    :func:`lagpair.model.linear.interval_maps_reference` (Heun): all plain NumPy, equal
    to the kernel's maps to round-off; the benchmark times this one.  The states are the paper's, from
    ``states.state_of_sigmas``, not from the kernel's :func:`lagpair.model.linear.observe_paper`.

    Another observation model or coding (``lagpair.extensions.kernels.learn_reference``): ``state_of(G, j, R,
    prev_action, prev_R)`` the state at decision j (prev_* None at j = 0), and ``update(q0, shape, rate)`` a
    function ``(b, q, s, a, alpha, target)`` that updates q = Q[b] in place, ``rate(n)`` the step of Eq.
    (alpha) at count n.
    """
    betas, params, episodes, seed, run, q0, schedule_exponent = _validated(
        betas, params, episodes, seed, run, q0, schedule_exponent)
    check_choice("maps", maps, ("kernel", "numpy"))
    if state_of is None and params.observation != "paper":
        fail("observation", "is an extension of the paper's model: its reference is "
                            "lagpair.extensions.kernels.learn_reference", params.observation)
    model = params.model()
    fp = params.flow
    steps = params.steps
    J = steps.size
    tau, T_max, f, c, lam, dt = params.tau, params.T_max, params.f, params.c, params.lam_norm, fp.dt
    B = betas.size
    Q, visits, _ = _initial_tables(q0, B, params.n_states)
    out_lambda = np.empty((B, episodes))
    out_E = np.empty((B, episodes))
    explorers = [exploration_generator(seed, run, b) for b in betas]
    rs = run_seed(seed, run)
    g = schedule_exponent
    offset = SCHEDULE_START ** (1.0 / g)
    re = allocate_realizations(model, lanes=1)
    if update is not None:
        update = update(q0, Q.shape, lambda n: SCHEDULE_SCALE / (offset + tau * n) ** g)

    def next_maps(rng):
        if maps == "kernel":
            realize(rng, model, re, 1)
            return re.G[0].reshape(J + 1, 2, 2), re.Phi[0].reshape(J, 2, 2), re.Psi[0].reshape(J, 2, 2), re.theta[0]
        x0, y0, theta = fp.L * rng.random(), fp.L * rng.random(), 2.0 * np.pi * rng.random()
        amps = ou_series_reference(rng, int(steps.sum()), fp.sigma, fp.decay, fp.noise)
        return (*interval_maps_reference(amps, fp.k, dt, x0, y0, steps), theta)

    def state(G, j, R, prev_action=None, prev_R=None):
        if state_of is not None:
            return state_of(G, j, R, prev_action, prev_R)
        # sigma_par = R . G R / |R|^2, sigma_perp = R_perp . G R / |R|^2 (Eqs. long_vel, perp_vel, linear limit)
        (rx, ry), g_j = R, G[j]
        gx, gy = g_j[0, 0] * rx + g_j[0, 1] * ry, g_j[1, 0] * rx + g_j[1, 1] * ry
        inv = 1.0 / (rx * rx + ry * ry)
        return int(state_of_sigmas((rx * gx + ry * gy) * inv, (-ry * gx + rx * gy) * inv, c))

    for b_index, first, count in blocks(episodes, block=BLOCK):
        us = [explorers[b].random((count, J, 2)) for b in range(B)]
        rng = block_generator(rs, "learning", b_index)
        for i in range(count):
            G, Phi, Psi, theta = next_maps(rng)
            for b in range(B):
                q = Q[b]
                R = (math.cos(theta), math.sin(theta))  # the C library's, as in the kernel
                s = state(G, 0, R)
                R_l = R_e = 0.0
                for j in range(J):
                    # epsilon-greedy, Eq. (eps): n(s) = sum_a n(s, a) / |A|
                    eps = SCHEDULE_SCALE / (offset + tau * (int(visits[b, s].sum()) / N_ACTIONS)) ** g
                    u_explore, u_action = us[b][i, j]
                    a = min(int(u_action * N_ACTIONS), N_ACTIONS - 1) if u_explore < eps else int(np.argmax(q[s]))
                    # the pair moves for one decision interval: R' = Phi R + Psi b, b = f (alpha R + gamma R_perp)
                    # (component by component, in the kernel's order, so the two agree to the bit)
                    rx, ry = R
                    bx = f * (RELATIVE[a, 0] * rx - RELATIVE[a, 1] * ry)
                    by = f * (RELATIVE[a, 0] * ry + RELATIVE[a, 1] * rx)
                    P, S = Phi[j], Psi[j]
                    nx = P[0, 0] * rx + P[0, 1] * ry + S[0, 0] * bx + S[0, 1] * by
                    ny = P[1, 0] * rx + P[1, 1] * ry + S[1, 0] * bx + S[1, 1] * by
                    r_lambda = -(0.5 * log((nx * nx + ny * ny) / (rx * rx + ry * ry))) / T_max  # Eq. (rlambda)
                    r_E = -lam * ((steps[j] * model.swimmers[a]) * dt) / T_max  # Eq. (rE)
                    R_l += r_lambda
                    R_e += r_E
                    R_prev, R = R, (nx, ny)
                    # Appendix A update with alpha of Eq. (alpha); no bootstrap at T_max
                    alpha = SCHEDULE_SCALE / (offset + tau * visits[b, s, a]) ** g
                    visits[b, s, a] += 1
                    target = r_lambda + betas[b] * r_E  # Eq. (rtot)
                    s_next = state(G, j + 1, R, a, R_prev)
                    if j + 1 < J:
                        target += q[s_next].max()
                    if update is None:
                        q[s, a] += alpha * (target - q[s, a])
                    else:
                        update(b, q, s, a, alpha, target)
                    s = s_next
                out_lambda[b, first + i] = R_l
                out_E[b, first + i] = R_e
    return LearningRun(betas, Q, visits, out_lambda, out_E, params, seed, run, q0, schedule_exponent)
