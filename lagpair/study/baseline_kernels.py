"""FROZEN baseline: the learning and validation kernels of lagpair as they were at commit
dfee89fe97d2029fdedf5d60e614a8033afec61b ("README: how to make the Gymnasium environment").

DO NOT EDIT (not even to tidy it up, not to follow a rename in the package).

Why it exists: the package's speed targets ask for a learning episode and a validation flow at
least 3 times faster than the kernels of that commit, *measured in the same
benchmark run* against a copy of them.  ``lagpair.study.bench`` imports this module
and times the same two workloads with it and with the package's current code.
It was ``benchmarks/baseline_kernels.py`` (loaded by file path) until it moved
into the package, kernels unchanged.  So that nothing the package changes can move the baseline,
every kernel and driver it runs is copied here verbatim (numba ``@njit(cache=True)``,
the same code, hence the same machine code and the same numbers), named as at that commit
(the package was flat then):

* flow:       ``velocity_gradient``, ``ou_series_into``            (lagpair/flow.py)
* sampling:   ``block_generator``, ``blocks``, ``BLOCK``, ``STREAMS``,
              ``draw_realization``                                  (lagpair/sampling.py)
* states:     ``level``, ``state_index``, ``sigmas_linear``         (lagpair/states.py)
* linear:     ``interval_maps``, ``linear_decision``, ``linear_episode``,
              ``allocate_realization``, ``realize``                 (lagpair/linear.py)
* learning:   ``_argmax_row``, ``learn_episode``, ``_learn_block``, ``run_seed``,
              ``exploration_generator`` and the driver of ``learn`` (lagpair/learning.py)
* evaluation: ``_block_linear`` and the driver of ``evaluate(model="linear")`` (lagpair/evaluation.py)
* actions:    ``RELATIVE``, ``SWIMMERS`` as literal tables          (lagpair/actions.py)

The only thing read from the package is a :class:`lagpair.model.params.ControlParams`
(the caller's, or ``ControlParams()`` by default), through its attributes
``tau, f, c, T_max, lam_norm, steps`` and ``flow.{L, sigma, decay, noise, k, dt}``.
Input checking is left out: give it what ``learn`` / ``evaluate`` accept.

At that commit, ``baseline_learn`` and ``baseline_evaluate`` reproduced
``lagpair.learning.learn(betas, params, episodes, seed, run)`` (Q, R_lambda, R_E)
and ``lagpair.evaluation.evaluate(policies, params, n_flows, seed)`` (R_lambda, R_E)
bit for bit (``np.array_equal``), today ``lagpair.control.learning.learn`` and
``lagpair.control.evaluation.evaluate``; ``benchmarks/verify_baseline.py`` is that
check (it holds only against the package of that commit: later kernels may
differ at round-off).
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["BASELINE_COMMIT", "BLOCK", "baseline_evaluate", "baseline_learn", "exploration_generator", "run_seed"]

#: The commit of lagpair whose kernels this file freezes.
BASELINE_COMMIT = "dfee89fe97d2029fdedf5d60e614a8033afec61b"

# ---------------------------------------------------------------------------
# constants (lagpair.actions, lagpair.sampling, lagpair.learning, lagpair.states at that commit)
# ---------------------------------------------------------------------------

#: (15, 2): U_2 - U_1 in units of f dX, (n_par, n_perp) components, per joint action.
RELATIVE = np.array([[0.0, 0.0], [-1.0, 0.0], [-2.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0], [0.0, 0.0],
                     [0.0, 0.0], [2.0, 0.0], [-1.0, -1.0], [-1.0, 1.0], [0.0, -2.0], [0.0, 2.0], [1.0, -1.0],
                     [1.0, 1.0]])
#: (15,): number of swimming agents per joint action.
SWIMMERS = np.array([0, 1, 2, 1, 1, 1, 2, 2, 2, 2, 2, 2, 2, 2, 2], dtype=np.int64)
N_STATES = 16
N_ACTIONS = 15
N_LEVELS = 4
BLOCK = 256
STREAMS = {"validation": 0, "learning": 1, "lyapunov": 2, "diagnostics": 3}
GAMMA = 0.8
SCHEDULE_SCALE = 5.0
SCHEDULE_START = 200.0
Q0 = 1.0
_RUN_TAG = 101
_EXPLORATION_TAG = 102


# ---------------------------------------------------------------------------
# seeds and blocks
# ---------------------------------------------------------------------------

def block_generator(seed: int, stream, block: int) -> np.random.Generator:
    """The generator of block ``block`` of stream ``stream`` for ``seed``."""
    stream_id = STREAMS[stream] if isinstance(stream, str) else int(stream)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=(stream_id, int(block)))))


def blocks(n: int, start: int = 0, block: int = BLOCK):
    """Yield (block_index, first, count) covering realizations start..start+n-1."""
    first = start
    end = start + n
    while first < end:
        b = first // block
        count = min(block * (b + 1), end) - first
        yield b, first, count
        first += count


def run_seed(seed: int, run: int = 0) -> int:
    """The 63-bit seed of learning run ``run`` of study seed ``seed``."""
    state = np.random.SeedSequence(int(seed), spawn_key=(_RUN_TAG, int(run))).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1]))


def exploration_generator(seed: int, run: int, beta: float) -> np.random.Generator:
    """The exploration generator of the learner for ``beta`` in run (seed, run)."""
    key = int(round(float(beta) * 1e9))
    ss = np.random.SeedSequence(run_seed(seed, run), spawn_key=(_EXPLORATION_TAG, key))
    return np.random.Generator(np.random.PCG64(ss))


# ---------------------------------------------------------------------------
# flow (lagpair/flow.py)
# ---------------------------------------------------------------------------

@njit(cache=True)
def velocity_gradient(A, k, x, y):
    """Returns the tuple (u_x, u_y, G_00, G_01, G_10, G_11) at one point."""
    ux = 0.0
    uy = 0.0
    g00 = 0.0
    g01 = 0.0
    g10 = 0.0
    g11 = 0.0
    for m in range(k.shape[0]):
        kx = k[m, 0]
        ky = k[m, 1]
        theta = kx * x + ky * y
        s = np.sin(theta)
        c = np.cos(theta)
        w = A[m, 0] * s + A[m, 1] * c
        dw = A[m, 0] * c - A[m, 1] * s
        ux -= ky * w
        uy += kx * w
        g00 -= ky * kx * dw
        g01 -= ky * ky * dw
        g10 += kx * kx * dw
        g11 += kx * ky * dw
    return ux, uy, g00, g01, g10, g11


@njit(cache=True)
def ou_series_into(rng, sigma, decay, noise, out):
    """Fill ``out`` (n_steps + 1, 4, 2) with a stationary OU series."""
    n_modes = sigma.shape[0]
    for m in range(n_modes):
        for r in range(2):
            out[0, m, r] = sigma[m] * rng.standard_normal()
    for n in range(out.shape[0] - 1):
        for m in range(n_modes):
            for r in range(2):
                out[n + 1, m, r] = decay * out[n, m, r] + noise * sigma[m] * rng.standard_normal()
    return out


# ---------------------------------------------------------------------------
# sampling (lagpair/sampling.py)
# ---------------------------------------------------------------------------

@njit(cache=True)
def draw_realization(rng, L, sigma, decay, noise, amps):
    """Draw one realization: returns (x0, y0, theta) and fills ``amps`` (n_steps+1, 4, 2)."""
    x0 = L * rng.random()
    y0 = L * rng.random()
    theta = 2.0 * np.pi * rng.random()
    ou_series_into(rng, sigma, decay, noise, amps)
    return x0, y0, theta


# ---------------------------------------------------------------------------
# states (lagpair/states.py)
# ---------------------------------------------------------------------------

@njit(cache=True)
def level(sigma, c):
    """Level 0..3 of one gradient component for the cuts (-c, 0, c)."""
    if sigma < -c:
        return 0
    if sigma < 0.0:
        return 1
    if sigma < c:
        return 2
    return 3


@njit(cache=True)
def state_index(sigma_par, sigma_perp, c):
    """State 0..15 = 4 * level(sigma_par) + level(sigma_perp)."""
    return N_LEVELS * level(sigma_par, c) + level(sigma_perp, c)


@njit(cache=True)
def sigmas_linear(g00, g01, g10, g11, nx, ny):
    """(sigma_par, sigma_perp) for gradient G and unit separation n."""
    gx = g00 * nx + g01 * ny
    gy = g10 * nx + g11 * ny
    return nx * gx + ny * gy, -ny * gx + nx * gy


# ---------------------------------------------------------------------------
# the linear model (lagpair/linear.py)
# ---------------------------------------------------------------------------

@njit(cache=True)
def interval_maps(amps, k, dt, x0, y0, steps, G_dec, Phi, Psi):
    """Fill G_dec, Phi, Psi (J, 2, 2) for one realization; returns the tracer's final (x, y)."""
    x = x0
    y = y0
    n = 0
    for j in range(steps.shape[0]):
        p00 = 1.0
        p01 = 0.0
        p10 = 0.0
        p11 = 1.0
        q00 = 0.0
        q01 = 0.0
        q10 = 0.0
        q11 = 0.0
        for i in range(steps[j]):
            ux, uy, a00, a01, a10, a11 = velocity_gradient(amps[n], k, x, y)
            if i == 0:
                G_dec[j, 0, 0] = a00
                G_dec[j, 0, 1] = a01
                G_dec[j, 1, 0] = a10
                G_dec[j, 1, 1] = a11
            xp = x + dt * ux
            yp = y + dt * uy
            vx, vy, b00, b01, b10, b11 = velocity_gradient(amps[n + 1], k, xp, yp)
            h = 0.5 * dt * dt
            # M = I + dt (A + B)/2 + dt^2 B A / 2
            m00 = 1.0 + 0.5 * dt * (a00 + b00) + h * (b00 * a00 + b01 * a10)
            m01 = 0.5 * dt * (a01 + b01) + h * (b00 * a01 + b01 * a11)
            m10 = 0.5 * dt * (a10 + b10) + h * (b10 * a00 + b11 * a10)
            m11 = 1.0 + 0.5 * dt * (a11 + b11) + h * (b10 * a01 + b11 * a11)
            # N = dt I + dt^2 B / 2
            n00 = dt + h * b00
            n01 = h * b01
            n10 = h * b10
            n11 = dt + h * b11
            # Phi <- M Phi ; Psi <- M Psi + N
            t00 = m00 * p00 + m01 * p10
            t01 = m00 * p01 + m01 * p11
            t10 = m10 * p00 + m11 * p10
            t11 = m10 * p01 + m11 * p11
            p00, p01, p10, p11 = t00, t01, t10, t11
            t00 = m00 * q00 + m01 * q10 + n00
            t01 = m00 * q01 + m01 * q11 + n01
            t10 = m10 * q00 + m11 * q10 + n10
            t11 = m10 * q01 + m11 * q11 + n11
            q00, q01, q10, q11 = t00, t01, t10, t11
            x += 0.5 * dt * (ux + vx)
            y += 0.5 * dt * (uy + vy)
            n += 1
        Phi[j, 0, 0] = p00
        Phi[j, 0, 1] = p01
        Phi[j, 1, 0] = p10
        Phi[j, 1, 1] = p11
        Psi[j, 0, 0] = q00
        Psi[j, 0, 1] = q01
        Psi[j, 1, 0] = q10
        Psi[j, 1, 1] = q11
    return x, y


