"""The memory of the separation direction along passive episodes (chapter 5): why a push frozen for a time tau
stops paying when tau is of order 1/lambda or larger (the finite-tau failure of the tau -> 0 analysis of
:mod:`lagpair.chaos.theory`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair._runtime.checks import check_int, check_multiple, check_positive, check_seed
from lagpair.control.stats import mean_stderr
from lagpair.model.linear import flow_maps
from lagpair.model.params import ControlParams, check_params

__all__ = ["DirectionMemory", "direction_memory"]


@dataclass(frozen=True)
class DirectionMemory:
    """Memory of the separation direction along passive episodes (linear model).

    lags : (S+1,) times s = 0, dt, ..., s_max.
    alignment : <n(t) . n(t+s)>, how far the separation direction has turned after s.
    push : <(|R(t)| / |R(t+s)|) n(t) . n(t+s)>, the share of a push aimed along n(t)
        with magnitude f|R(t)| that still acts along the separation at t + s.
    Both are averaged over the flows and over all start times t on the dt grid
    with t + s_max <= T_max, with their standard errors over flows.
    turning_rms : rms angular velocity of the separation direction (= rms of
        sigma_perp along the passive trajectories), in rad per unit time.
    growth_rate : mean of d ln|R| / dt over the episodes (the passive exponent lambda).
    """

    lags: np.ndarray
    alignment: np.ndarray
    alignment_err: np.ndarray
    push: np.ndarray
    push_err: np.ndarray
    n_flows: int
    turning_rms: float = float("nan")
    growth_rate: float = float("nan")

    def memory_time(self) -> float:
        """int_0^s_max push(s) ds: the time over which a frozen push still acts (trapezoid rule)."""
        return float(np.trapezoid(self.push, self.lags))

    def predicted_efficiency(self, tau: float) -> float:
        """First-order estimate of :func:`swimming_efficiency`: the push share averaged over an interval tau.

        eta(tau) ~ (1/tau) int_0^tau push(s) ds (left Riemann sum on the dt grid,
        as the push acts from t_j to t_j + tau).  Neglects the change of
        direction caused by the swimming itself.
        """
        dt = self.lags[1] - self.lags[0]
        m = _check_lag(tau, dt, self.lags[-1])
        return float(self.push[:m].mean())


def _check_lag(tau, dt, s_max) -> int:
    m = check_multiple("tau", tau, dt)
    if m * dt > s_max + 1e-12:
        raise ValueError(f"tau must be <= s_max = {s_max} of the direction memory, got {tau!r}")
    return m


def direction_memory(params: ControlParams | None = None, n_flows: int = 256, seed: int = 0,
                     s_max: float = 1.5, stream: str = "diagnostics") -> DirectionMemory:
    """Direction memory of passive separations (see :class:`DirectionMemory`); plain NumPy on dt-step maps.

    Each flow is reduced to its one-step tangent maps (``linear.flow_maps`` with
    tau = dt); the passive unit separation n(t) and ln|R(t)| follow by products.
    """
    params = check_params(params)
    n_flows = check_int("n_flows", n_flows, 2)
    seed = check_seed("seed", seed)
    fp = params.flow
    s_max = check_positive("s_max", s_max)
    n_total = params.n_steps
    S = _check_lag(s_max, fp.dt, params.T_max)
    if S >= n_total:
        raise ValueError(f"s_max must be < T_max = {params.T_max}, got {s_max!r}")
    _, Phi_all, _, theta = flow_maps(params.replace(tau=fp.dt), n_flows, seed, stream)
    n = np.empty((n_flows, n_total + 1, 2))
    log_r = np.zeros((n_flows, n_total + 1))
    n[:, 0, 0], n[:, 0, 1] = np.cos(theta), np.sin(theta)
    for j in range(n_total):
        R = np.einsum("vab,vb->va", Phi_all[:, j], n[:, j])
        r = np.linalg.norm(R, axis=1)
        n[:, j + 1] = R / r[:, None]
        log_r[:, j + 1] = log_r[:, j] + np.log(r)
    starts = np.arange(0, n_total + 1 - S)
    per_flow_align = np.empty((S + 1, n_flows))
    per_flow_push = np.empty((S + 1, n_flows))
    for s in range(S + 1):
        dots = np.einsum("vja,vja->vj", n[:, starts], n[:, starts + s])
        shrink = np.exp(log_r[:, starts] - log_r[:, starts + s])
        per_flow_align[s] = dots.mean(axis=1)
        per_flow_push[s] = (dots * shrink).mean(axis=1)
    # angle turned in each dt step: n(t) x n(t + dt) = sin(angle)
    cross = n[:, :-1, 0] * n[:, 1:, 1] - n[:, :-1, 1] * n[:, 1:, 0]
    turning = np.arcsin(np.clip(cross, -1.0, 1.0)) / fp.dt
    alignment, alignment_err = mean_stderr(per_flow_align, axis=1)
    push, push_err = mean_stderr(per_flow_push, axis=1)
    return DirectionMemory(
        lags=np.arange(S + 1) * fp.dt,
        alignment=alignment,
        alignment_err=alignment_err,
        push=push,
        push_err=push_err,
        n_flows=n_flows,
        turning_rms=float(np.sqrt(np.mean(turning**2))),
        growth_rate=float(log_r[:, -1].mean() / params.T_max),
    )
