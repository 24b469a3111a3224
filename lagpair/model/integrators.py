r"""The time steppers of every model: explicit Runge-Kutta schemes, each written once from its Butcher tableau.

A scheme is its tableau (a, b, c): stage s evaluates the field at
:math:`X_s = X + dt \sum_{r<s} a_{sr} k_r` with the OU amplitudes at
:math:`t_n + c_s\,dt`, and the step is :math:`X_{n+1} = X + dt \sum_s b_s k_s`.
The amplitudes live on the dt grid, so a node c = 1/2 uses their mean
:math:`(A_n + A_{n+1})/2`.  ``SCHEMES``:

* ``"euler"``: one stage at A_n (a = [[0]], b = [1], c = [0]);
* ``"heun"`` (``conventions.INTEGRATOR``): the explicit trapezoid, field at A_n
  and at the Euler predictor with A_{n+1} (a_21 = 1, b = [1/2, 1/2], c = [0, 1]);
* ``"rk4"``: the classical fourth-order scheme (a_21 = a_32 = 1/2, a_43 = 1,
  b = [1/6, 1/3, 1/3, 1/6], c = [0, 1/2, 1/2, 1]).

Each tableau is written once, as the constants the kernels need: a in
:func:`stage_step` (every row of these schemes has one entry, a_{s,s-1}), b in
:func:`step_increment`, c in :func:`node` (with :func:`mid_amplitude`, the
amplitudes at c = 1/2) and the size in :func:`n_stages`.  :func:`stage_point`,
:func:`tangent_combine` and :func:`pair_step` are written with them.

Two systems are stepped, both for Eq. (dynamics):

* the **tracer and its tangent map** (the linear model, :mod:`lagpair.model.linear`, and
  Benettin's method, :mod:`lagpair.chaos.lyapunov`): dX/dt = u(X, t) and
  dR/dt = G(X, t) R + b with b frozen; since the system is linear in (R, b),
  one step is R_{n+1} = M R_n + N b, and :func:`tangent_combine` builds (M, N)
  from the stage gradients: K_s = G_s (I + dt sum_r a_sr K_r),
  L_s = I + dt G_s sum_r a_sr L_r, M = I + dt sum_s b_s K_s, N = dt sum_s b_s L_s.
  For Heun this gives M = I + dt (G_1 + G_2)/2 + dt^2 G_2 G_1 / 2 and N = dt I + dt^2 G_2 / 2.
* **two tracers** at finite separation with frozen control velocities
  (:mod:`lagpair.model.pair`, and the renormalized pair of :mod:`lagpair.chaos.lyapunov`):
  X_1 and R = X_2 - X_1 are stepped (R kept apart for precision), :func:`pair_step`.

The stage evaluations of the tangent system are batched over realizations in
:func:`lagpair.model.linear.unit_maps` (for SIMD sines and cosines); the
combination of stages is this module's :func:`tangent_combine` there as in
the scalar :func:`tangent_step`.
"""
from __future__ import annotations

from lagpair._runtime.jit import jit, jit_inline
from lagpair.model.flow import velocity, velocity_gradient
from lagpair._runtime.checks import check_choice

__all__ = ["SCHEMES", "EULER", "HEUN", "RK4", "MAX_STAGES", "scheme_index", "n_stages", "node", "stage_step",
           "step_increment", "mid_amplitude", "mid_amplitudes", "node_amplitude", "stage_amplitudes", "stage_point",
           "tangent_combine", "tangent_step", "pair_step"]

SCHEMES = ("euler", "heun", "rk4")
EULER, HEUN, RK4 = 0, 1, 2
MAX_STAGES = 4
#: The 2x2 identity as a 4-tuple (row-major), the tangent map's L_1.
_EYE = (1.0, 0.0, 0.0, 1.0)


def scheme_index(scheme: str) -> int:
    """The integer code of ``scheme`` that the kernels take (EULER, HEUN, RK4)."""
    check_choice("integrator", scheme, SCHEMES)
    return SCHEMES.index(scheme)


@jit_inline
def n_stages(scheme):
    """Number of stages of the scheme with code ``scheme`` (its tableau's size)."""
    return 1 if scheme == EULER else (2 if scheme == HEUN else 4)


@jit_inline
def node(scheme, s):
    """c_s of the tableau: 0 at the first stage, 1 at the last one of heun and rk4, 1/2 in between."""
    if s == 0:
        return 0.0
    if scheme == HEUN or s == 3:
        return 1.0
    return 0.5


@jit_inline
def stage_step(scheme, s, dt):
    """dt a_{s,s-1}, the tableau's row s >= 1 times dt: its one entry (heun a_21 = 1; rk4 a_21 = a_32 = 1/2, a_43 = 1).

    Stage s of these schemes evaluates the field at X + dt a_{s,s-1} k_{s-1}.
    """
    return dt if (scheme == HEUN or s == 3) else 0.5 * dt


