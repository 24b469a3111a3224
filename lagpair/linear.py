r"""The exact linearized (tangent) model of the controlled pair.

As the initial separation goes to zero, agent 1 becomes a tracer X(t) and the
separation vector R = X_2 - X_1 obeys (Eq. dynamics linearized, Eq. velocity)

.. math::  \dot{\mathbf R} = G(\mathbf X(t), t)\,\mathbf R + f\,|\mathbf R(t_j)|\,(\hat{\mathbf p}_2 - \hat{\mathbf p}_1)(t_j),
           \qquad t_j \le t < t_j + \tau,

where G is the velocity gradient.  Both terms are linear in R, and the
rewards of Eq. (rlambda) depend only on ratios |R(t_{j+1})| / |R(t_j)|, so R
can be renormalized to unit length at each decision.  Heun's step of the joint
system (X, R) is linear in (R, b) with b the frozen control velocity:

    R_{n+1} = M_n R_n + N_n b,   M_n = I + dt (G_1 + G_2)/2 + dt^2 G_2 G_1 / 2,   N_n = dt I + dt^2 G_2 / 2,

with G_1 = G(X_n, A_n) and G_2 = G(X_n + dt u_n, A_{n+1}).  Chaining the steps of
interval j gives R(t_{j+1}) = Phi_j R(t_j) + Psi_j b_j.  The matrices
(G(t_j), Phi_j, Psi_j) do not depend on the policy: one flow realization is
reduced to 12 numbers per decision and then serves any number of policies at a
cost of a few dozen flops per decision.  This is exact (to round-off) for the
Heun-discretized tangent dynamics, not an approximation of it.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .flow import velocity_gradient, velocity_gradient_reference
from .sampling import draw_realization
from .states import sigmas_linear, state_index

__all__ = [
    "interval_maps",
    "interval_maps_reference",
    "linear_decision",
    "linear_episode",
    "linear_episode_reference",
    "allocate_realization",
    "realize",
]


@njit(cache=True)
def interval_maps(amps, k, dt, x0, y0, steps, G_dec, Phi, Psi):
    """Fill G_dec, Phi, Psi (J, 2, 2) for one realization; returns the tracer's final (x, y).

    ``amps`` (n+1, 4, 2) are the OU amplitudes on the dt grid, ``steps`` (J,)
    the number of steps of each decision interval (``conventions.decision_steps``).
    """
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


def interval_maps_reference(amps, k, dt, x0, y0, steps):
    """Plain-NumPy reference of :func:`interval_maps`: returns (G_dec, Phi, Psi)."""
    J = len(steps)
    G_dec, Phi, Psi = np.zeros((J, 2, 2)), np.zeros((J, 2, 2)), np.zeros((J, 2, 2))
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
    return G_dec, Phi, Psi


@njit(cache=True)
def linear_decision(G_j, Phi_j, Psi_j, nx, ny, action, relative, f, c):
    """One decision of the linear model from unit separation n = (nx, ny).

    Returns (state, new_nx, new_ny, log_growth) where the state is measured at
    t_j, ``action`` is applied for the interval and log_growth = ln(|R(t_{j+1})|/|R(t_j)|).
    If ``action`` < 0 the state is returned with no step (for policies: look up, then call again).
    """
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
    """Cumulative rewards (R_lambda, R_E) of one episode of a policy table (16,) in the linear model.

    R_lambda = sum_j r_lambda(t_j), Eq. (rlambda) and (Rtot);  R_E = sum_j r_E(t_j), Eq. (rE),
    with tau_j = steps[j] * dt the duration of interval j.
    """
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


def linear_episode_reference(G_dec, Phi, Psi, theta, policy, relative, swimmers, steps, dt, f, c, lam_norm, T_max):
    """Plain-NumPy reference of :func:`linear_episode`; also returns the visited states and actions."""
    from .states import state_of_sigmas

    n = np.array([np.cos(theta), np.sin(theta)])
    R_lambda = R_E = 0.0
    states, actions = [], []
    for j in range(len(steps)):
        perp = np.array([-n[1], n[0]])
        Gn = G_dec[j] @ n
        s = int(state_of_sigmas(n @ Gn, perp @ Gn, c))
        a = int(policy[s])
        b = f * (relative[a, 0] * n + relative[a, 1] * perp)
        R = Phi[j] @ n + Psi[j] @ b
        r = np.linalg.norm(R)
        R_lambda -= np.log(r) / T_max
        R_E -= lam_norm * steps[j] * dt * swimmers[a] / T_max
        n = R / r
        states.append(s)
        actions.append(a)
    return R_lambda, R_E, np.array(states), np.array(actions)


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
    """Draw the next realization of ``rng`` and reduce it to its per-decision maps; returns theta.

    ``sampling.draw_realization`` (x0, y0, theta, OU amplitudes) followed by
    :func:`interval_maps`: after this call, any policy's episode on this flow is
    :func:`linear_episode` (G_dec, Phi, Psi, theta, ...).
    """
    x0, y0, theta = draw_realization(rng, L, sigma, decay, noise, amps)
    interval_maps(amps, k, dt, x0, y0, steps, G_dec, Phi, Psi)
    return theta
