r"""The controlled pair in the inertial range of the rough flow: dynamics, states, rewards, episodes.

The paper's problem (Sec. 2) moved from below the flow's smallest scale into the inertial range of
:mod:`lagpair.extensions.rough`, with every scale measured in units of the current separation r, so that
the problem is the same at every scale of the range.  Every choice is in :mod:`lagpair.conventions`
(the section "The controlled rough pair").

**Velocity and time at scale r** (Eq. rough-dv), from the construction (Eq. rough-shells), not from a
measured S2:

.. math::  \delta v(r) = u_{rms}\,(k_0 r)^{1/3} \quad (1/k_{N-1} \le r \le 1/k_0), \qquad
           t_r = r / \delta v(r),                                  \qquad\qquad (\text{rough-dv})

continued linearly outside the range, t_r constant: below 1/k_{N-1} (the smooth scales, where a
velocity difference is r times the finest shell's strain) and above 1/k_0 (no eddy is slower than the
largest, t_r = 1/(k_0 u_rms)).  With one shell delta v(r) = k_0 u_rms r at every r.

**Dynamics** (Eq. rough-control).  The pair in the frame of its midpoint (``conventions.ROUGH_FRAME``;
``PairControl.frame = "lab"`` for the smooth problem's frame, agent 1 advected and swimming,
:func:`lagpair.extensions.rough.window_pair_kernel`, the window of shells ``ROUGH_PAIR_WINDOW``), each
agent swimming with :math:`\mathbf U_\alpha = f\,\delta v(r_j)\,\mathbf p_\alpha(t_j)` along or across
the separation (the paper's 15 joint actions, :mod:`lagpair.model.actions`), frozen between decisions:

.. math::  \dot{\mathbf R} = \mathbf u(\mathbf c + \mathbf R/2) - \mathbf u(\mathbf c - \mathbf R/2)
           + f\,\delta v(r_j)\,(\mathbf p_2 - \mathbf p_1).          \qquad\qquad (\text{rough-control})

**States** (Eq. rough-states): the paper's "as gradients approximation", Eqs. (long_vel, perp_vel),

.. math::  \sigma_\parallel = \delta\mathbf u\cdot\mathbf n_\parallel / r, \quad
           \sigma_\perp = \delta\mathbf u\cdot\mathbf n_\perp / r, \qquad
           \text{cut at } (-c_r, 0, c_r), \quad c_r = c\,\delta v(r) / r, \qquad\qquad (\text{rough-states})

with the velocity difference of the shells the window holds (what carries the pair); the state is
:func:`lagpair.model.states.state_index`'s 4 level_par + level_perp.

**Rewards** (Eqs. rough-rlambda, rough-rE), time in eddy times: decision j lasts theta_j eddy times of
the separation r_j at its start,

.. math::  r_\lambda = -\ln(r_{j+1}/r_j)/T_{max}, \qquad r_E = -\lambda\,\theta_j N_a / T_{max},
           \qquad\qquad (\text{rough-rlambda}, \text{rough-rE})

T_max the horizon in eddy times.  Two protocols (``conventions.ROUGH_PAIR_PROTOCOLS``): ``"fixed"``,
decisions every tau t_r(delta0) of physical time (theta_j = tau t_r(delta0) / t_r(r_j)), the episode
T_max t_r(delta0) long; ``"proportional"``, decision j lasts tau t_r(r_j) (theta_j = tau), T_max / tau
decisions.  The last interval is shortened to end the horizon (``conventions.LAST_INTERVAL``).  The
constants f, c, lambda, tau are the paper's converted to eddy times (``ROUGH_PAIR_F`` ...), so that
with one shell and r < 1/k_0 the states, swimming and costs are the paper's; T_max is shorter than the
paper's (``ROUGH_PAIR_T_MAX``: the passive pair would leave the range).

**Random numbers.**  Episode i is drawn from block ``i // sampling.BLOCK`` of stream
``conventions.ROUGH_STREAM`` in the order of :func:`lagpair.extensions.rough.window_pair_kernel` (x0, y0,
theta, the stationary amplitudes, then each shell's OU updates when the window holds it): results do not
depend on how the episodes are split into blocks, and with f = 0 an episode of the ``"fixed"`` protocol
is the uncontrolled rough pair of the same seed, bit for bit.  The number of draws of an episode depends
on its trajectory, so two policies share only the first episode of each block's flow: their differences
are estimated as independent samples, not paired ones.

:func:`episodes_kernel` (numba) has the plain-NumPy reference :func:`episode_reference`; they agree to
round-off (the velocities are summed in another order).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from lagpair import conventions as cv
from lagpair._runtime.checks import check_choice, check_finite, check_in_range, check_int, check_positive, check_seed, fail
from lagpair._runtime.jit import jit, jit_inline
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, all_heuristics, check_policies, heuristic_codes
from lagpair.control.stats import mean_stderr
from lagpair.extensions.rough import (RoughParams, WindowShellsReference, pair_shell, rough_velocity_reference, window_accept, window_ahead, window_start,
                                      window_velocities)
from lagpair.model.actions import AGENT_DIRECTIONS, RELATIVE, SWIMMERS
from lagpair.model.sampling import BLOCK, for_each_block
from lagpair.model.states import N_STATES, state_index, state_of_sigmas

__all__ = ["PairControl", "velocity_scale", "eddy_time", "episodes_kernel", "episode_reference", "evaluate",
           "PairEvaluation", "heuristics", "HeuristicResults", "decision_durations", "PROTOCOL_CODES"]

#: Kernel codes of the decision protocols (``conventions.ROUGH_PAIR_PROTOCOLS``).
PROTOCOL_CODES = {name: i for i, name in enumerate(cv.ROUGH_PAIR_PROTOCOLS)}
FIXED, PROPORTIONAL = PROTOCOL_CODES["fixed"], PROTOCOL_CODES["proportional"]


@dataclass(frozen=True)
class PairControl:
    """The control problem of the rough pair: the flow and the paper's constants in eddy times.

    Parameters
    ----------
    flow : RoughParams
        The rough flow (default: ``conventions.ROUGH_SHELLS`` shells).
    f : float, default ``conventions.ROUGH_PAIR_F``
        Swimming speed in units of delta v(r) (Eq. rough-control), >= 0.
    c : float, default ``conventions.ROUGH_PAIR_C``
        The states' cut in units of delta v(r) / r (Eq. rough-states), > 0.
    lam : float, default ``conventions.ROUGH_PAIR_LAMBDA``
        The normalization lambda of r_E per eddy time (Eq. rough-rE), > 0.
    tau : float, default ``conventions.ROUGH_PAIR_TAU``
        Decision time in eddy times (of delta0 or of the current separation, by ``protocol``), > 0.
    T_max : float, default ``conventions.ROUGH_PAIR_T_MAX``
        Horizon in eddy times, >= tau.
    protocol : {"fixed", "proportional"}
        The decision protocol (``conventions.ROUGH_PAIR_PROTOCOLS``).
    delta0 : float or None
        Initial separation, in (0, L); None: ``conventions.rough_pair_delta0`` (the range's geometric centre).
    window : int, default ``conventions.ROUGH_PAIR_WINDOW``
        Shells below the separation's shell that carry the pair (Eq. rough-window), in [0, 24].
    max_steps : int, default 200,000
        Time steps after which an episode is cut short (counted in ``PairEvaluation.cut``), >= 1.
    frame : {"pair", "lab"}, default ``conventions.ROUGH_FRAME``
        The frame of :mod:`lagpair.extensions.rough` in which the pair is integrated: "pair", the tracers at
        c -+ R/2 about the frozen midpoint; "lab", agent 1 advected (and swimming) with agent 2 at X_1 + R, the
        smooth problem's frame (the one-shell comparison with :mod:`lagpair.model.pair`).

    Raises
    ------
    ValueError
        If a parameter is out of its range (the message names it).
    """

    flow: RoughParams = RoughParams()
    f: float = cv.ROUGH_PAIR_F
    c: float = cv.ROUGH_PAIR_C
    lam: float = cv.ROUGH_PAIR_LAMBDA
    tau: float = cv.ROUGH_PAIR_TAU
    T_max: float = cv.ROUGH_PAIR_T_MAX
    protocol: str = cv.ROUGH_PAIR_PROTOCOL
    delta0: float | None = None
    window: int = cv.ROUGH_PAIR_WINDOW
    max_steps: int = 200_000
    frame: str = cv.ROUGH_FRAME

    def __post_init__(self):
        if not isinstance(self.flow, RoughParams):
            fail("flow", "must be a RoughParams", type(self.flow).__name__)
        object.__setattr__(self, "f", check_in_range("f", self.f, 0.0, 100.0))
        for name in ("c", "lam", "tau", "T_max"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        if self.tau > self.T_max:
            fail("tau", f"must be <= T_max = {self.T_max:g} (a decision every tau within the episode)", self.tau)
        if self.T_max / self.tau > 1e6:
            fail("tau", f"must be >= T_max / 1e6 = {self.T_max / 1e6:.3g} (at most a million decisions)", self.tau)
        check_choice("protocol", self.protocol, cv.ROUGH_PAIR_PROTOCOLS)
        delta0 = cv.rough_pair_delta0(self.flow.n_shells, self.flow.L) if self.delta0 is None else self.delta0
        object.__setattr__(self, "delta0", check_in_range("delta0", delta0, 0.0, self.flow.L, low_open=True,
                                                          high_open=True))
        object.__setattr__(self, "window", check_int("window", self.window, 0, 24))
        object.__setattr__(self, "max_steps", check_int("max_steps", self.max_steps, 1, 10**9))
        check_choice("frame", self.frame, cv.ROUGH_FRAMES)

    def replace(self, **changes) -> PairControl:
        """A copy with some fields changed (checked again)."""
        return replace(self, **changes)

    @property
    def r_min(self) -> float:
        """1 / k_{N-1}, the bottom of the inertial range."""
        return float(1.0 / self.flow.k_shell[-1])

    @property
    def r_max(self) -> float:
        """1 / k_0, the top of the inertial range."""
        return float(1.0 / self.flow.k0)

    def velocity_scale(self, r):
        """delta v(r) of Eq. (rough-dv), any shape."""
        return velocity_scale_array(r, self.flow.k0, self.flow.u_rms, self.r_min, self.r_max)

    def eddy_time(self, r):
        """t_r = r / delta v(r) of Eq. (rough-dv), any shape."""
        r = np.asarray(r, dtype=float)
        return r / self.velocity_scale(r)


@jit_inline
def velocity_scale(r, k0, u_rms, r_min, r_max):
    """delta v(r) of Eq. (rough-dv): u_rms (k0 r)^(1/3) in [r_min, r_max], linear in r below and above."""
    if r < r_min:
        return u_rms * (k0 * r_min) ** (1.0 / 3.0) * (r / r_min)
    if r > r_max:
        return u_rms * (k0 * r_max) ** (1.0 / 3.0) * (r / r_max)
    return u_rms * (k0 * r) ** (1.0 / 3.0)


@jit_inline
def eddy_time(r, k0, u_rms, r_min, r_max):
    """t_r = r / delta v(r), Eq. (rough-dv)."""
    return r / velocity_scale(r, k0, u_rms, r_min, r_max)


def velocity_scale_array(r, k0, u_rms, r_min, r_max):
    """Plain-NumPy delta v(r) of Eq. (rough-dv), the same branches as :func:`velocity_scale`."""
    r = np.asarray(r, dtype=float)
    edge = np.clip(r, r_min, r_max)
    return u_rms * (k0 * edge) ** (1.0 / 3.0) * (r / edge)


def decision_durations(tau: float, T_max: float) -> np.ndarray:
    """theta of each decision in eddy times: floor(T_max / tau) of tau, then the rest if any (``LAST_INTERVAL``
    "truncate"); a rest below 1e-9 tau is rounding, not an interval."""
    n_full = int(math.floor(T_max / tau + 1e-9))
    rest = T_max - n_full * tau
    durations = [tau] * n_full
    if rest > 1e-9 * tau:
        durations.append(rest)
    return np.array(durations, dtype=float)


@jit
def episodes_kernel(rng, count, L, k0, u_rms, r_min, r_max, k, sigma, tau_shell, dt_shell, below, delta0,
                    frame, policy, relative, agent1, swimmers, f, c, lam, T_max, durations, times, protocol, max_steps,
                    R_lambda, R_E, r_final, first_state, steps_out, cut, visits, A, A1, last):
    """numba kernel: ``count`` episodes of one policy (16 states -> joint action), Eqs. (rough-control,
    rough-states, rough-rlambda, rough-rE), each from its draws of ``rng`` in turn.

    The pair steps as in :func:`lagpair.extensions.rough.window_pair_kernel` (``frame`` the kernel code of
    the frame, the window of ``below`` shells, Heun's scheme, each step shortened to land on the next
    decision), with the control velocity f delta v(r_j) (p_2 - p_1) of the separation (``relative``) frozen
    from decision j to j + 1; in the lab frame agent 1 also swims, f delta v(r_j) p_1 (``agent1``).  At a decision the state is
    read from the velocity difference of the step's first stage (the window's shells at time t_j).
    ``durations`` (J,): theta_j in eddy times; ``times`` (J + 1,): the decision times of the "fixed"
    protocol (physical; unused by "proportional").  Fills, per episode i: R_lambda[i], R_E[i], r_final[i],
    first_state[i], steps_out[i], cut[i] (1 if ``max_steps`` ended it early) and adds the visits of each
    state to ``visits`` (16,).  A, A1 (N, 4, 2), last (N,) are scratch.
    """
    n_shells = sigma.shape[0]
    n_dec = durations.shape[0]
    tol = 1e-9 * dt_shell[n_shells - 1]
    for i in range(count):
        x0, y0, rx, ry = window_start(rng, L, sigma, delta0, last, A)
        x1, y1 = x0, y0
        t_end = times[n_dec] if protocol == FIXED else np.inf
        t = 0.0
        t_next = 0.0
        j = 0
        steps = 0
        r_j = delta0
        rl = 0.0
        re = 0.0
        cx = cy = 0.0
        sx = sy = 0.0
        cut[i] = 0
        while t < t_end - tol:
            deciding = False
            if t >= t_next - tol:
                r_now = math.sqrt(rx * rx + ry * ry)
                if j > 0:
                    rl -= math.log(r_now / r_j) / T_max
                if j == n_dec:
                    break
                r_j = r_now
                t_r = eddy_time(r_j, k0, u_rms, r_min, r_max)
                if protocol == FIXED:
                    t_next = times[j + 1]
                    theta_j = (times[j + 1] - times[j]) / t_r
                else:
                    t_next = t + durations[j] * t_r
                    theta_j = durations[j]
                deciding = True
            if steps >= max_steps:
                cut[i] = 1
                break
            n_hi = min(n_shells - 1, pair_shell(k0, n_shells, math.sqrt(rx * rx + ry * ry)) + below)
            h = dt_shell[n_hi]
            if t_next - t < h + tol:
                h = t_next - t
            window_ahead(rng, sigma, tau_shell, n_hi, t, h, last, A, A1)
            u1x, u1y, u2x, u2y = window_velocities(frame, A, k, n_hi, x0, y0, x1, y1, rx, ry)
            v1x, v1y = u2x - u1x, u2y - u1y
            if deciding:
                nx, ny = rx / r_j, ry / r_j
                state = state_index((v1x * nx + v1y * ny) / r_j, (-v1x * ny + v1y * nx) / r_j,
                                    c * velocity_scale(r_j, k0, u_rms, r_min, r_max) / r_j)
                if j == 0:
                    first_state[i] = state
                visits[state] += 1
                a = policy[state]
                speed = f * velocity_scale(r_j, k0, u_rms, r_min, r_max)
                cx = speed * (relative[a, 0] * nx - relative[a, 1] * ny)
                cy = speed * (relative[a, 0] * ny + relative[a, 1] * nx)
                sx = speed * (agent1[a, 0] * nx - agent1[a, 1] * ny)
                sy = speed * (agent1[a, 0] * ny + agent1[a, 1] * nx)
                re -= lam * theta_j * swimmers[a] / T_max
                j += 1
            w1x, w1y, w2x, w2y = window_velocities(frame, A1, k, n_hi, x0, y0, x1 + h * (u1x + sx),
                                                   y1 + h * (u1y + sy), rx + h * (v1x + cx), ry + h * (v1y + cy))
            x1 += 0.5 * h * ((u1x + sx) + (w1x + sx))
            y1 += 0.5 * h * ((u1y + sy) + (w1y + sy))
            rx += 0.5 * h * ((v1x + cx) + ((w2x - w1x) + cx))
            ry += 0.5 * h * ((v1y + cy) + ((w2y - w1y) + cy))
            t += h
            steps += 1
            window_accept(sigma, n_hi, t, last, A, A1)
        if protocol == FIXED and cut[i] == 0:  # the loop ended at t_end: the last interval's growth
            rl -= math.log(math.sqrt(rx * rx + ry * ry) / r_j) / T_max
        R_lambda[i] = rl
        R_E[i] = re
        r_final[i] = math.sqrt(rx * rx + ry * ry)
        steps_out[i] = steps


def _kernel_args(control: PairControl):
    flow = control.flow
    L, k, sigma, _, _, dt = flow.kernel_args()
    tau_shell = flow.tau_shell
    dt_shell = dt * tau_shell / tau_shell[-1]
    durations = decision_durations(control.tau, control.T_max)
    t_r0 = float(control.eddy_time(control.delta0))
    times = np.concatenate([[0.0], t_r0 * np.cumsum(durations)])
    return (L, flow.k0, flow.u_rms, control.r_min, control.r_max, k, sigma, tau_shell, dt_shell, control.window,
            control.delta0, cv.ROUGH_FRAMES.index(control.frame)), durations, times


def episode_reference(rng, control: PairControl, policy):
    """Plain-NumPy reference of :func:`episodes_kernel` for one episode: (R_lambda, R_E, r_final, first
    state, steps, visits (16,)).  The same draws in the same order, the velocity from
    :func:`lagpair.extensions.rough.rough_velocity_reference`, the states from
    :func:`lagpair.model.states.state_of_sigmas` (no ``max_steps``)."""
    (L, k0, u_rms, r_min, r_max, k, sigma, tau, dt_shell, below, delta0, _), durations, times = _kernel_args(control)
    lab = control.frame == "lab"
    policy = np.asarray(policy)
    fixed = control.protocol == "fixed"
    dv = control.velocity_scale

    def t_r(r):
        return r / float(dv(r))

    x0, y0, theta = L * rng.random(), L * rng.random(), 2.0 * np.pi * rng.random()
    shells = WindowShellsReference(rng, sigma, tau)
    c = np.array([x0, y0])
    X1 = c.copy()
    R = delta0 * np.array([np.cos(theta), np.sin(theta)])

    tol = 1e-9 * dt_shell[-1]
    t_end = times[-1] if fixed else np.inf
    t = t_next = 0.0
    j = steps = 0
    r_j = delta0
    R_lambda = R_E = 0.0
    U = np.zeros(2)
    U1 = np.zeros(2)
    visits = np.zeros(N_STATES, dtype=np.int64)
    first = -1
    while t < t_end - tol:
        deciding = False
        if t >= t_next - tol:
            r_now = np.sqrt(R @ R)
            if j > 0:
                R_lambda -= np.log(r_now / r_j) / control.T_max
            if j == durations.size:
                break
            r_j = r_now
            if fixed:
                t_next, theta_j = times[j + 1], (times[j + 1] - times[j]) / t_r(r_j)
            else:
                t_next, theta_j = t + durations[j] * t_r(r_j), durations[j]
            deciding = True
        n_hi = shells.top(k0, R, below)
        h = dt_shell[n_hi]
        if t_next - t < h + tol:
            h = t_next - t
        A1 = shells.ahead(t, n_hi, h)

        def tracers(X1, R):
            return np.stack([X1, X1 + R]) if lab else np.stack([c - 0.5 * R, c + 0.5 * R])

        u1, u2 = rough_velocity_reference(shells.A[:n_hi + 1], tracers(X1, R), k[:n_hi + 1])
        v1 = u2 - u1
        if deciding:
            e = R / r_j
            s = int(state_of_sigmas(v1 @ e / r_j, v1 @ np.array([-e[1], e[0]]) / r_j,
                                    control.c * float(dv(r_j)) / r_j))
            first = s if j == 0 else first
            visits[s] += 1
            a = int(policy[s])
            U = control.f * float(dv(r_j)) * (RELATIVE[a, 0] * e + RELATIVE[a, 1] * np.array([-e[1], e[0]]))
            p1 = AGENT_DIRECTIONS[a, 0]
            U1 = control.f * float(dv(r_j)) * (p1[0] * e + p1[1] * np.array([-e[1], e[0]]))
            R_E -= control.lam * theta_j * SWIMMERS[a] / control.T_max
            j += 1
        P = R + h * (v1 + U)
        w1, w2 = rough_velocity_reference(A1[:n_hi + 1], tracers(X1 + h * (u1 + U1), P), k[:n_hi + 1])
        X1 = X1 + 0.5 * h * ((u1 + U1) + (w1 + U1))
        R = R + 0.5 * h * ((v1 + U) + ((w2 - w1) + U))
        t += h
        steps += 1
        shells.accept(A1, n_hi, t)
    if fixed:
        R_lambda -= np.log(np.sqrt(R @ R) / r_j) / control.T_max
    return R_lambda, R_E, float(np.sqrt(R @ R)), first, steps, visits


@dataclass(frozen=True)
class PairEvaluation:
    """Episodes of P policies of the rough pair: per policy and episode (P, E) the returns R_lambda, R_E
    (Eqs. rough-rlambda, rough-rE summed), the final separation, the first state, the time steps and
    whether ``max_steps`` cut the episode; ``visits`` (P, 16) the decisions taken in each state."""

    control: PairControl
    seed: int
    start: int
    R_lambda: np.ndarray
    R_E: np.ndarray
    r_final: np.ndarray
    first_state: np.ndarray
    steps: np.ndarray
    cut: np.ndarray
    visits: np.ndarray

    @property
    def n_episodes(self) -> int:
        return int(self.R_lambda.shape[1])

    def mean(self, name: str, beta: float = 0.0):
        """(mean, stderr) per policy of "R_lambda", "R_E" or "R_tot" = R_lambda + beta R_E (Eq. totreward)."""
        check_choice("name", name, ("R_lambda", "R_E", "R_tot"))
        if name == "R_tot":
            x = self.R_lambda + check_finite("beta", beta) * self.R_E
        else:
            x = getattr(self, name)
        return mean_stderr(x, axis=1)

    def state_frequencies(self) -> np.ndarray:
        """(P, 16) the share of decisions taken in each state."""
        return self.visits / self.visits.sum(axis=1, keepdims=True)


def evaluate(policies, control: PairControl | None = None, n_episodes: int = 1024, seed: int = 0,
             start: int = 0) -> PairEvaluation:
    """Episodes start .. start + n_episodes - 1 of stream ``ROUGH_STREAM`` for each policy (16 states ->
    joint action), by :func:`episodes_kernel`; identical however the episodes are split into blocks
    (``start`` a multiple of ``sampling.BLOCK``)."""
    control = PairControl() if control is None else control
    if not isinstance(control, PairControl):
        fail("control", "must be a PairControl", type(control).__name__)
    policies = check_policies(policies)
    n_episodes = check_int("n_episodes", n_episodes, 1, 10**8)
    seed = check_seed("seed", seed)
    start = check_int("start", start, 0)
    if start % BLOCK:
        fail("start", f"must be a multiple of the block size {BLOCK}", start)
    args, durations, times = _kernel_args(control)
    P = policies.shape[0]
    shape = (P, n_episodes)
    out = dict(R_lambda=np.empty(shape), R_E=np.empty(shape), r_final=np.empty(shape),
               first_state=np.full(shape, -1, dtype=np.int64), steps=np.empty(shape, dtype=np.int64),
               cut=np.empty(shape, dtype=np.int64), visits=np.zeros((P, N_STATES), dtype=np.int64))
    sigma = args[6]
    A, A1, last = np.empty(sigma.shape + (2,)), np.empty(sigma.shape + (2,)), np.empty(sigma.shape[0])
    relative = np.ascontiguousarray(RELATIVE, dtype=float)
    agent1 = np.ascontiguousarray(AGENT_DIRECTIONS[:, 0], dtype=float)
    swimmers = np.ascontiguousarray(SWIMMERS, dtype=np.int64)
    code = PROTOCOL_CODES[control.protocol]
    for p in range(P):
        def run(rng, offset, count, p=p):
            sl = slice(offset, offset + count)
            episodes_kernel(rng, count, *args, policies[p], relative, agent1, swimmers, control.f, control.c, control.lam,
                            control.T_max, durations, times, code, control.max_steps, out["R_lambda"][p, sl],
                            out["R_E"][p, sl], out["r_final"][p, sl], out["first_state"][p, sl],
                            out["steps"][p, sl], out["cut"][p, sl], out["visits"][p], A, A1, last)

        for_each_block(n_episodes, seed, cv.ROUGH_STREAM, start, run)
    return PairEvaluation(control, seed, start, **out)


@dataclass(frozen=True)
class HeuristicResults:
    """The 81 heuristics of :mod:`lagpair.control.heuristics` (passive and naive among them) on the rough pair."""

    codes: np.ndarray
    evaluation: PairEvaluation

    def best(self, beta: float) -> int:
        """Row of the heuristic with the largest <R_tot> at ``beta``."""
        return int(np.argmax(self.evaluation.mean("R_tot", beta)[0]))

    def summary(self, betas=(0.0, 0.5, 1.0)) -> dict:
        """JSON-ready: passive, naive and the best heuristic at each beta, each <R_tot>, <R_lambda>, <R_E> with
        stderrs, and the episodes, seed, protocol, tau, episodes cut short and mean time steps."""
        ev = self.evaluation

        def row(i, beta):
            m, s = ev.mean("R_tot", beta)
            ml, sl = ev.mean("R_lambda")
            me, se = ev.mean("R_E")
            return {"policy": [int(v) for v in self.codes[i]], "R_tot": float(m[i]), "R_tot_stderr": float(s[i]),
                    "R_lambda": float(ml[i]), "R_lambda_stderr": float(sl[i]), "R_E": float(me[i]),
                    "R_E_stderr": float(se[i])}

        out = {"episodes": ev.n_episodes, "seed": ev.seed, "protocol": ev.control.protocol, "tau": ev.control.tau,
               "cut": int(ev.cut.sum()), "mean_steps": float(ev.steps.mean()), "betas": {}}
        for beta in betas:
            out["betas"][float(beta)] = {"passive": row(PASSIVE_ROW, beta), "naive": row(NAIVE_ROW, beta),
                                         "best": row(self.best(beta), beta)}
        return out


def heuristics(control: PairControl | None = None, n_episodes: int = 1024, seed: int = 0) -> HeuristicResults:
    """The 81 heuristics (their tables from :func:`lagpair.control.policies.all_heuristics`) evaluated on the
    rough pair; passive and naive are rows ``PASSIVE_ROW`` and ``NAIVE_ROW``."""
    return HeuristicResults(heuristic_codes(), evaluate(all_heuristics(), control, n_episodes, seed))