@jit_inline
def step_increment(scheme, dt, k1, k2, k3, k4):
    """dt sum_s b_s k_s, the increment of a step from the stage slopes k_s (the tableau's b).

    euler b = [1], heun b = [1/2, 1/2], rk4 b = [1/6, 1/3, 1/3, 1/6]; the slopes
    beyond the scheme's stages are not read.
    """
    if scheme == EULER:
        return dt * k1
    if scheme == HEUN:
        return (0.5 * dt) * (k1 + k2)
    return (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@jit_inline
def mid_amplitude(a0, a1):
    """(A_n + A_{n+1})/2 of one amplitude component: the OU amplitude at a node c = 1/2 of the step.

    The amplitudes live on the dt grid (Eq. Amplitudes, exact update), so RK4's
    mid-step stages take the mean of the two ends.
    """
    return 0.5 * (a0 + a1)


@jit_inline
def mid_amplitudes(A0, A1, out):
    """Fill ``out`` (modes, 2) with :func:`mid_amplitude` of the amplitudes A0 = A_n and A1 = A_{n+1}; returns it."""
    for m in range(out.shape[0]):
        for r in range(out.shape[1]):
            out[m, r] = mid_amplitude(A0[m, r], A1[m, r])
    return out


@jit_inline
def stage_amplitudes(c, A0, Am, A1):
    """The amplitudes at node c of the step: A_n (c = 0), A_{n+1} (c = 1), Am = :func:`mid_amplitudes` (c = 1/2).

    Arrays (modes, 2), or one component each (:func:`node_amplitude`).
    """
    if c == 0.0:
        return A0
    if c == 1.0:
        return A1
    return Am


@jit_inline
def node_amplitude(c, a0, a1):
    """One amplitude component at node c of the step (:func:`stage_amplitudes` of a0 = A_n, a1 = A_{n+1})."""
    return stage_amplitudes(c, a0, mid_amplitude(a0, a1), a1)


@jit_inline
def _mul(A, B):
    """2x2 product of matrices stored as 4-tuples (row-major)."""
    return (A[0] * B[0] + A[1] * B[2], A[0] * B[1] + A[1] * B[3],
            A[2] * B[0] + A[3] * B[2], A[2] * B[1] + A[3] * B[3])


@jit_inline
def _eye_plus(h, A):
    """I + h A for a 4-tuple matrix."""
    return (1.0 + h * A[0], h * A[1], h * A[2], 1.0 + h * A[3])


@jit_inline
def _combine(scheme, dt, diagonal, K1, K2, K3, K4):
    """diagonal I + dt sum_s b_s K_s for 4-tuple matrices K_s (:func:`step_increment` entry by entry)."""
    return (diagonal + step_increment(scheme, dt, K1[0], K2[0], K3[0], K4[0]),
            step_increment(scheme, dt, K1[1], K2[1], K3[1], K4[1]),
            step_increment(scheme, dt, K1[2], K2[2], K3[2], K4[2]),
            diagonal + step_increment(scheme, dt, K1[3], K2[3], K3[3], K4[3]))


@jit_inline
def _row(G, lane, s):
    return (G[s, 0, lane], G[s, 1, lane], G[s, 2, lane], G[s, 3, lane])


@jit_inline
def tangent_combine(scheme, dt, x, y, U, G, lane):
    """One step of the tracer and its tangent map from the stage velocities U (S, 2, W) and gradients G (S, 4, W).

    G[s, :, lane] is (G_00, G_01, G_10, G_11) of stage s.  The arrays are indexed
    by ``lane`` rather than sliced (no views in hot loops; lanes last, so that a
    loop over lanes reads contiguous memory and vectorizes).  Returns (x', y', M, N) with M, N
    4-tuples and R' = M R + N b.  The formulas are those of the module docstring,
    K_s = G_s (I + dt a_{s,s-1} K_{s-1}), L_s = I + dt a_{s,s-1} G_s L_{s-1},
    M = I + dt sum_s b_s K_s, N = dt sum_s b_s L_s, with the tableau's a
    (:func:`stage_step`) and b (:func:`step_increment`); Heun's N is summed in
    closed form, N = dt I + dt^2 G_2 / 2 (and M = I + dt (G_1 + G_2)/2 + dt^2 G_2 G_1 / 2).
    """
    xs = x + step_increment(scheme, dt, U[0, 0, lane], U[1, 0, lane], U[2, 0, lane], U[3, 0, lane])
    ys = y + step_increment(scheme, dt, U[0, 1, lane], U[1, 1, lane], U[2, 1, lane], U[3, 1, lane])
    K1 = _row(G, lane, 0)
    if scheme == EULER:
        return xs, ys, _combine(scheme, dt, 1.0, K1, K1, K1, K1), _combine(scheme, dt, 0.0, _EYE, _EYE, _EYE, _EYE)
    a21 = stage_step(scheme, 1, dt)
    G2 = _row(G, lane, 1)
    K2 = _mul(G2, _eye_plus(a21, K1))
    if scheme == HEUN:
        # N = dt (b_1 L_1 + b_2 L_2) with L_1 = I, L_2 = I + dt a_21 G_2, summed in closed form:
        # dt (b_1 + b_2) I + (dt b_2)(dt a_21) G_2
        n_eye = step_increment(scheme, dt, 1.0, 1.0, 0.0, 0.0)
        n_G = step_increment(scheme, dt, 0.0, a21, 0.0, 0.0)
        N = (n_eye + n_G * G2[0], n_G * G2[1], n_G * G2[2], n_eye + n_G * G2[3])
        return xs, ys, _combine(scheme, dt, 1.0, K1, K2, K2, K2), N
    a32, a43 = stage_step(scheme, 2, dt), stage_step(scheme, 3, dt)
    G3 = _row(G, lane, 2)
    G4 = _row(G, lane, 3)
    K3 = _mul(G3, _eye_plus(a32, K2))
    K4 = _mul(G4, _eye_plus(a43, K3))
    L2 = _eye_plus(a21, G2)
    L3 = _eye_plus(a32, _mul(G3, L2))
    L4 = _eye_plus(a43, _mul(G4, L3))
    return xs, ys, _combine(scheme, dt, 1.0, K1, K2, K3, K4), _combine(scheme, dt, 0.0, _EYE, L2, L3, L4)


@jit_inline
def stage_point(scheme, s, dt, x, y, U, lane):
    """Where stage s evaluates the field: X + dt sum_{r<s} a_sr U[r, :, lane] (the tableau's row s, :func:`stage_step`).

    U (S, 2, W) holds the stage slopes of W vectors X = (x, y) side by side.
    """
    if s == 0:
        return x, y
    h = stage_step(scheme, s, dt)
    return x + h * U[s - 1, 0, lane], y + h * U[s - 1, 1, lane]


@jit
def tangent_step(scheme, A0, Am, A1, kappa, dt, x, y, U, G):
    """One step of a tracer and its tangent map at one point: the stages evaluated, then :func:`tangent_combine`.

    ``scheme`` is a code of ``SCHEMES``; ``Am`` = (A0 + A1)/2 (:func:`mid_amplitudes`) is
    used by nodes c = 1/2 only; U (4, 2, 1) and G (4, 4, 1) are scratch.  After the call G[0, :, 0] holds
    the gradient at the start of the step.  Returns (x', y', M, N) as :func:`tangent_combine`.
    """
    for s in range(n_stages(scheme)):
        xs, ys = stage_point(scheme, s, dt, x, y, U, 0)
        ux, uy, g00, g01, g10, g11 = velocity_gradient(stage_amplitudes(node(scheme, s), A0, Am, A1), kappa, xs, ys)
        U[s, 0, 0] = ux
        U[s, 1, 0] = uy
        G[s, 0, 0] = g00
        G[s, 1, 0] = g01
        G[s, 2, 0] = g10
        G[s, 3, 0] = g11
    return tangent_combine(scheme, dt, x, y, U, G, 0)


@jit
def pair_step(scheme, A0, Am, A1, kappa, dt, x, y, rx, ry, c1x, c1y, c2x, c2y, V):
    """One step of two tracers, X_1 = (x, y) and X_2 = X_1 + R with R = (rx, ry), each with its frozen control velocity.

    dX_1/dt = u(X_1) + c_1, dR/dt = (u(X_2) + c_2) - (u(X_1) + c_1) (Eqs. dynamics,
    velocity), by the tableau of ``scheme`` (a code of ``SCHEMES``).  V (MAX_STAGES, 2, 2)
    is scratch for the stage slopes: V[s, :, 0] of X_1, V[s, :, 1] of R (two
    vectors side by side, as :func:`stage_point` reads them).  ``Am`` = (A0 + A1)/2
    (:func:`mid_amplitudes`) is used by nodes c = 1/2 only.  Returns (x', y', rx', ry').
    """
    for s in range(n_stages(scheme)):
        xs, ys = stage_point(scheme, s, dt, x, y, V, 0)
        qx, qy = stage_point(scheme, s, dt, rx, ry, V, 1)
        A = stage_amplitudes(node(scheme, s), A0, Am, A1)
        u1x, u1y = velocity(A, kappa, xs, ys)
        u2x, u2y = velocity(A, kappa, xs + qx, ys + qy)
        V[s, 0, 0] = u1x + c1x
        V[s, 1, 0] = u1y + c1y
        V[s, 0, 1] = (u2x + c2x) - V[s, 0, 0]
        V[s, 1, 1] = (u2y + c2y) - V[s, 1, 0]
    return (x + step_increment(scheme, dt, V[0, 0, 0], V[1, 0, 0], V[2, 0, 0], V[3, 0, 0]),
            y + step_increment(scheme, dt, V[0, 1, 0], V[1, 1, 0], V[2, 1, 0], V[3, 1, 0]),
            rx + step_increment(scheme, dt, V[0, 0, 1], V[1, 0, 1], V[2, 0, 1], V[3, 0, 1]),
            ry + step_increment(scheme, dt, V[0, 1, 1], V[1, 1, 1], V[2, 1, 1], V[3, 1, 1]))
