r"""The exact linearized (tangent) model of the controlled pair.

As the initial separation goes to zero, agent 1 becomes a tracer X(t) and the
separation vector R = X_2 - X_1 obeys (Eq. dynamics linearized, Eq. velocity)

.. math::  \dot{\mathbf R} = G(\mathbf X(t), t)\,\mathbf R + f\,|\mathbf R(t_j)|\,(\hat{\mathbf p}_2 - \hat{\mathbf p}_1)(t_j),
           \qquad t_j \le t < t_j + \tau,

where G is the velocity gradient.  Both terms are linear in R: the control
velocity is b = f (alpha R + gamma R_perp) for a joint action with
U_2 - U_1 = f |R| (alpha n_par + gamma n_perp) (``actions.RELATIVE``).  One time
step of the integrator (:mod:`lagpair.model.integrators`) is R' = M R + N b, so
chaining the steps of interval j gives R(t_{j+1}) = Phi_j R(t_j) + Psi_j b_j.
The matrices (G(t_j), Phi_j, Psi_j) do not depend on the policy: one flow
realization is reduced to 12 numbers per decision (:func:`realize`)
and then serves any number of policies or learners at a few dozen flops per
decision (:func:`decision`).  This is exact (to round-off) for the discretized
tangent dynamics, not an approximation of it.

R is never renormalized: the state depends only on its direction (Eqs.
long_vel, perp_vel via ``states.sigmas``) and the rewards only on ratios of its
length (Eq. rlambda), so an episode's R_lambda is read off the final length
alone (Eq. totalRlambda).  When |R| nears the range of floating point it is
rescaled by an exact power of two (:func:`rescale`), which changes no bit of the
results.

Speed: the flow realizations are reduced ``LANES`` at a time, the stages of all
lanes evaluated together, so that the sines and cosines (:mod:`lagpair._runtime.mathfn`)
run as SIMD instructions.  A realization's maps do not depend on its lane nor
on its companions, bit for bit.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from lagpair._runtime.jit import jit, jit_inline
from lagpair.model.flow import field_from_phases, ou_from_normals, velocity_gradient_reference
from lagpair.model.integrators import MAX_STAGES, n_stages, node, node_amplitude, stage_point, tangent_combine
from lagpair._runtime.mathfn import sincos
from lagpair.model.sampling import draw_normals, for_each_block
from lagpair.model.states import sigmas, state_index, state_of_sigmas

__all__ = [
    "LANES",
    "Realizations",
    "allocate_realizations",
    "realize",
    "UNIT_STEPS",
    "map_unit",
    "pass_unit",
    "allocate_maps",
    "unit_maps",
    "compose",
    "draw_lanes",
    "pass_maps",
    "interval_maps_reference",
    "observe",
    "observe_paper",
    "advance",
    "decision",
    "rescale",
    "log_length",
    "flow_maps",
    "episode_reference",
]

#: Realizations whose maps are computed together (SIMD width times a few, for latency).
LANES = 16
#: The unit, in dt steps, of the flow pass from which the interval maps of every tau are composed
#: (:func:`map_unit`): 5 dt = 0.05, the common step of the paper-scale tau grid (every tau of it and
#: every truncated last interval is a multiple), so that one pass at 0.05 serves the whole grid.
UNIT_STEPS = 5
#: |R|^2 beyond 2^(+-RESCALE_BITS) is brought back by 2^(-+RESCALE_BITS / 2) (exact in binary).
RESCALE_BITS = 400
_BIG = 2.0**RESCALE_BITS
_SMALL = 2.0**-RESCALE_BITS
_DOWN = 2.0 ** -(RESCALE_BITS // 2)
_UP = 2.0 ** (RESCALE_BITS // 2)
_LOG_STEP = (RESCALE_BITS // 2) * np.log(2.0)


class Realizations(NamedTuple):
    """Buffers for ``LANES`` flow realizations and their per-decision maps (see :func:`allocate_realizations`).

    amps (W, n+1, 4, 2) OU amplitudes; x0, y0, theta (W,) the start and orientation;
    G (W, J+1, 4) the gradient at each decision time t_j and at T_max (rows
    G_00, G_01, G_10, G_11); Phi, Psi (W, J, 4) the interval maps;
    Gu (W, U+1, 4), Phiu, Psiu (W, U, 4) the same at the level of the U units of
    ``unit`` steps the flow pass reduces to (:func:`unit_maps`), from which every
    tau's interval maps are composed (:func:`compose`).
    """

    amps: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    theta: np.ndarray
    G: np.ndarray
    Phi: np.ndarray
    Psi: np.ndarray
    Gu: np.ndarray
    Phiu: np.ndarray
    Psiu: np.ndarray


def map_unit(steps) -> int:
    """The unit (in dt steps) from which the interval maps of a decision schedule ``steps`` are composed.

    :data:`UNIT_STEPS` when it divides every interval, else a single step: a
    property of the schedule alone, so a tau's maps are the same bits in a
    pass of its own and in a pass shared with other taus (:func:`pass_unit`).
    """
    return math.gcd(UNIT_STEPS, *(int(n) for n in np.asarray(steps)))


def pass_unit(models) -> int:
    """The unit of a flow pass that serves every model of ``models``: the gcd of their :func:`map_unit`."""
    return math.gcd(*(map_unit(m.steps) for m in models))


def allocate_realizations(model, lanes: int = LANES, unit: int | None = None) -> Realizations:
    """Buffers of :class:`Realizations` for ``model`` (a :class:`~lagpair.model.params.Model`), for a flow pass
    at ``unit`` steps (default: the model's own :func:`map_unit`)."""
    n_steps = int(model.steps.sum())
    unit = map_unit(model.steps) if unit is None else int(unit)
    if n_steps % unit or map_unit(model.steps) % unit:
        raise ValueError(f"unit must divide every decision interval of the model, got {unit}")
    J = model.steps.size
    U = n_steps // unit
    W = lanes
    return Realizations(amps=np.empty((W, n_steps + 1, model.sigma.size, 2)), x0=np.empty(W), y0=np.empty(W),
                        theta=np.empty(W), G=np.empty((W, J + 1, 4)), Phi=np.empty((W, J, 4)), Psi=np.empty((W, J, 4)),
                        Gu=np.empty((W, U + 1, 4)), Phiu=np.empty((W, U, 4)), Psiu=np.empty((W, U, 4)))


def allocate_maps(model, lanes: int = LANES):
    """(G (W, J+1, 4), Phi, Psi (W, J, 4)): the interval maps of ``model`` for ``lanes`` realizations."""
    J = model.steps.size
    return np.empty((lanes, J + 1, 4)), np.empty((lanes, J, 4)), np.empty((lanes, J, 4))


@jit_inline
def _stage_fields(model, amps, n, s, st, U, GS, angles, sines, cosines):
    """Velocity and gradient of stage s of step n for every lane, into U[s] and GS[s] (lanes last).

    The phases of all lanes first (their sines and cosines as SIMD instructions,
    :func:`lagpair._runtime.mathfn.sincos`), then the fields with the amplitudes at the
    stage's node: A_n, A_{n+1} or, for c = 1/2, their mean (``integrators.node_amplitude``).
    """
    W = st.shape[1]
    kappa = model.kappa
    for w in range(W):
        xs, ys = stage_point(model.scheme, s, model.dt, st[0, w], st[1, w], U, w)
        angles[w] = kappa * xs
        angles[W + w] = kappa * ys
    for i in range(2 * W):
        sines[i], cosines[i] = sincos(angles[i])
    c = node(model.scheme, s)
    for w in range(W):
        f = field_from_phases(
            node_amplitude(c, amps[w, n, 0, 0], amps[w, n + 1, 0, 0]),
            node_amplitude(c, amps[w, n, 0, 1], amps[w, n + 1, 0, 1]),
            node_amplitude(c, amps[w, n, 1, 0], amps[w, n + 1, 1, 0]),
            node_amplitude(c, amps[w, n, 1, 1], amps[w, n + 1, 1, 1]),
            node_amplitude(c, amps[w, n, 2, 0], amps[w, n + 1, 2, 0]),
            node_amplitude(c, amps[w, n, 2, 1], amps[w, n + 1, 2, 1]),
            node_amplitude(c, amps[w, n, 3, 0], amps[w, n + 1, 3, 0]),
            node_amplitude(c, amps[w, n, 3, 1], amps[w, n + 1, 3, 1]),
            sines[w], cosines[w], sines[W + w], cosines[W + w], kappa)
        U[s, 0, w], U[s, 1, w] = f[0], f[1]
        GS[s, 0, w], GS[s, 1, w], GS[s, 2, w], GS[s, 3, w] = f[2], f[3], f[4], f[5]


@jit
def unit_maps(model, unit, re):
    """Reduce every lane of ``re`` to the maps of its units of ``unit`` steps: re.Gu, re.Phiu, re.Psiu.

    One sweep over the flow's steps (Eq. dynamics linearized, the scheme
    ``model.scheme``); unit u maps R at its start to R at its end,
    R' = Phi_u R + Psi_u b, chained step by step from the identity
    (Phi <- M Phi, Psi <- M Psi + N).  Every stage of every step is evaluated
    for all lanes at once.  The lanes' scratch is allocated here, so that LLVM
    knows it aliases nothing and turns the loops over lanes into SIMD
    instructions; st[:, w] holds (x, y, Phi (4), Psi (4)) of lane w.
    """
    S = n_stages(model.scheme)
    W = re.x0.shape[0]
    n_steps = re.amps.shape[1] - 1
    st = np.empty((10, W))
    U = np.empty((MAX_STAGES, 2, W))
    GS = np.empty((MAX_STAGES, 4, W))
    angles = np.empty(2 * W)
    sines = np.empty(2 * W)
    cosines = np.empty(2 * W)
    for w in range(W):
        st[0, w] = re.x0[w]
        st[1, w] = re.y0[w]
    for n in range(n_steps):
        u, i = divmod(n, unit)
        if i == 0:
            for w in range(W):
                st[2, w], st[3, w], st[4, w], st[5, w] = 1.0, 0.0, 0.0, 1.0
                st[6, w], st[7, w], st[8, w], st[9, w] = 0.0, 0.0, 0.0, 0.0
        for s in range(S):
            _stage_fields(model, re.amps, n, s, st, U, GS, angles, sines, cosines)
        if i == 0:
            for w in range(W):
                for e in range(4):
                    re.Gu[w, u, e] = GS[0, e, w]
        for w in range(W):
            x, y, M, N = tangent_combine(model.scheme, model.dt, st[0, w], st[1, w], U, GS, w)
            p00, p01, p10, p11 = st[2, w], st[3, w], st[4, w], st[5, w]
            q00, q01, q10, q11 = st[6, w], st[7, w], st[8, w], st[9, w]
            # Phi <- M Phi ; Psi <- M Psi + N
            st[2, w] = M[0] * p00 + M[1] * p10
            st[3, w] = M[0] * p01 + M[1] * p11
            st[4, w] = M[2] * p00 + M[3] * p10
            st[5, w] = M[2] * p01 + M[3] * p11
            st[6, w] = M[0] * q00 + M[1] * q10 + N[0]
            st[7, w] = M[0] * q01 + M[1] * q11 + N[1]
            st[8, w] = M[2] * q00 + M[3] * q10 + N[2]
            st[9, w] = M[2] * q01 + M[3] * q11 + N[3]
            st[0, w] = x
            st[1, w] = y
        if i == unit - 1:
            for w in range(W):
                for e in range(4):
                    re.Phiu[w, u, e] = st[2 + e, w]
                    re.Psiu[w, u, e] = st[6 + e, w]
    # the gradient at T_max (node 0 of a step that is not taken): what the agents see at the end
    _stage_fields(model, re.amps, n_steps, 0, st, U, GS, angles, sines, cosines)
    for w in range(W):
        for e in range(4):
            re.Gu[w, n_steps // unit, e] = GS[0, e, w]


@jit_inline
def _then(A, P, Q, B):
    """(A P, A Q + B) for 2x2 matrices as 4-sequences: the maps of a span followed by a span of maps (A, B)."""
    return ((A[0] * P[0] + A[1] * P[2], A[0] * P[1] + A[1] * P[3], A[2] * P[0] + A[3] * P[2], A[2] * P[1] + A[3] * P[3]),
            (A[0] * Q[0] + A[1] * Q[2] + B[0], A[0] * Q[1] + A[1] * Q[3] + B[1],
             A[2] * Q[0] + A[3] * Q[2] + B[2], A[2] * Q[1] + A[3] * Q[3] + B[3]))


@jit
def compose(model, unit, Gu, Phiu, Psiu, w, G, Phi, Psi):
    r"""The interval maps of ``model``'s decision schedule for lane ``w``, composed from the unit maps of a pass.

    The maps of consecutive spans compose exactly (the control b is held over
    the interval): :math:`\Phi_{a+b} = \Phi_b \Phi_a`, :math:`\Psi_{a+b} = \Phi_b \Psi_a + \Psi_b`.
    The pass's units of ``unit`` steps are first chained into the model's own
    units (:func:`map_unit`), these into the intervals, always from the
    identity, so the bits depend on the model's schedule only, not on the pass
    (with model unit = pass unit = 1 this is the step-by-step chain itself).
    Writes G[w] (J+1, 4) (the gradient at each t_j and at the end), Phi[w], Psi[w] (J, 4).
    """
    eye = (1.0, 0.0, 0.0, 1.0)
    zero = (0.0, 0.0, 0.0, 0.0)
    own = model.unit
    ratio = own // unit
    u = 0
    steps = model.steps
    for j in range(steps.shape[0]):
        for e in range(4):
            G[w, j, e] = Gu[w, u, e]
        P, Q = eye, zero
        for _ in range(steps[j] // own):
            Pb, Qb = eye, zero
            for _ in range(ratio):
                Pb, Qb = _then((Phiu[w, u, 0], Phiu[w, u, 1], Phiu[w, u, 2], Phiu[w, u, 3]), Pb, Qb,
                               (Psiu[w, u, 0], Psiu[w, u, 1], Psiu[w, u, 2], Psiu[w, u, 3]))
                u += 1
            P, Q = _then(Pb, P, Q, Qb)
        for e in range(4):
            Phi[w, j, e] = P[e]
            Psi[w, j, e] = Q[e]
    for e in range(4):
        G[w, steps.shape[0], e] = Gu[w, u, e]


@jit
def draw_lanes(rng, model, re, count):
    """Draw the next ``count`` (<= LANES) realizations of ``rng`` into ``re`` and reduce them to unit maps.

    Realization w is ``sampling.draw_realization`` (x0, y0, theta, OU amplitudes)
    in the order of the generator; lanes beyond ``count`` repeat lane 0 (and
    are ignored).  Any model whose schedule the pass's unit divides then
    composes its interval maps from re.Gu, re.Phiu, re.Psiu (:func:`compose`).
    """
    # all the random numbers first, realization after realization, then the OU series of all lanes at once
    for w in range(count):
        re.x0[w], re.y0[w], re.theta[w] = draw_normals(rng, model.L, re.amps[w])
    for w in range(count, re.x0.shape[0]):
        re.x0[w], re.y0[w], re.theta[w] = re.x0[0], re.y0[0], re.theta[0]
        re.amps[w] = re.amps[0]
    ou_from_normals(model.sigma, model.decay, model.noise, re.amps)
    unit_maps(model, (re.amps.shape[1] - 1) // re.Phiu.shape[1], re)


@jit
def pass_maps(rng, models, unit, re, maps, lanes):
    """One flow pass for several decision times: draw the next ``lanes`` realizations of ``rng`` into ``re``,
    reduced to unit maps (:func:`draw_lanes`), and compose the interval maps of every model of ``models``
    for each lane into ``maps[t]`` = (G, Phi, Psi) (:func:`compose`, :func:`allocate_maps`)."""
    draw_lanes(rng, models[0], re, lanes)
    for t in range(len(models)):
        G, Phi, Psi = maps[t]
        for w in range(lanes):
            compose(models[t], unit, re.Gu, re.Phiu, re.Psiu, w, G, Phi, Psi)


@jit
def realize(rng, model, re, count):
    """Draw the next ``count`` (<= LANES) realizations of ``rng`` into ``re`` and reduce them to their maps.

    Realization w is ``sampling.draw_realization`` (x0, y0, theta, OU amplitudes)
    in the order of the generator; lanes beyond ``count`` repeat lane 0 (and
    are ignored).  After the call, any policy's episode on realization w is a
    sequence of :func:`decision` on (re.G[w], re.Phi[w], re.Psi[w]) from
    R = (cos theta, sin theta).
    """
    draw_lanes(rng, model, re, count)
    unit = (re.amps.shape[1] - 1) // re.Phiu.shape[1]
    for w in range(re.x0.shape[0]):
        compose(model, unit, re.Gu, re.Phiu, re.Psiu, w, re.G, re.Phi, re.Psi)


@jit_inline
def observe(G, j, rx, ry, c):
    """The state at decision time t_j seen along R = (rx, ry): Eqs. (long_vel), (perp_vel), cut at (-c, 0, c)."""
    sp, sq = sigmas(G[j, 0], G[j, 1], G[j, 2], G[j, 3], rx, ry)
    return state_index(sp, sq, c)


@jit_inline
def observe_paper(model, G, j, rx, ry, prev_action, prx, pry):
    """The paper's state at t_j seen along R = (rx, ry) (:func:`observe`), in the form every observation model's
    kernel takes: ``prev_action`` (the action taken at t_{j-1}) and (prx, pry) (R at t_{j-1}) are what the
    richer models of :mod:`lagpair.extensions.observations` read; the paper's reads neither."""
    sp, sq = sigmas(G[j, 0], G[j, 1], G[j, 2], G[j, 3], rx, ry)
    return state_index(sp, sq, model.c)


@jit_inline
def advance(model, Phi, Psi, j, rx, ry, action):
    """R(t_{j+1}) = Phi_j R + Psi_j b, b = f (alpha R + gamma R_perp): the move of :func:`decision`."""
    alpha = model.relative[action, 0]
    gamma = model.relative[action, 1]
    f = model.f
    bx = f * (alpha * rx - gamma * ry)
    by = f * (alpha * ry + gamma * rx)
    return (Phi[j, 0] * rx + Phi[j, 1] * ry + Psi[j, 0] * bx + Psi[j, 1] * by,
            Phi[j, 2] * rx + Phi[j, 3] * ry + Psi[j, 2] * bx + Psi[j, 3] * by)


@jit_inline
def decision(model, G, Phi, Psi, j, rx, ry, action):
    """Decision j of the linear model: the pair takes ``action`` from R(t_j) = (rx, ry) for interval j.

    R(t_{j+1}) = Phi_j R + Psi_j b with b = f (alpha R + gamma R_perp) (Eq. dynamics
    linearized, Eq. velocity).  Returns (the paper's state at t_{j+1}, :func:`observe`, R(t_{j+1}), log growth
    ln(|R(t_{j+1})| / |R(t_j)|)); the rewards of the interval are
    ``rewards.separation_reward(log growth)`` and ``model.energy[j, action]`` (``rewards.interval_energy``).
    The learners, which take the logarithms of many growths at once, use the
    parts (:func:`advance`, :func:`observe`) directly.
    """
    nx, ny = advance(model, Phi, Psi, j, rx, ry, action)
    growth = 0.5 * np.log((nx * nx + ny * ny) / (rx * rx + ry * ry))
    return observe(G, j + 1, nx, ny, model.c), nx, ny, growth


@jit_inline
def rescale(rx, ry):
    """Keep |R|^2 inside (2^-400, 2^400) by exact powers of two; returns (rx, ry, k) with R_true = R 2^(200 k)."""
    r2 = rx * rx + ry * ry
    if r2 > _BIG:
        return rx * _DOWN, ry * _DOWN, 1
    if r2 < _SMALL:
        return rx * _UP, ry * _UP, -1
    return rx, ry, 0


@jit_inline
def log_length(rx, ry, k):
    """ln|R_true| for R_true = (rx, ry) 2^(200 k) (see :func:`rescale`)."""
    return 0.5 * np.log(rx * rx + ry * ry) + k * _LOG_STEP


def flow_maps(params, n_flows: int, seed: int, stream: str | int, start: int = 0):
    """The maps of flows start..start+n_flows-1 of (seed, stream): G (V, J+1, 2, 2), Phi, Psi (V, J, 2, 2), theta (V,).

    The same realizations, bit for bit, as every kernel of the package sees
    (for analyses in NumPy that need the maps themselves).
    """
    model = params.model()
    J = params.n_decisions
    G = np.empty((n_flows, J + 1, 4))
    Phi = np.empty((n_flows, J, 4))
    Psi = np.empty((n_flows, J, 4))
    theta = np.empty(n_flows)
    re = allocate_realizations(model)

    def run(rng, offset, count):
        for g in range(0, count, LANES):
            lanes = min(LANES, count - g)
            realize(rng, model, re, lanes)
            v = slice(offset + g, offset + g + lanes)
            G[v], Phi[v], Psi[v], theta[v] = re.G[:lanes], re.Phi[:lanes], re.Psi[:lanes], re.theta[:lanes]

    for_each_block(n_flows, seed, stream, start, run)
    return G.reshape(n_flows, J + 1, 2, 2), Phi.reshape(n_flows, J, 2, 2), Psi.reshape(n_flows, J, 2, 2), theta


# ---------------------------------------------------------------------------
# plain-NumPy references
# ---------------------------------------------------------------------------

def interval_maps_reference(amps, k, dt, x0, y0, steps):
    """Plain-NumPy reference of the maps of :func:`realize` with Heun's scheme: returns (G (J+1,2,2), Phi, Psi (J,2,2)).

    Written from the formulas of Heun's step for the tangent system,
    M = I + dt (G_1 + G_2)/2 + dt^2 G_2 G_1 / 2, N = dt I + dt^2 G_2 / 2, with the
    general wave vectors ``k`` and NumPy's sine and cosine.
    """
    J = len(steps)
    G_dec, Phi, Psi = np.zeros((J + 1, 2, 2)), np.zeros((J, 2, 2)), np.zeros((J, 2, 2))
    X = np.array([x0, y0], dtype=float)
    eye = np.eye(2)
    n = 0
    for j, m in enumerate(steps):
        P, Q = eye.copy(), np.zeros((2, 2))
        for i in range(m):
            u1, G1 = velocity_gradient_reference(amps[n], X, k)
            if i == 0:
                G_dec[j] = G1
            u2, G2 = velocity_gradient_reference(amps[n + 1], X + dt * u1, k)
            M = eye + 0.5 * dt * (G1 + G2) + 0.5 * dt**2 * G2 @ G1
            N = dt * eye + 0.5 * dt**2 * G2
            P, Q = M @ P, M @ Q + N
            X = X + 0.5 * dt * (u1 + u2)
            n += 1
        Phi[j], Psi[j] = P, Q
    G_dec[J] = velocity_gradient_reference(amps[n], X, k)[1]
    return G_dec, Phi, Psi


def episode_reference(G_dec, Phi, Psi, theta, policy, relative, swimmers, steps, dt, f, c, lam_norm, T_max,
                      state_of=None):
    """Plain-NumPy episode of a policy table on one realization's maps (G (J+1,2,2), Phi, Psi (J,2,2)).

    ``policy`` is a table over the paper's 16 states (``states.state_of_sigmas``) or, with ``state_of``, over
    the states ``state_of(sigma_par, sigma_perp, omega, prev_action, prev_par, prev_perp)`` of another
    observation model (``extensions.observations.observation_of_sigmas``; None for the previous decision's
    values at the first).

    Unit separation n renormalized at each decision, r_lambda and r_E summed
    decision by decision (Eqs. rlambda, rE).  Returns (R_lambda, R_E, states,
    actions, log growths, sigma_par, sigma_perp) of the episode.
    """
    n = np.array([np.cos(theta), np.sin(theta)])
    R_lambda = R_E = 0.0
    J = len(steps)
    states, actions = np.empty(J, dtype=np.int64), np.empty(J, dtype=np.int64)
    growth, sig_par, sig_perp = np.empty(J), np.empty(J), np.empty(J)
    for j in range(J):
        perp = np.array([-n[1], n[0]])
        Gn = G_dec[j] @ n
        sig_par[j], sig_perp[j] = n @ Gn, perp @ Gn
        if state_of is None:
            s = int(state_of_sigmas(sig_par[j], sig_perp[j], c))
        else:
            prev = (None, None, None) if j == 0 else (actions[j - 1], sig_par[j - 1], sig_perp[j - 1])
            s = int(state_of(sig_par[j], sig_perp[j], G_dec[j, 1, 0] - G_dec[j, 0, 1], *prev))
        a = int(policy[s])
        b = f * (relative[a, 0] * n + relative[a, 1] * perp)
        R = Phi[j] @ n + Psi[j] @ b
        r = np.linalg.norm(R)
        growth[j] = np.log(r)
        R_lambda -= np.log(r) / T_max
        R_E -= lam_norm * steps[j] * dt * swimmers[a] / T_max
        n = R / r
        states[j], actions[j] = s, a
    return R_lambda, R_E, states, actions, growth, sig_par, sig_perp