@njit(cache=True)
def linear_decision(G_j, Phi_j, Psi_j, nx, ny, action, relative, f, c):
    """One decision from unit separation n: (state, new_nx, new_ny, log_growth); action < 0: state only."""
    sp, sq = sigmas_linear(G_j[0, 0], G_j[0, 1], G_j[1, 0], G_j[1, 1], nx, ny)
    s = state_index(sp, sq, c)
    if action < 0:
        return s, nx, ny, 0.0
    # control velocity b = f |R| (alpha n_par + gamma n_perp), |R| = 1, n_perp = (-ny, nx)
    alpha = relative[action, 0]
    gamma = relative[action, 1]
    bx = f * (alpha * nx - gamma * ny)
    by = f * (alpha * ny + gamma * nx)
    rx = Phi_j[0, 0] * nx + Phi_j[0, 1] * ny + Psi_j[0, 0] * bx + Psi_j[0, 1] * by
    ry = Phi_j[1, 0] * nx + Phi_j[1, 1] * ny + Psi_j[1, 0] * bx + Psi_j[1, 1] * by
    r = np.sqrt(rx * rx + ry * ry)
    return s, rx / r, ry / r, np.log(r)


@njit(cache=True)
def linear_episode(G_dec, Phi, Psi, theta, policy, relative, swimmers, steps, dt, f, c, lam_norm, T_max):
    """Cumulative rewards (R_lambda, R_E) of one episode of a policy table (16,) in the linear model."""
    nx = np.cos(theta)
    ny = np.sin(theta)
    R_lambda = 0.0
    R_E = 0.0
    for j in range(steps.shape[0]):
        s, _, _, _ = linear_decision(G_dec[j], Phi[j], Psi[j], nx, ny, -1, relative, f, c)
        a = policy[s]
        s, nx, ny, g = linear_decision(G_dec[j], Phi[j], Psi[j], nx, ny, a, relative, f, c)
        R_lambda -= g / T_max
        R_E -= lam_norm * steps[j] * dt * swimmers[a] / T_max
    return R_lambda, R_E


