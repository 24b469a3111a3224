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
  :mod:`lagpair.linear`, in which the pair's separation is renormalized at
  each decision.

Choices the paper leaves open, made here (named constants below):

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

import numpy as np
from numba import njit

from .actions import N_ACTIONS, RELATIVE, SWIMMERS
from .linear import interval_maps, linear_decision
from .params import ControlParams
from .sampling import BLOCK, block_generator, blocks, draw_realization
from .states import N_STATES
from .validation import check_finite, check_int, check_nonnegative, check_seed

__all__ = [
    "GAMMA",
    "SCHEDULE_SCALE",
    "SCHEDULE_START",
    "Q0",
    "LearningRun",
    "learn",
    "learn_reference",
    "learning_rate",
    "exploration_rate",
    "greedy_policy",
    "run_seed",
    "exploration_generator",
    "counter_rotation",
]

#: gamma of Eqs. (alpha) and (eps).
GAMMA = 0.8
#: The numerator 5 of Eqs. (alpha) and (eps).
SCHEDULE_SCALE = 5.0
#: The 200 of Eqs. (alpha) and (eps): alpha = epsilon = SCHEDULE_SCALE / SCHEDULE_START at n = 0.
SCHEDULE_START = 200.0
#: The optimistic initial value of every Q(s, a) (see the module docstring).
Q0 = 1.0

# spawn-key tags of the seed sequences derived here (sampling.STREAMS uses 0..3 with a block index)
_RUN_TAG = 101
_EXPLORATION_TAG = 102


def _check_betas(betas) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(betas, dtype=float))
    if arr.ndim != 1 or arr.size < 1:
        raise ValueError(f"beta must be a number or a 1-d list of numbers >= 0, got {betas!r}")
    return np.array([check_nonnegative("beta", b) for b in arr])


def run_seed(seed: int, run: int = 0) -> int:
    """The 63-bit seed of learning run ``run`` of study seed ``seed`` (its flows: stream "learning")."""
    seed = check_seed("seed", seed)
    run = check_int("run", run, 0)
    state = np.random.SeedSequence(seed, spawn_key=(_RUN_TAG, run)).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1]))


def exploration_generator(seed: int, run: int, beta: float) -> np.random.Generator:
    """The exploration generator of the learner for ``beta`` in run (seed, run)."""
    beta = check_nonnegative("beta", beta)
    key = int(round(beta * 1e9))
    ss = np.random.SeedSequence(run_seed(seed, run), spawn_key=(_EXPLORATION_TAG, key))
    return np.random.Generator(np.random.PCG64(ss))


def learning_rate(n_sa, tau: float, gamma: float = GAMMA):
    """alpha = 5 / [200^(1/gamma) + tau n(s,a)]^gamma, Eq. (alpha); ``n_sa`` may be an array."""
    return SCHEDULE_SCALE / (SCHEDULE_START ** (1.0 / gamma) + tau * np.asarray(n_sa, dtype=float)) ** gamma


def exploration_rate(n_s, tau: float, gamma: float = GAMMA):
    """epsilon = 5 / [200^(1/gamma) + tau n(s)]^gamma, Eq. (eps), with n(s) = sum_a n(s,a) / |A|."""
    return SCHEDULE_SCALE / (SCHEDULE_START ** (1.0 / gamma) + tau * np.asarray(n_s, dtype=float)) ** gamma


def greedy_policy(Q) -> np.ndarray:
    """The greedy policy a(s) = argmax_a Q(s, a) (first maximum on ties); Q (..., 16, 15) -> (..., 16) ints."""
    Q = np.asarray(Q, dtype=float)
    if Q.shape[-2:] != (N_STATES, N_ACTIONS):
        raise ValueError(f"Q must have shape (..., {N_STATES}, {N_ACTIONS}), got {Q.shape}")
    return np.argmax(Q, axis=-1).astype(np.int64)


def counter_rotation(policy) -> np.ndarray:
    """Where a policy swims against the flow's rotation: (16,) ints, +1, -1 or 0 per state.

    +1: the action turns the pair anticlockwise (U_2 - U_1 has a +n_perp part)
    in a state where the flow turns it clockwise (sigma_perp < 0, levels 0, 1);
    -1: a clockwise action where the flow turns the pair anticlockwise
    (sigma_perp >= 0, levels 2, 3); 0 otherwise.  (Paper Sec. 4.1, Fig. 6.)
    """
    from .policies import check_policy
    from .states import N_LEVELS

    pol = check_policy(policy)
    turn = np.sign(RELATIVE[pol, 1]).astype(np.int64)
    flow_turn = np.where(np.arange(N_STATES) % N_LEVELS < 2, -1, 1)
    return np.where(turn == -flow_turn, turn, 0)


