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

The tableaux are written out in :func:`stage_point` (a), :func:`node` (c),
:func:`n_stages` and :func:`tangent_combine` / :func:`pair_step` (b), where the
kernels need them as constants.

Two systems are stepped, both for Eq. (dynamics):

* the **tracer and its tangent map** (the linear model, :mod:`lagpair.linear`, and
  Benettin's method, :mod:`lagpair.lyapunov`): dX/dt = u(X, t) and
  dR/dt = G(X, t) R + b with b frozen; since the system is linear in (R, b),
  one step is R_{n+1} = M R_n + N b, and :func:`tangent_combine` builds (M, N)
  from the stage gradients: K_s = G_s (I + dt sum_r a_sr K_r),
  L_s = I + dt G_s sum_r a_sr L_r, M = I + dt sum_s b_s K_s, N = dt sum_s b_s L_s.
  For Heun this gives M = I + dt (G_1 + G_2)/2 + dt^2 G_2 G_1 / 2 and N = dt I + dt^2 G_2 / 2.
* **two tracers** at finite separation with frozen control velocities
  (:mod:`lagpair.pair`, and the renormalized pair of :mod:`lagpair.lyapunov`):
  X_1 and R = X_2 - X_1 are stepped (R kept apart for precision), :func:`pair_step`.

The stage evaluations of the tangent system are batched over realizations in
:func:`lagpair.linear.realization_maps` (for SIMD sines and cosines); the
combination of stages is this module's :func:`tangent_combine` there as in
the scalar :func:`tangent_step`.
"""
from __future__ import annotations

from ._jit import jit, jit_inline
from .flow import velocity, velocity_gradient
from .validation import check_choice

__all__ = ["SCHEMES", "EULER", "HEUN", "RK4", "MAX_STAGES", "scheme_index", "n_stages", "node",
           "stage_amplitudes", "stage_point", "tangent_combine", "tangent_step", "pair_step"]

SCHEMES = ("euler", "heun", "rk4")
EULER, HEUN, RK4 = 0, 1, 2
MAX_STAGES = 4


def scheme_index(scheme: str) -> int:
    """The integer code of ``scheme`` that the kernels take (EULER, HEUN, RK4)."""
    check_choice("integrator", scheme, SCHEMES)
    return SCHEMES.index(scheme)


@jit_inline
def stage_amplitudes(c, A0, Am, A1):
    """The amplitudes at node c of the step: A_n (c = 0), A_{n+1} (c = 1), their mean otherwise (c = 1/2)."""
    if c == 0.0:
        return A0
    if c == 1.0:
        return A1
    return Am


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
def _row(G, lane, s):
    return (G[s, 0, lane], G[s, 1, lane], G[s, 2, lane], G[s, 3, lane])


@jit_inline
def tangent_combine(scheme, dt, x, y, U, G, lane):
    """One step of the tracer and its tangent map from the stage velocities U (S, 2, W) and gradients G (S, 4, W).

    G[s, :, lane] is (G_00, G_01, G_10, G_11) of stage s.  The arrays are indexed
    by ``lane`` rather than sliced (no views in hot loops; lanes last, so that a
    loop over lanes reads contiguous memory and vectorizes).  Returns (x', y', M, N) with M, N
    4-tuples and R' = M R + N b.  The formulas are those of the module docstring,
    K_s = G_s (I + dt sum_r a_sr K_r), L_s = I + dt G_s sum_r a_sr L_r, written out
    for each tableau:
    euler: M = I + dt G_1, N = dt I;
    heun: M = I + dt (G_1 + G_2)/2 + dt^2 G_2 G_1 / 2, N = dt I + dt^2 G_2 / 2;
    rk4: M = I + dt (K_1 + 2 K_2 + 2 K_3 + K_4)/6, N = dt (L_1 + 2 L_2 + 2 L_3 + L_4)/6.
    """
    G1 = _row(G, lane, 0)
    if scheme == EULER:
        return (x + dt * U[0, 0, lane], y + dt * U[0, 1, lane], _eye_plus(dt, G1), (dt, 0.0, 0.0, dt))
    if scheme == HEUN:
        G2 = _row(G, lane, 1)
        K2 = _mul(G2, _eye_plus(dt, G1))
        h = 0.5 * dt
        M = (1.0 + h * (G1[0] + K2[0]), h * (G1[1] + K2[1]), h * (G1[2] + K2[2]), 1.0 + h * (G1[3] + K2[3]))
        N = (dt + h * dt * G2[0], h * dt * G2[1], h * dt * G2[2], dt + h * dt * G2[3])
        return x + h * (U[0, 0, lane] + U[1, 0, lane]), y + h * (U[0, 1, lane] + U[1, 1, lane]), M, N
    G2 = _row(G, lane, 1)
    G3 = _row(G, lane, 2)
    G4 = _row(G, lane, 3)
    h = 0.5 * dt
    K1 = G1
    K2 = _mul(G2, _eye_plus(h, K1))
    K3 = _mul(G3, _eye_plus(h, K2))
    K4 = _mul(G4, _eye_plus(dt, K3))
    L2 = _eye_plus(h, G2)
    L3 = _eye_plus(h, _mul(G3, L2))
    L4 = _eye_plus(dt, _mul(G4, L3))
    d6 = dt / 6.0
    M = (1.0 + d6 * (K1[0] + 2.0 * K2[0] + 2.0 * K3[0] + K4[0]), d6 * (K1[1] + 2.0 * K2[1] + 2.0 * K3[1] + K4[1]),
         d6 * (K1[2] + 2.0 * K2[2] + 2.0 * K3[2] + K4[2]), 1.0 + d6 * (K1[3] + 2.0 * K2[3] + 2.0 * K3[3] + K4[3]))
    N = (d6 * (1.0 + 2.0 * L2[0] + 2.0 * L3[0] + L4[0]), d6 * (2.0 * L2[1] + 2.0 * L3[1] + L4[1]),
         d6 * (2.0 * L2[2] + 2.0 * L3[2] + L4[2]), d6 * (1.0 + 2.0 * L2[3] + 2.0 * L3[3] + L4[3]))
    xs = x + d6 * (U[0, 0, lane] + 2.0 * U[1, 0, lane] + 2.0 * U[2, 0, lane] + U[3, 0, lane])
    ys = y + d6 * (U[0, 1, lane] + 2.0 * U[1, 1, lane] + 2.0 * U[2, 1, lane] + U[3, 1, lane])
    return xs, ys, M, N


@jit_inline
def stage_point(scheme, s, dt, x, y, U, lane):
    """Where stage s of the tracer evaluates the field: X + dt sum_{r<s} a_sr U[r, :, lane] (the tableau's row s)."""
    if s == 0:
        return x, y
    if scheme == HEUN:
        return x + dt * U[0, 0, lane], y + dt * U[0, 1, lane]
    # rk4: a_21 = a_32 = 1/2, a_43 = 1
    h = dt if s == 3 else 0.5 * dt
    return x + h * U[s - 1, 0, lane], y + h * U[s - 1, 1, lane]


@jit
def tangent_step(scheme, A0, Am, A1, kappa, dt, x, y, U, G):
    """One step of a tracer and its tangent map at one point: the stages evaluated, then :func:`tangent_combine`.

    ``scheme`` is a code of ``SCHEMES``; ``Am`` = (A0 + A1)/2 is used by nodes c = 1/2
    only; U (4, 2, 1) and G (4, 4, 1) are scratch.  After the call G[0, :, 0] holds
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


@jit
def pair_step(scheme, A0, Am, A1, kappa, dt, x, y, rx, ry, c1x, c1y, c2x, c2y, V):
    """One step of two tracers, X_1 = (x, y) and X_2 = X_1 + R with R = (rx, ry), each with its frozen control velocity.

    dX_1/dt = u(X_1) + c_1, dR/dt = (u(X_2) + c_2) - (u(X_1) + c_1) (Eqs. dynamics,
    velocity), by the tableau of ``scheme`` (a code of ``SCHEMES``).  V (4, 4) is
    scratch for the stage slopes.  Returns (x', y', rx', ry').
    """
    S = n_stages(scheme)
    for s in range(S):
        xs, ys, qx, qy = x, y, rx, ry
        if s > 0:
            h = dt if (scheme == HEUN or s == 3) else 0.5 * dt
            xs += h * V[s - 1, 0]
            ys += h * V[s - 1, 1]
            qx += h * V[s - 1, 2]
            qy += h * V[s - 1, 3]
        A = stage_amplitudes(node(scheme, s), A0, Am, A1)
        u1x, u1y = velocity(A, kappa, xs, ys)
        u2x, u2y = velocity(A, kappa, xs + qx, ys + qy)
        V[s, 0] = u1x + c1x
        V[s, 1] = u1y + c1y
        V[s, 2] = (u2x + c2x) - V[s, 0]
        V[s, 3] = (u2y + c2y) - V[s, 1]
    if scheme == EULER:
        return x + dt * V[0, 0], y + dt * V[0, 1], rx + dt * V[0, 2], ry + dt * V[0, 3]
    if scheme == HEUN:
        h = 0.5 * dt
        return (x + h * (V[0, 0] + V[1, 0]), y + h * (V[0, 1] + V[1, 1]),
                rx + h * (V[0, 2] + V[1, 2]), ry + h * (V[0, 3] + V[1, 3]))
    d6 = dt / 6.0
    return (x + d6 * (V[0, 0] + 2.0 * V[1, 0] + 2.0 * V[2, 0] + V[3, 0]),
            y + d6 * (V[0, 1] + 2.0 * V[1, 1] + 2.0 * V[2, 1] + V[3, 1]),
            rx + d6 * (V[0, 2] + 2.0 * V[1, 2] + 2.0 * V[2, 2] + V[3, 2]),
            ry + d6 * (V[0, 3] + 2.0 * V[1, 3] + 2.0 * V[2, 3] + V[3, 3]))