@njit(cache=True)
def allocate_realization(n_modes, steps):
    """Buffers of one realization: amplitudes (n_steps + 1, n_modes, 2) and G, Phi, Psi (J, 2, 2)."""
    n_steps = 0
    for j in range(steps.shape[0]):
        n_steps += steps[j]
    J = steps.shape[0]
    return np.empty((n_steps + 1, n_modes, 2)), np.empty((J, 2, 2)), np.empty((J, 2, 2)), np.empty((J, 2, 2))


@njit(cache=True)
def realize(rng, L, sigma, decay, noise, k, dt, steps, amps, G_dec, Phi, Psi):
    """Draw the next realization of ``rng`` and reduce it to its per-decision maps; returns theta."""
    x0, y0, theta = draw_realization(rng, L, sigma, decay, noise, amps)
    interval_maps(amps, k, dt, x0, y0, steps, G_dec, Phi, Psi)
    return theta


# ---------------------------------------------------------------------------
# learning (lagpair/learning.py)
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
    """One learning episode of the Appendix-A Q-learner on one realization's maps; returns (R_lambda, R_E)."""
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


def _params(params):
    if params is None:
        from lagpair.model.params import ControlParams

        params = ControlParams()
    return params


def baseline_learn(betas, params=None, episodes: int = 50_000, seed: int = 0, run: int = 0,
                   q0: float = Q0, gamma: float = GAMMA):
    """``learning.learn`` of that commit (no checkpoints, no progress bar): returns (Q, R_lambda, R_E).

    Q (B, 16, 15) final action values; R_lambda, R_E (B, episodes) per-episode cumulative rewards.
    """
    params = _params(params)
    betas = np.atleast_1d(np.asarray(betas, dtype=float)).copy()
    q0 = np.broadcast_to(np.atleast_1d(np.asarray(q0, dtype=float)), betas.shape).copy()
    episodes = int(episodes)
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
    uniforms = np.empty((B, BLOCK, J, 2))
    for b_index, first, count in blocks(episodes, block=BLOCK):
        for b in range(B):
            uniforms[b, :count] = explorers[b].random((count, J, 2))
        rng = block_generator(rs, "learning", b_index)
        _learn_block(rng, count, fp.L, fp.sigma, fp.decay, fp.noise, fp.k, fp.dt, steps, RELATIVE, SWIMMERS,
                     params.f, params.c, params.lam_norm, params.T_max, params.tau, gamma, SCHEDULE_SCALE, offset,
                     betas, uniforms, Q, visits, state_visits, out_lambda, out_E, first)
    return Q, out_lambda, out_E