# ---------------------------------------------------------------------------
# numba kernels
# ---------------------------------------------------------------------------

@njit(cache=True)
def _argmax_row(Q, s):
    best = 0
    value = Q[s, 0]
    for a in range(1, Q.shape[1]):
        if Q[s, a] > value:
            value = Q[s, a]
            best = a
    return best, value


@njit(cache=True)
def learn_episode(G_dec, Phi, Psi, theta, Q, visits, state_visits, uniforms, beta, relative, swimmers,
                  steps, dt, f, c, lam_norm, T_max, tau, gamma, scale, offset):
    """One learning episode of the Appendix-A Q-learner on one realization's maps; returns (R_lambda, R_E).

    Updates ``Q`` (16, 15), ``visits`` = n(s, a) (16, 15) and ``state_visits``
    = sum_a n(s, a) (16,) in place.  ``uniforms`` (J, 2) are the decision's
    (u_explore, u_action).  ``offset`` = 200^(1/gamma), ``scale`` = 5.
    Rewards: Eqs. (rlambda), (rE), (rtot); update: Appendix A; schedules: Eqs. (alpha), (eps).
    """
    n_actions = Q.shape[1]
    J = steps.shape[0]
    nx = np.cos(theta)
    ny = np.sin(theta)
    s, _, _, _ = linear_decision(G_dec[0], Phi[0], Psi[0], nx, ny, -1, relative, f, c)
    R_lambda = 0.0
    R_E = 0.0
    for j in range(J):
        eps = scale / (offset + tau * (state_visits[s] / n_actions)) ** gamma
        if uniforms[j, 0] < eps:
            a = int(uniforms[j, 1] * n_actions)
            if a >= n_actions:
                a = n_actions - 1
        else:
            a, _ = _argmax_row(Q, s)
        _, nx, ny, g = linear_decision(G_dec[j], Phi[j], Psi[j], nx, ny, a, relative, f, c)
        r_lambda = -g / T_max
        r_E = -lam_norm * steps[j] * dt * swimmers[a] / T_max
        R_lambda += r_lambda
        R_E += r_E
        alpha = scale / (offset + tau * visits[s, a]) ** gamma
        visits[s, a] += 1
        state_visits[s] += 1
        target = r_lambda + beta * r_E
        s_next = 0
        if j + 1 < J:
            s_next, _, _, _ = linear_decision(G_dec[j + 1], Phi[j + 1], Psi[j + 1], nx, ny, -1, relative, f, c)
            _, q_next = _argmax_row(Q, s_next)
            target += q_next
        Q[s, a] += alpha * (target - Q[s, a])
        s = s_next
    return R_lambda, R_E


@njit(cache=True)
def _learn_block(rng, count, L, sigma, decay, noise, k, dt, steps, relative, swimmers, f, c, lam_norm, T_max,
                 tau, gamma, scale, offset, betas, uniforms, Q, visits, state_visits, out_lambda, out_E, first):
    """``count`` episodes of every learner in ``betas`` on the next realizations of ``rng``."""
    n_steps = 0
    for j in range(steps.shape[0]):
        n_steps += steps[j]
    J = steps.shape[0]
    amps = np.empty((n_steps + 1, sigma.shape[0], 2))
    G = np.empty((J, 2, 2))
    Phi = np.empty((J, 2, 2))
    Psi = np.empty((J, 2, 2))
    for i in range(count):
        x0, y0, theta = draw_realization(rng, L, sigma, decay, noise, amps)
        interval_maps(amps, k, dt, x0, y0, steps, G, Phi, Psi)
        for b in range(betas.shape[0]):
            rl, re = learn_episode(G, Phi, Psi, theta, Q[b], visits[b], state_visits[b], uniforms[b, i], betas[b],
                                   relative, swimmers, steps, dt, f, c, lam_norm, T_max, tau, gamma, scale, offset)
            out_lambda[b, first + i] = rl
            out_E[b, first + i] = re


