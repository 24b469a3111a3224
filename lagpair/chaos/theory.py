r"""The heuristic tau -> 0 analysis of paper Sec. 4.2, and what breaks it at finite tau.

Two different lambdas appear in Sec. 4.2 and must not be confused:

* ``lam_norm`` (= 1.4, ``conventions.LAMBDA_NORM``) is the FIXED normalization
  constant inside r_E, Eq. (rE).  It only converts swimming time into reward.
* ``lam`` is the uncontrolled (passive) finite-time Lyapunov exponent of the
  episodes, lam = -<R_lambda>_passive = <ln(dX(T_max)/dX(0))> / T_max.  It is a
  measured property of the flow; for T_max = 5.5 it is close to, but not
  exactly, 1.4 (the finite horizon and the random initial orientation lower it
  slightly from the infinite-time exponent).

The time budget of an episode splits T_max = T_0 + T_1 + T_2 by the number of
swimming agents N_a (Eq. rE).  For the longitudinal actions of the 81
heuristics (passive, one toward, both toward) the relative velocity is
-N_a f dX n_par, so in the tau -> 0 limit

.. math:: \lambda_c \simeq \frac{\lambda T_{max} - f\,(2T_2 + T_1)}{T_{max}}          \quad\text{(Sec. 4.2; the paper prints } -(2fT_2 - fT_1)\text{, a sign typo)}

.. math:: \langle R_E\rangle = -\frac{\lambda_{norm}}{T_{max}}(2T_2 + T_1)             \quad\text{(exact for every tau)}

.. math:: \langle R_\lambda\rangle \simeq -\lambda - \frac{f}{\lambda_{norm}}\langle R_E\rangle  \quad\text{Eq. (linearity\_Rlambda\_Re)}

.. math:: \langle R_{tot}\rangle \simeq -\lambda + \langle R_E\rangle\Big(\beta - \frac{f}{\lambda_{norm}}\Big),
          \qquad \beta_c = f/\lambda_{norm}.

This module computes the time budget along episodes (counted by the
evaluation kernel, with a NumPy reference), the formulas above, and, for
finite tau, the "memory" of the separation direction that explains why a push
frozen for a time tau stops paying when tau is of order 1/lambda or larger.
The line fit of the heuristic points with its two kinds of error bars is
:func:`lagpair.control.stats.fit_line_flows`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair.model.actions import RELATIVE, SWIMMERS
from lagpair.control.evaluation import Evaluation, evaluate
from lagpair.model.flow import ou_series_reference
from lagpair.model.linear import episode_reference, flow_maps, interval_maps_reference
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import check_policies
from lagpair.model.sampling import BLOCK, block_generator, blocks
from lagpair.model.rewards import energy_reward
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import check_finite, check_int, check_multiple, check_nonnegative, check_positive, check_seed

__all__ = [
    "TimeBudget",
    "time_budget",
    "time_budget_reference",
    "lambda_c_estimate",
    "R_E_from_times",
    "linear_law",
    "beta_c",
    "R_tot_linear",
    "swimming_efficiency",
    "DirectionMemory",
    "direction_memory",
]


# ---------------------------------------------------------------------------
# time budget T_0, T_1, T_2 along episodes
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class TimeBudget:
    """Per-flow rewards and time budget of P policies on the same V flows (linear model).

    R_lambda, R_E : (P, V), identical to :func:`lagpair.control.evaluation.evaluate` for the
    same (policies, params, n_flows, seed, stream); T : (P, V, 3), the times T_0, T_1, T_2.
    """

    R_lambda: np.ndarray
    R_E: np.ndarray
    T: np.ndarray
    params: ControlParams
    seed: int

    @property
    def n_flows(self) -> int:
        return self.R_lambda.shape[1]

    def as_evaluation(self) -> Evaluation:
        """The rewards as an :class:`~lagpair.control.evaluation.Evaluation` (for its statistics)."""
        return Evaluation(self.R_lambda, self.R_E, self.params, self.seed, "linear")

    def mean_times(self):
        """(mean, stderr) of (T_0, T_1, T_2) per policy, each of shape (P, 3)."""
        return mean_stderr(self.T, axis=1)


def time_budget(policies, params: ControlParams | None = None, n_flows: int = 1024, seed: int = 0,
                stream: str = "validation") -> TimeBudget:
    """Rewards and time budget T_0, T_1, T_2 of each policy (P, 16) on flows 0..n_flows-1 of (seed, stream).

    The evaluation kernel itself counts the time steps with 0, 1, 2 agents
    swimming (:func:`lagpair.control.evaluation.evaluate` with ``times=True``).
    """
    ev = evaluate(policies, params, n_flows, seed, stream=stream, times=True)
    return TimeBudget(ev.R_lambda, ev.R_E, ev.times(), ev.params, ev.seed)


def time_budget_reference(policies, params: ControlParams | None = None, n_flows: int = 8, seed: int = 0,
                          stream: str = "validation") -> TimeBudget:
    """Plain-NumPy reference of :func:`time_budget`: NumPy draws, interval maps and episodes; few flows."""
    params = check_params(params)
    pol = check_policies(policies)
    n_flows = check_int("n_flows", n_flows, 1)
    seed = check_seed("seed", seed)
    fp = params.flow
    steps = params.steps
    P = pol.shape[0]
    out_lambda = np.empty((P, n_flows))
    out_E = np.empty((P, n_flows))
    out_T = np.empty((P, n_flows, 3))
    for b, first, count in blocks(n_flows, start=0, block=BLOCK):
        rng = block_generator(seed, stream, b)
        for i in range(first, first + count):
            x0, y0, theta = fp.L * rng.random(), fp.L * rng.random(), 2.0 * np.pi * rng.random()
            amps = ou_series_reference(rng, int(steps.sum()), fp.sigma, fp.decay, fp.noise)
            G, Phi, Psi = interval_maps_reference(amps, fp.k, fp.dt, x0, y0, steps)
            for p in range(P):
                rl, re, _, actions, _, _, _ = episode_reference(G, Phi, Psi, theta, pol[p], RELATIVE, SWIMMERS, steps,
                                                                fp.dt, params.f, params.c, params.lam_norm, params.T_max)
                out_lambda[p, i], out_E[p, i] = rl, re
                n_a = SWIMMERS[actions]
                out_T[p, i] = [float((steps * fp.dt)[n_a == k].sum()) for k in (0, 1, 2)]
    return TimeBudget(out_lambda, out_E, out_T, params, seed)


# ---------------------------------------------------------------------------
# the formulas of Sec. 4.2
# ---------------------------------------------------------------------------

def lambda_c_estimate(T1, T2, lam: float, f: float, T_max: float):
    """Controlled Lyapunov exponent estimate lambda_c ~ lam - f (2 T_2 + T_1) / T_max (Sec. 4.2, sign corrected).

    ``lam`` is the uncontrolled exponent.  The paper prints
    (lam T_max - (2 f T_2 - f T_1)) / T_max: with one swimmer the pair closes at
    rate f, with two at 2f, so both terms lower lambda_c and the minus before
    f T_1 is a typo for a plus.  Valid for tau -> 0 and longitudinal actions.
    """
    lam = check_finite("lam", lam)
    f = check_nonnegative("f", f)
    T_max = check_positive("T_max", T_max)
    return lam - f * (2.0 * np.asarray(T2) + np.asarray(T1)) / T_max


def R_E_from_times(T1, T2, lam_norm: float, T_max: float):
    """<R_E> = -(lam_norm / T_max)(2 T_2 + T_1) (Sec. 4.2; exact, per episode, for any tau: Eq. rE summed)."""
    lam_norm = check_positive("lam_norm", lam_norm)
    T_max = check_positive("T_max", T_max)
    return energy_reward(2.0 * np.asarray(T2) + np.asarray(T1), lam_norm, T_max)


def linear_law(R_E, lam: float, f: float, lam_norm: float):
    """<R_lambda> ~ -lam - (f / lam_norm) <R_E>, Eq. (linearity_Rlambda_Re): intercept -lam, slope -f/lam_norm."""
    lam = check_finite("lam", lam)
    f = check_nonnegative("f", f)
    lam_norm = check_positive("lam_norm", lam_norm)
    return -lam - (f / lam_norm) * np.asarray(R_E)


def beta_c(f: float, lam_norm: float) -> float:
    """beta_c = f / lam_norm: below it swim all the time, above it never (Sec. 4.2, tau -> 0)."""
    return check_nonnegative("f", f) / check_positive("lam_norm", lam_norm)


def R_tot_linear(R_E, beta: float, lam: float, f: float, lam_norm: float):
    """<R_tot> ~ -lam + <R_E> (beta - f / lam_norm) (Sec. 4.2, Eq. totreward with the linear law)."""
    beta = check_finite("beta", beta)
    return -check_finite("lam", lam) + np.asarray(R_E) * (beta - beta_c(f, lam_norm))


# ---------------------------------------------------------------------------
# finite tau: how much of the ideal gain a frozen push delivers
# ---------------------------------------------------------------------------

def swimming_efficiency(evaluation: Evaluation, i: int, passive_index: int):
    """(eta, stderr): the gain of policy i over passive in R_lambda, relative to the tau -> 0 prediction.

    eta = (<R_lambda>_i - <R_lambda>_passive) / (-(f / lam_norm) <R_E>_i); eta = 1 on the
    line of Eq. (linearity_Rlambda_Re).  The numerator is a paired difference on
    common random numbers; the error is propagated to first order per flow.
    """
    if not isinstance(evaluation, Evaluation):
        raise ValueError(f"evaluation must be an Evaluation, got {type(evaluation).__name__}")
    P = evaluation.n_policies
    i = check_int("i", i, 0, P - 1)
    passive_index = check_int("passive_index", passive_index, 0, P - 1)
    p = evaluation.params
    gain = evaluation.R_lambda[i] - evaluation.R_lambda[passive_index]
    ideal = -(p.f / p.lam_norm) * evaluation.R_E[i]
    G, D = gain.mean(), ideal.mean()
    if D == 0:
        raise ValueError(f"policy {i} never swims: its efficiency is undefined")
    eta = G / D
    # ratio of means: per-flow linearization eta_v = (gain_v - eta ideal_v) / D
    _, se = mean_stderr((gain - eta * ideal) / D)
    return float(eta), float(se)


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