# ---------------------------------------------------------------------------
# evaluation (lagpair/evaluation.py, model "linear")
# ---------------------------------------------------------------------------

@njit(cache=True)
def _block_linear(rng, count, policies, L, sigma, decay, noise, k, dt, steps, relative, swimmers,
                  f, c, lam_norm, T_max, out_lambda, out_E, offset):
    amps, G, Phi, Psi = allocate_realization(sigma.shape[0], steps)
    for i in range(count):
        theta = realize(rng, L, sigma, decay, noise, k, dt, steps, amps, G, Phi, Psi)
        for p in range(policies.shape[0]):
            rl, re = linear_episode(G, Phi, Psi, theta, policies[p], relative, swimmers, steps, dt, f, c, lam_norm, T_max)
            out_lambda[p, offset + i] = rl
            out_E[p, offset + i] = re


def baseline_evaluate(policies, params=None, n_flows: int = 10_000, seed: int = 0, stream: str = "validation"):
    """``evaluation.evaluate(policies, params, n_flows, seed)`` of that commit (model "linear", start 0).

    ``policies`` (P, 16) integer actions; returns (R_lambda, R_E), each (P, n_flows).
    """
    params = _params(params)
    pol = np.atleast_2d(np.asarray(policies)).astype(np.int64)
    n_flows = int(n_flows)
    fp = params.flow
    steps = params.steps
    out_lambda = np.empty((pol.shape[0], n_flows))
    out_E = np.empty((pol.shape[0], n_flows))
    for b, first, count in blocks(n_flows, block=BLOCK):
        rng = block_generator(seed, stream, b)
        _block_linear(rng, count, pol, fp.L, fp.sigma, fp.decay, fp.noise, fp.k, fp.dt, steps, RELATIVE, SWIMMERS,
                      params.f, params.c, params.lam_norm, params.T_max, out_lambda, out_E, first)
    return out_lambda, out_E