# ---------------------------------------------------------------------------
# results and drivers
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class LearningRun:
    """What one learning run (seed, run) produced for each of its betas.

    betas (B,); Q (B, 16, 15) final action values; visits (B, 16, 15) the
    counts n(s, a); R_lambda, R_E (B, E) per-episode cumulative rewards of the
    episodes *as played* (with exploration); q0 (B,) the initial values.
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
    gamma: float = GAMMA
    extra: dict = field(default_factory=dict)

    @property
    def episodes(self) -> int:
        return self.R_lambda.shape[1]

    @property
    def R_tot(self) -> np.ndarray:
        """Per-episode R_tot = R_lambda + beta R_E (Eq. totreward), (B, E)."""
        return self.R_lambda + self.betas[:, None] * self.R_E

    @property
    def policies(self) -> np.ndarray:
        """Greedy policies from the final Q tables, (B, 16)."""
        return greedy_policy(self.Q)


def _validated(betas, params, episodes, seed, run, q0, gamma):
    betas = _check_betas(betas)
    params = ControlParams() if params is None else params
    if not isinstance(params, ControlParams):
        raise ValueError(f"params must be a ControlParams, got {type(params).__name__}")
    episodes = check_int("episodes", episodes, 1)
    seed = check_seed("seed", seed)
    run = check_int("run", run, 0)
    try:
        q0 = np.atleast_1d(np.asarray(q0, dtype=float) if not isinstance(q0, bool) else np.nan)
    except (TypeError, ValueError):
        raise ValueError(f"q0 must be a finite number (or one per beta), got {q0!r}") from None
    if q0.ndim != 1 or q0.size not in (1, betas.size):
        raise ValueError(f"q0 must be one number or one per beta ({betas.size}), got {q0.size}")
    q0 = np.array([check_finite("q0", v) for v in np.broadcast_to(q0, betas.shape)])
    gamma = check_nonnegative("gamma", gamma)
    if gamma == 0:
        raise ValueError("gamma must be > 0, got 0.0")
    return betas, params, episodes, seed, run, q0, gamma


def learn(betas, params: ControlParams | None = None, episodes: int = 50_000, seed: int = 0, run: int = 0,
          q0: float = Q0, gamma: float = GAMMA, checkpoints=(), progress: bool = False) -> LearningRun:
    """Learn with the Appendix-A Q-learner, one learner per beta, all on the same flows.

    ``betas`` is one beta >= 0 or a list of them; ``episodes`` >= 1 episodes,
    each on a new realization of stream "learning" of :func:`run_seed` (seed, run).
    ``q0`` is the optimistic initial value, one for all or one per learner
    (learners with equal beta then share the exploration numbers too: they
    differ only by Q0).  ``checkpoints``: episode counts (1..episodes) after
    which the greedy policies are stored in ``run.extra["checkpoints"]``
    (episodes,) and ``run.extra["checkpoint_policies"]`` (C, B, 16).
    Returns a :class:`LearningRun`; the result for a given (beta, q0) does not
    depend on which other learners learn alongside, nor on the checkpoints.
    """
    betas, params, episodes, seed, run, q0, gamma = _validated(betas, params, episodes, seed, run, q0, gamma)
    marks = sorted({check_int("checkpoints", c, 1, episodes) for c in np.atleast_1d(checkpoints)})
    fp = params.flow
    steps = params.steps
    J = steps.size
    B = betas.size
    Q = np.repeat(q0[:, None, None], N_STATES, 1).repeat(N_ACTIONS, 2)
    visits = np.zeros((B, N_STATES, N_ACTIONS), dtype=np.int64)
    state_visits = np.zeros((B, N_STATES), dtype=np.int64)
    out_lambda = np.empty((B, episodes))
    out_E = np.empty((B, episodes))
    explorers = [exploration_generator(seed, run, b) for b in betas]
    rs = run_seed(seed, run)
    offset = SCHEDULE_START ** (1.0 / gamma)
    # blocks of BLOCK realizations, cut further at the checkpoints: a block's generator simply
    # continues across the cut, and so do the exploration generators, so the numbers do not change
    segments = []
    for b_index, first, count in blocks(episodes, block=BLOCK):
        cuts = [first] + [m for m in marks if first < m < first + count] + [first + count]
        segments += [(b_index, lo, hi - lo, lo == first) for lo, hi in zip(cuts[:-1], cuts[1:])]
    if progress:
        from tqdm.auto import tqdm

        segments = tqdm(segments, desc="learn", unit="block")
    uniforms = np.empty((B, BLOCK, J, 2))
    snapshots = []
    rng = None
    for b_index, first, count, new_block in segments:
        for b in range(B):
            uniforms[b, :count] = explorers[b].random((count, J, 2))
        if new_block:
            rng = block_generator(rs, "learning", b_index)
        _learn_block(rng, count, fp.L, fp.sigma, fp.decay, fp.noise, fp.k, fp.dt, steps, RELATIVE, SWIMMERS,
                     params.f, params.c, params.lam_norm, params.T_max, params.tau, gamma, SCHEDULE_SCALE, offset,
                     betas, uniforms, Q, visits, state_visits, out_lambda, out_E, first)
        if first + count in marks:
            snapshots.append(greedy_policy(Q))
    extra = {}
    if marks:
        extra = {"checkpoints": np.array(marks), "checkpoint_policies": np.stack(snapshots)}
    return LearningRun(betas, Q, visits, out_lambda, out_E, params, seed, run, q0, gamma, extra)


# ---------------------------------------------------------------------------
# plain-Python reference
# ---------------------------------------------------------------------------

def learn_reference(betas, params: ControlParams | None = None, episodes: int = 10, seed: int = 0, run: int = 0,
                    q0: float = Q0, gamma: float = GAMMA) -> LearningRun:
    """Plain-Python reference of :func:`learn`, consuming the same random numbers (slow; for tests).

    The flow realization and its interval maps come from the tested kernels
    ``sampling.draw_realization`` and ``linear.interval_maps``; the states,
    the epsilon-greedy choice, the rewards and the Q update are written out
    here in plain Python/NumPy, statement by statement from Appendix A.
    """
    from .states import state_of_sigmas

    betas, params, episodes, seed, run, q0, gamma = _validated(betas, params, episodes, seed, run, q0, gamma)
    fp = params.flow
    steps = params.steps
    J = steps.size
    tau, T_max, f, c, lam = params.tau, params.T_max, params.f, params.c, params.lam_norm
    B = betas.size
    Q = np.repeat(q0[:, None, None], N_STATES, 1).repeat(N_ACTIONS, 2)
    visits = np.zeros((B, N_STATES, N_ACTIONS), dtype=np.int64)
    out_lambda = np.empty((B, episodes))
    out_E = np.empty((B, episodes))
    explorers = [exploration_generator(seed, run, b) for b in betas]
    rs = run_seed(seed, run)
    offset = SCHEDULE_START ** (1.0 / gamma)
    amps = np.empty((params.n_steps + 1, fp.sigma.size, 2))
    G, Phi, Psi = (np.empty((J, 2, 2)) for _ in range(3))

    def state(j, n):
        # sigma_par = n . G n, sigma_perp = n_perp . G n (Eqs. long_vel, perp_vel, linear limit)
        nx, ny = n
        gx = G[j, 0, 0] * nx + G[j, 0, 1] * ny
        gy = G[j, 1, 0] * nx + G[j, 1, 1] * ny
        return int(state_of_sigmas(nx * gx + ny * gy, -ny * gx + nx * gy, c))

    for b_index, first, count in blocks(episodes, block=BLOCK):
        us = [explorers[b].random((count, J, 2)) for b in range(B)]
        rng = block_generator(rs, "learning", b_index)
        for i in range(count):
            x0, y0, theta = draw_realization(rng, fp.L, fp.sigma, fp.decay, fp.noise, amps)
            interval_maps(amps, fp.k, fp.dt, x0, y0, steps, G, Phi, Psi)
            for b in range(B):
                q = Q[b]
                n = np.array([math.cos(theta), math.sin(theta)])
                s = state(0, n)
                R_l = R_e = 0.0
                for j in range(J):
                    # epsilon-greedy, Eq. (eps): n(s) = sum_a n(s, a) / |A|
                    eps = SCHEDULE_SCALE / (offset + tau * (int(visits[b, s].sum()) / N_ACTIONS)) ** gamma
                    u_explore, u_action = us[b][i, j]
                    a = min(int(u_action * N_ACTIONS), N_ACTIONS - 1) if u_explore < eps else int(np.argmax(q[s]))
                    # the pair moves for one decision interval: R = Phi n + Psi b
                    # (written component by component, in the kernel's order, so the two agree to the bit)
                    nx, ny = n
                    bx = f * (RELATIVE[a, 0] * nx - RELATIVE[a, 1] * ny)
                    by = f * (RELATIVE[a, 0] * ny + RELATIVE[a, 1] * nx)
                    P, S = Phi[j], Psi[j]
                    rx = P[0, 0] * nx + P[0, 1] * ny + S[0, 0] * bx + S[0, 1] * by
                    ry = P[1, 0] * nx + P[1, 1] * ny + S[1, 0] * bx + S[1, 1] * by
                    length = math.sqrt(rx * rx + ry * ry)
                    r_lambda = -math.log(length) / T_max  # Eq. (rlambda)
                    r_E = -lam * steps[j] * fp.dt * SWIMMERS[a] / T_max  # Eq. (rE)
                    R_l += r_lambda
                    R_e += r_E
                    n = np.array([rx / length, ry / length])
                    # Appendix A update with alpha of Eq. (alpha); no bootstrap at T_max
                    alpha = SCHEDULE_SCALE / (offset + tau * visits[b, s, a]) ** gamma
                    visits[b, s, a] += 1
                    target = r_lambda + betas[b] * r_E  # Eq. (rtot)
                    if j + 1 < J:
                        s_next = state(j + 1, n)
                        target += q[s_next].max()
                    q[s, a] += alpha * (target - q[s, a])
                    if j + 1 < J:
                        s = s_next
                out_lambda[b, first + i] = R_l
                out_E[b, first + i] = R_e
    return LearningRun(betas, Q, visits, out_lambda, out_E, params, seed, run, q0, gamma)
