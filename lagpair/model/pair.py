r"""The two-particle model of Eq. (dynamics) at finite separation.

Both agents are integrated in the flow, each with its own control velocity
U_alpha = F_alpha dX(t_j) p_alpha(t_j) (Eq. velocity), frozen between decisions.
The state uses the measured velocity difference, Eqs. (long_vel) and (perp_vel).
We integrate agent 1's position X_1 and the separation R = X_2 - X_1 (rather
than X_2) so that a tiny separation keeps its full precision, with the scheme
of ``ControlParams.integrator`` (:func:`lagpair.model.integrators.pair_step`).  The
linear model (:mod:`lagpair.model.linear`) is the limit dX(0) -> 0 of this one.
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.jit import jit
from lagpair.model.flow import velocity, velocity_gradient_reference
from lagpair.model.integrators import MAX_STAGES, mid_amplitudes, pair_step
from lagpair.model.rewards import separation_reward
from lagpair.model.states import state_index, state_of_sigmas

__all__ = ["pair_episode", "pair_episode_reference"]


@jit
def pair_episode(model, amps, x0, y0, theta, policy):
    """Cumulative rewards (R_lambda, R_E, final separation) of one episode in the two-particle model.

    ``amps`` (n+1, 4, 2) are the realization's OU amplitudes; R_lambda and R_E are
    summed decision by decision, Eqs. (rlambda), (rE).
    """
    kappa, dt, f, directions = model.kappa, model.dt, model.f, model.directions
    x1 = x0
    y1 = y0
    rx = model.delta0 * np.cos(theta)
    ry = model.delta0 * np.sin(theta)
    V = np.empty((MAX_STAGES, 2, 2))
    mid = np.empty((amps.shape[1], 2))
    R_lambda = 0.0
    R_E = 0.0
    n = 0
    for j in range(model.steps.shape[0]):
        d = np.sqrt(rx * rx + ry * ry)
        nx = rx / d
        ny = ry / d
        u1x, u1y = velocity(amps[n], kappa, x1, y1)
        u2x, u2y = velocity(amps[n], kappa, x1 + rx, y1 + ry)
        dux = (u2x - u1x) / d
        duy = (u2y - u1y) / d
        a = policy[state_index(dux * nx + duy * ny, -dux * ny + duy * nx, model.c)]
        # lab-frame control velocities of the two agents, frozen for the interval
        c1x = f * d * (directions[a, 0, 0] * nx - directions[a, 0, 1] * ny)
        c1y = f * d * (directions[a, 0, 0] * ny + directions[a, 0, 1] * nx)
        c2x = f * d * (directions[a, 1, 0] * nx - directions[a, 1, 1] * ny)
        c2y = f * d * (directions[a, 1, 0] * ny + directions[a, 1, 1] * nx)
        for _ in range(model.steps[j]):
            mid_amplitudes(amps[n], amps[n + 1], mid)
            x1, y1, rx, ry = pair_step(model.scheme, amps[n], mid, amps[n + 1], kappa, dt, x1, y1, rx, ry,
                                       c1x, c1y, c2x, c2y, V)
            n += 1
        d_new = np.sqrt(rx * rx + ry * ry)
        R_lambda += separation_reward(np.log(d_new / d), model.T_max)
        R_E += model.energy[j, a]
    return R_lambda, R_E, np.sqrt(rx * rx + ry * ry)


def pair_episode_reference(amps, k, dt, x0, y0, theta, delta0, policy, directions, swimmers, steps, f, c, lam_norm,
                           T_max):
    """Plain-NumPy reference of :func:`pair_episode` with Heun's scheme; also returns the trajectories X_1(t), X_2(t).

    General wave vectors ``k`` and NumPy's sine and cosine; the two positions
    are stepped as such (X_2 = X_1 + R formed at each stage).
    """
    X1 = np.array([x0, y0], dtype=float)
    R = delta0 * np.array([np.cos(theta), np.sin(theta)])
    R_lambda = R_E = 0.0
    n = 0
    path1, path2 = [X1.copy()], [X1 + R]

    def vel(A, X):
        return velocity_gradient_reference(A, X, k)[0]

    for m in steps:
        d = np.linalg.norm(R)
        e, perp = R / d, np.array([-R[1], R[0]]) / d
        du = (vel(amps[n], X1 + R) - vel(amps[n], X1)) / d
        s = int(state_of_sigmas(du @ e, du @ perp, c))
        a = int(policy[s])
        U1 = f * d * (directions[a, 0, 0] * e + directions[a, 0, 1] * perp)
        U2 = f * d * (directions[a, 1, 0] * e + directions[a, 1, 1] * perp)
        for _ in range(m):
            X2 = X1 + R
            v1, v2 = vel(amps[n], X1) + U1, vel(amps[n], X2) + U2
            P1, P2 = X1 + dt * v1, X2 + dt * v2
            w1, w2 = vel(amps[n + 1], P1) + U1, vel(amps[n + 1], P1 + (P2 - P1)) + U2
            X1, R = X1 + 0.5 * dt * (v1 + w1), R + 0.5 * dt * ((v2 - v1) + (w2 - w1))
            n += 1
            path1.append(X1.copy())
            path2.append(X1 + R)
        R_lambda -= np.log(np.linalg.norm(R) / d) / T_max
        R_E -= lam_norm * m * dt * swimmers[a] / T_max
    return R_lambda, R_E, np.linalg.norm(R), np.array(path1), np.array(path2)
