r"""The forecast reference: what a pair that knows the coming interval's flow would gain.

At each decision t_j the pair is told the true maps of the coming interval,
R(t_{j+1}) = Phi_j R(t_j) + Psi_j b_j (:mod:`lagpair.model.linear`), and takes, among
the 15 joint actions, the one that maximizes that interval's reward

.. math::  r_{tot}(t_{j+1}) = r_\lambda(t_{j+1}) + \beta\, r_E(t_{j+1})
           = -\frac{1}{T_{max}}\ln\frac{|R(t_{j+1})|}{|R(t_j)|} - \beta\,\frac{\lambda\,\tau_j N_a}{T_{max}},

Eqs. (rlambda), (rE), (rtot), each computed by its one function of
:mod:`lagpair.model.rewards`.  Ties go to the lowest action index (at beta = 0 the
passive action 0 ties exactly with actions 6 and 7, whose two agents swim
the same way and leave R unchanged, and 0 is taken).  Its episode's
R_lambda and R_E are read off exactly as those of a policy
(:func:`lagpair.control.evaluation.policy_episodes`: the final length of R, never
renormalized, and the steps spent with 1 and 2 agents swimming).

This is a **one-interval (myopic) clairvoyant reference, not an optimum**.
It sees more than any observation model (the whole flow of the coming
interval, not a projection of the gradient at its start) but only one
interval ahead, and it maximizes each interval's reward, not the episode's:
a table policy can in principle beat it on some flows, and the tests check
only that it is never below the best of the 81 heuristics on average.  A
full-episode clairvoyant optimum is not a usable upper bound in this model: a
dynamic program over the separation's angle, tried at tau = 0.3 and
beta = 0, keeps growing as the angle grid is refined (by about 0.07-0.12 in
<R_tot> per doubling, past +2.9), because with the whole future known the
pair can steer R onto the near-null direction of a later map.  Nor is the
one-interval reference an upper bound at small tau: there the coming interval
differs little from what the gradient at its start tells, the reference
comes close to the best heuristic (at tau = 0.05, +0.0025 +- 0.0003 over
naive at beta = 0 on 20,000 test flows) and a learned table can match it
(the committed 16-state learner: +0.0030 +- 0.0017).

Everything is on common random numbers: flows ``start .. start + n_flows - 1``
of ``(seed, stream)`` are the very flows of :func:`lagpair.control.evaluation.evaluate`
with the same arguments, so that the forecast and any policy are compared flow
by flow (paired).  :func:`forecast_taus` computes the forecast at several betas
and taus and evaluates given policies, all on one flow pass;
:func:`forecast_gap` places a policy between the best heuristic (0) and the
forecast (1).  :func:`forecast_reference` is the plain-NumPy reference of the
kernel.

The two-interval forecast (:func:`two_interval_taus`) looks one interval further: at each decision it takes
the first action of the best pair of actions over the next two intervals, on their true maps, and chooses
again at the next decision (receding horizon); :func:`two_interval_reference` is its NumPy reference.  It is
still myopic (two intervals, not the episode) and, for the reason above, not an upper bound either.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lagpair._runtime.jit import jit, jit_inline
from lagpair.model.actions import N_ACTIONS
from lagpair.control.evaluation import Evaluation, check_policies_list, policy_episodes_with
from lagpair.conventions import COMING_OBSERVATIONS
from lagpair.extensions import observations as obs
from lagpair.model.linear import LANES, advance, allocate_maps, allocate_realizations, log_length, pass_maps, pass_unit, rescale
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import all_heuristics, check_policies
from lagpair.extensions.observations import lift
from lagpair.model.rewards import energy_reward, separation_reward, total_reward
from lagpair.model.sampling import BLOCK, STREAMS, for_each_block
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import (MIN_FLOWS, check_beta, check_choice, check_count, check_finite_array, check_int,
                                     check_memory, check_seed, fail)

__all__ = ["forecast_episode", "forecast_episodes", "forecast_taus", "forecast_gap", "gap_fraction", "gap_of_moments",
           "gains", "forecast_reference", "Forecast", "Gap", "two_interval_episode", "two_interval_taus",
           "two_interval_reference"]


# ---------------------------------------------------------------------------
# the kernel
# ---------------------------------------------------------------------------

@jit_inline
def _interval_reward(model, Phi, Psi, j, rx, ry, r2, a, beta):
    """The reward r_tot = r_lambda + beta r_E (Eqs. rlambda, rE, rtot) of action ``a`` over interval j from R =
    (rx, ry), |R|^2 = r2, on the interval's true maps (:func:`lagpair.model.linear.advance`); returns (r_tot,
    R(t_{j+1}), |R(t_{j+1})|^2)."""
    nx, ny = advance(model, Phi, Psi, j, rx, ry, a)
    n2 = nx * nx + ny * ny
    return total_reward(separation_reward(0.5 * np.log(n2 / r2), model.T_max), model.energy[j, a], beta), nx, ny, n2


@jit_inline
def _episode_rewards(model, rx, ry, scale, start, counts):
    """The episode's (R_lambda, R_E) (Eqs. Rlambda, RE) from its final separation (rx, ry) x 2^scale, the log
    length it started from and the steps taken with 0, 1, 2 swimmers."""
    T_max = model.T_max
    return (separation_reward(log_length(rx, ry, scale) - start, T_max),
            energy_reward((counts[1] + 2 * counts[2]) * model.dt, model.lam_norm, T_max))


@jit
def forecast_episode(model, Phi, Psi, theta, betas, out_lambda, out_E, out_counts, out_actions, v):
    """The forecast reference's episode on one realization's maps, for every beta of ``betas`` (B,).

    At decision j each of the 15 actions is tried on the true maps of interval
    j (:func:`lagpair.model.linear.advance`); its reward r_lambda + beta r_E (Eqs.
    rlambda, rE, rtot) is computed and the largest taken, the lowest action
    index on ties (strict ``>``).  R starts at (cos theta, sin theta) and is
    rescaled only by powers of two (:func:`lagpair.model.linear.rescale`).  Writes
    out_lambda[b, v], out_E[b, v] (the episode's R_lambda, R_E), the steps with
    0, 1, 2 swimmers into out_counts[b, v] and the decisions taking each action
    into out_actions[b, v] (these two only if not empty).
    """
    B = betas.shape[0]
    c0 = np.cos(theta)
    s0 = np.sin(theta)
    start = 0.5 * np.log(c0 * c0 + s0 * s0)
    for b in range(B):
        beta = betas[b]
        rx = c0
        ry = s0
        scale = 0
        counts = np.zeros(3, dtype=np.int64)
        for j in range(model.steps.shape[0]):
            n_j = model.steps[j]
            r2 = rx * rx + ry * ry
            best = -np.inf
            best_a = 0
            bx = rx
            by = ry
            for a in range(N_ACTIONS):
                r, nx, ny, _ = _interval_reward(model, Phi, Psi, j, rx, ry, r2, a, beta)
                if r > best:
                    best = r
                    best_a = a
                    bx = nx
                    by = ny
            rx, ry, k = rescale(bx, by)
            scale += k
            counts[model.swimmers[best_a]] += n_j
            if out_actions.shape[0] > 0:
                out_actions[b, v, best_a] += 1
        out_lambda[b, v], out_E[b, v] = _episode_rewards(model, rx, ry, scale, start, counts)
        if out_counts.shape[0] > 0:
            for k in range(3):
                out_counts[b, v, k] = counts[k]


@jit_inline
def _block_with(observe, rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts, f_actions,
                p_lambda, p_E, p_counts, offset):
    """``count`` realizations of a block on one flow pass: for every t, the forecast at each beta and every
    policy of ``policies[t]`` at the decision time of ``models[t]`` (as ``evaluation.block_linear_with``, the
    states those of the observation kernel ``observe``)."""
    for g in range(0, count, LANES):
        lanes = min(LANES, count - g)
        pass_maps(rng, models, unit, re, maps, lanes)
        for t in range(len(models)):
            G, Phi, Psi = maps[t]
            for w in range(lanes):
                v = offset + g + w
                forecast_episode(models[t], Phi[w], Psi[w], re.theta[w], betas, f_lambda[t], f_E[t], f_counts[t],
                                 f_actions[t], v)
                if policies[t].shape[0] > 0:
                    policy_episodes_with(observe, models[t], G[w], Phi[w], Psi[w], re.theta[w], policies[t],
                                         p_lambda[t], p_E[t], p_counts[t], v)


# one wrapper of _block_with per observation model, so that numba keeps each on disk
@jit
def _block_paper(rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts, f_actions, p_lambda,
                 p_E, p_counts, offset):
    _block_with(obs.observe_paper, rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts,
                f_actions, p_lambda, p_E, p_counts, offset)


@jit
def _block_fine(rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts, f_actions, p_lambda,
                p_E, p_counts, offset):
    _block_with(obs.observe_fine, rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts,
                f_actions, p_lambda, p_E, p_counts, offset)


@jit
def _block_vorticity(rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts, f_actions,
                     p_lambda, p_E, p_counts, offset):
    _block_with(obs.observe_vorticity, rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts,
                f_actions, p_lambda, p_E, p_counts, offset)


@jit
def _block_prev_action(rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts, f_actions,
                       p_lambda, p_E, p_counts, offset):
    _block_with(obs.observe_prev_action, rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E,
                f_counts, f_actions, p_lambda, p_E, p_counts, offset)


@jit
def _block_change(rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts, f_actions,
                  p_lambda, p_E, p_counts, offset):
    _block_with(obs.observe_change, rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts,
                f_actions, p_lambda, p_E, p_counts, offset)


@jit
def _block_ahead(rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts, f_actions,
                 p_lambda, p_E, p_counts, offset):
    _block_with(obs.observe_ahead, rng, models, unit, count, betas, policies, re, maps, f_lambda, f_E, f_counts,
                f_actions, p_lambda, p_E, p_counts, offset)


_BLOCKS = {"paper": _block_paper, "fine": _block_fine, "vorticity": _block_vorticity,
           "prev_action": _block_prev_action, "change": _block_change, "ahead": _block_ahead}


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------

class Gap(NamedTuple):
    """Where policies sit between the best heuristic (0) and the forecast reference (1), see :func:`gap_fraction`.

    fraction, stderr (P,): the fraction of the way and its delta-method standard error; gain, gain_stderr (P,):
    policy - best heuristic <R_tot> (paired); reach, reach_stderr: forecast - best heuristic (paired);
    heuristic: the row (0..80, ``policies.all_heuristics``) of the best heuristic used (-1: not given).
    """

    fraction: np.ndarray
    stderr: np.ndarray
    gain: np.ndarray
    gain_stderr: np.ndarray
    reach: float
    reach_stderr: float
    heuristic: int


def gap_of_moments(gain, reach, variance, n_flows: int, heuristic: int = -1, name: str = "reach") -> Gap:
    r"""The fraction of the way from the best heuristic to the forecast, g = <x> / <y>, from the flows' moments.

    x_p = L_p - H (policy p minus the best heuristic) and y = F - H (the forecast minus it), per flow, on the
    same V = ``n_flows`` flows: ``gain`` (P,) the means <x_p>, ``reach`` the mean <y>, and ``variance`` a
    function (a, b) -> (P,) giving the sample variance (ddof = 1) over the flows of a_p x_p + b_p y for
    weights a, b (P,).  The standard error is the delta method's for a ratio of two means of paired draws:
    se(g) = sd(x - g y) / (sqrt(V) |<y>|), i.e. var g = [var<x> - 2 g cov(<x>, <y>) + g^2 var<y>] / <y>^2;
    valid while <y> is many of its stderrs above 0 (``reach`` / ``reach_stderr``).  ``name``: the parameter
    named when the way has no positive length or the fraction is not finite.
    """
    gain = np.atleast_1d(check_finite_array("gain", gain, ndim=(0, 1)))
    n_flows = check_count("n_flows", n_flows, MIN_FLOWS)
    heuristic = check_int("heuristic", heuristic, -1)
    if not reach > 0:  # the fraction of a way of length <= 0 is no fraction (an infinite or negative ratio)
        fail(name, "must be above the heuristic on average (the way from the heuristic to the forecast has a "
                   "positive length)", f"mean difference {float(reach):.3g}")
    ones, zeros = np.ones(gain.shape), np.zeros(gain.shape)
    with np.errstate(over="ignore", invalid="ignore"):  # beyond float64: refused below, never returned
        g = gain / reach
        gain_se = np.sqrt(np.asarray(variance(ones, zeros), dtype=float) / n_flows)
        reach_se = float(np.sqrt(np.asarray(variance(zeros, ones), dtype=float)[0] / n_flows))
        se = np.sqrt(np.maximum(np.asarray(variance(ones, -g), dtype=float), 0.0) / n_flows) / abs(reach)
    if not (np.isfinite(g).all() and np.isfinite(se).all() and np.isfinite(gain_se).all() and np.isfinite(reach_se)):
        fail(name, "must be far enough above the heuristic for a finite fraction",
             f"mean difference {float(reach):.3g}")
    return Gap(g, se, gain, gain_se, float(reach), reach_se, int(heuristic))


def gap_fraction(policy_R_tot, heuristic_R_tot, forecast_R_tot, heuristic: int = -1) -> Gap:
    r"""The fraction of the way from the best heuristic to the forecast, g = <L - H> / <F - H>, per policy.

    ``policy_R_tot`` (P, V) or (V,), ``heuristic_R_tot`` (V,) and ``forecast_R_tot`` (V,) are per-flow R_tot on
    the same V flows; x = L - H and y = F - H per flow, their means and the variances of their combinations
    taken on the flows themselves, and :func:`gap_of_moments` gives the fraction and its delta-method standard
    error.  The heuristic is treated as fixed (chosen on these flows, the best of 81 is biased upward by a
    little, at most of the order of the heuristics' paired stderrs).
    """
    H = check_finite_array("heuristic_R_tot", heuristic_R_tot, ndim=1)
    F = check_finite_array("forecast_R_tot", forecast_R_tot, ndim=1)
    L = np.atleast_2d(check_finite_array("policy_R_tot", policy_R_tot, ndim=(1, 2)))
    if F.shape != H.shape or L.shape[1:] != H.shape:
        fail("policy_R_tot", "must be per-flow values on the same flows as heuristic_R_tot and forecast_R_tot",
             f"shapes {L.shape}, {H.shape}, {F.shape}")
    V = H.size
    if V < MIN_FLOWS:
        fail("heuristic_R_tot", f"must hold at least {MIN_FLOWS} flows (a standard error)", f"shape {H.shape}")
    heuristic = check_int("heuristic", heuristic, -1)
    with np.errstate(over="ignore", invalid="ignore"):  # beyond float64: refused by gap_of_moments
        x = L - H
        y = F - H
        gain = x.mean(axis=-1)
        reach = float(y.mean())

    def variance(a, b):
        with np.errstate(over="ignore", invalid="ignore"):
            return np.var(a[:, None] * x + b[:, None] * y, axis=-1, ddof=1)

    if not np.isfinite(gain).all() or not np.isfinite(reach):
        fail("forecast_R_tot", "must be far enough above heuristic_R_tot for a finite fraction",
             f"mean difference {reach:.3g}")
    return gap_of_moments(gain, reach, variance, V, heuristic, name="forecast_R_tot")


@dataclass(frozen=True)
class Forecast:
    """The forecast reference at several betas and, optionally, policies, on the same flows (one tau).

    betas (B,); reference: an :class:`~lagpair.control.evaluation.Evaluation` with one row per beta (row b is the
    forecast that maximizes r_lambda + betas[b] r_E), its ``counts`` the steps with 0, 1, 2 swimmers;
    actions (B, V, 15): the decisions of each flow's episode that took each action; policies: the
    Evaluation of the given policies on the same flows (bit for bit ``evaluate(policies, params, n_flows,
    seed, stream=stream, start=start)``), or None.
    """

    betas: np.ndarray
    reference: Evaluation
    actions: np.ndarray
    policies: Evaluation | None = None
    stream: str | int = "test"
    start: int = 0

    @property
    def params(self) -> ControlParams:
        return self.reference.params

    @property
    def n_flows(self) -> int:
        return self.reference.n_flows

    def _row(self, beta) -> int:
        beta = check_beta("beta", beta)
        hit = np.flatnonzero(np.isclose(self.betas, beta, rtol=0, atol=1e-12))
        if hit.size == 0:
            fail("beta", f"must be one of the forecast's betas {self.betas.tolist()}", beta)
        return int(hit[0])

    def R_tot(self, beta: float) -> np.ndarray:
        """Per-flow R_tot (V,) of the forecast made for ``beta``, scored at ``beta`` (Eq. totreward)."""
        return self.reference.R_tot(beta)[self._row(beta)]

    def mean(self, beta: float):
        """(mean, stderr) of the forecast's <R_tot> at ``beta``."""
        return mean_stderr(self.R_tot(beta))

    def _policies(self) -> Evaluation:
        if self.policies is None:
            raise ValueError("policies: this forecast was computed without policies; pass policies= to forecast_taus")
        return self.policies

    def best_policy(self, beta: float) -> int:
        """The row of the policy with the largest <R_tot> at ``beta`` on these flows (lowest row on ties)."""
        return int(np.argmax(self._policies().R_tot(check_beta("beta", beta)).mean(axis=1)))

    def difference(self, beta: float, row: int | None = None):
        """(mean, stderr) of forecast - policy ``row`` (default: the best policy at beta), paired per flow."""
        row = self.best_policy(beta) if row is None else check_int("row", row, 0, self._policies().n_policies - 1)
        return mean_stderr(self.R_tot(beta) - self._policies().R_tot(beta)[row])

    def action_fractions(self, beta: float) -> np.ndarray:
        """(15,) the fraction of all decisions of all flows that took each action, at ``beta``."""
        a = self.actions[self._row(beta)].sum(axis=0)
        return a / a.sum()


def _check_stream(stream):
    if isinstance(stream, str):
        return check_choice("stream", stream, tuple(STREAMS))
    return check_int("stream", stream, 0)


def _check_pass_arguments(params_list, betas, n_flows, seed, stream, start) -> tuple:
    """The arguments of a forecast on one flow pass, checked (ValueErrors naming the parameter): the ControlParams
    (one or a list sharing the flow, ``check_pass``), the betas as a float array, the flow count, the seed, the
    stream and a start on a block boundary."""
    from lagpair.control.learning import check_pass

    if isinstance(params_list, ControlParams):
        params_list = [params_list]
    if not isinstance(params_list, (list, tuple)):
        fail("params_list", "must be a ControlParams or a list of them", type(params_list).__name__)
    params_list = check_pass(params_list)
    betas = np.atleast_1d(np.asarray(betas, dtype=object))
    if betas.ndim != 1 or betas.size < 1:
        fail("beta", "must be one beta >= 0 or a list of them", betas.tolist())
    betas = np.array([check_beta("beta", b) for b in betas], dtype=float)
    n_flows = check_count("n_flows", n_flows, MIN_FLOWS)
    seed = check_seed("seed", seed)
    stream = _check_stream(stream)
    start = check_int("start", start, 0)
    if start % BLOCK:
        fail("start", f"must be a multiple of the block size {BLOCK}", start)
    return params_list, betas, n_flows, seed, stream, start


def forecast_taus(params_list, betas, n_flows: int = 20_000, seed: int = 0, stream: str = "test", start: int = 0,
                  policies_list=None, progress: bool = False) -> list:
    """The forecast reference at every beta of ``betas`` for each ControlParams of ``params_list``, on one flow pass.

    Flows ``start .. start + n_flows - 1`` of ``(seed, stream)`` (``start`` a multiple of
    ``sampling.BLOCK``), the same flows as :func:`lagpair.control.evaluation.evaluate_taus` with these arguments;
    the ControlParams must share the flow, the integrator and the episode length (as there).
    ``policies_list``: None, or one array of policies (P_t, S_t) per ControlParams (S_t the states of its
    observation model, ``conventions.N_OBSERVATION_STATES``), evaluated on the same
    pass (bit for bit :func:`lagpair.control.evaluation.evaluate`).  Returns one :class:`Forecast` per ControlParams.
    Raises a one-line ValueError naming the parameter for beta < 0 (or beyond ``checks.MAX_BETA``),
    n_flows < 2, an unknown stream, a start off a block boundary, or tables of the wrong shape for their
    observation model.
    """
    params_list, betas, n_flows, seed, stream, start = _check_pass_arguments(params_list, betas, n_flows, seed,
                                                                             stream, start)
    T = len(params_list)
    if policies_list is None:
        pols = tuple(np.zeros((0, p.n_states), dtype=np.int64) for p in params_list)
    else:  # each stack over the states of its observation model: what policy_episodes reads
        pols = check_policies_list(policies_list, params_list, "policies_list")
    B = betas.size
    P = sum(p.shape[0] for p in pols)
    check_memory("n_flows", n_flows, 8 * (T * B * (4 + 3 + N_ACTIONS) + 4 * P),
                 split=f"split the flows into calls with start = multiples of {BLOCK} and combine them")
    observations = {p.observation for p in params_list}
    if policies_list is not None and len(observations) > 1:
        fail("params_list", "must share one observation model when policies are given (forecast each separately)",
             sorted(observations))
    kernel = _BLOCKS[params_list[0].observation]  # without policies the observation model is not read
    models = tuple(p.model() for p in params_list)
    unit = pass_unit(models)
    f_lambda = tuple(np.empty((B, n_flows)) for _ in models)
    f_E = tuple(np.empty((B, n_flows)) for _ in models)
    f_counts = tuple(np.zeros((B, n_flows, 3), dtype=np.int64) for _ in models)
    f_actions = tuple(np.zeros((B, n_flows, N_ACTIONS), dtype=np.int64) for _ in models)
    p_lambda = tuple(np.empty((p.shape[0], n_flows)) for p in pols)
    p_E = tuple(np.empty((p.shape[0], n_flows)) for p in pols)
    p_counts = tuple(np.zeros((0, 0, 3), dtype=np.int64) for _ in pols)
    re = allocate_realizations(models[0], unit=unit)
    maps = tuple(allocate_maps(m) for m in models)

    def run(rng, offset, count):
        kernel(rng, models, unit, count, betas, pols, re, maps, f_lambda, f_E, f_counts, f_actions,
               p_lambda, p_E, p_counts, offset)

    for_each_block(n_flows, seed, stream, start, run, progress="forecast (linear)" if progress else None)
    out = []
    for t, params in enumerate(params_list):
        for arr in (f_lambda[t], f_E[t], p_lambda[t], p_E[t]):
            if not np.isfinite(arr).all():
                fail("params", "must give finite rewards (the model overflows for these parameters)", params)
        ref = Evaluation(f_lambda[t], f_E[t], params, seed, "linear", f_counts[t])
        ev = Evaluation(p_lambda[t], p_E[t], params, seed, "linear", None) if policies_list is not None else None
        out.append(Forecast(betas.copy(), ref, f_actions[t], ev, stream, start))
    return out


def forecast_episodes(params: ControlParams | None, beta: float, n_flows: int = 20_000, seed: int = 0,
                      stream: str = "test", start: int = 0) -> Evaluation:
    """The forecast reference for one beta on flows ``start .. start + n_flows - 1`` of ``(seed, stream)``.

    Returns an :class:`~lagpair.control.evaluation.Evaluation` with one row (R_lambda, R_E per flow, ``counts`` the
    steps with 0, 1, 2 swimmers), aligned flow by flow with ``evaluate(policies, params, n_flows, seed,
    stream=stream, start=start)``: ``forecast.R_tot(beta)[0] - ev.R_tot(beta)[p]`` is the paired difference.
    See :func:`forecast_taus` for several betas, taus and policies on one pass.
    """
    return forecast_taus([check_params(params)], [beta], n_flows, seed, stream, start)[0].reference


def forecast_gap(policies, params: ControlParams | None, beta: float, n_flows: int = 20_000, seed: int = 0,
                 stream: str = "test", start: int = 0, heuristic: int | None = None) -> Gap:
    """Where each policy of ``policies`` (P, S) sits between the best heuristic (0) and the forecast (1) at beta.

    S: the states of ``params.observation`` (``conventions.N_OBSERVATION_STATES``); the 81 heuristics are
    lifted to that observation model (``extensions.observations.lift``: each acts as its 16-state table, bit for bit;
    under "ahead", which has no paper state, they are evaluated under the paper's observation on the same flows).  The 81 heuristics, the policies and the forecast for ``beta`` on the same flows (one pass, paired);
    ``heuristic``: the row of the heuristic to measure from, default the best of the 81 on these flows at beta.
    The fraction and its standard error are :func:`gap_fraction`'s (delta method, paired over flows).
    """
    params = check_params(params)
    beta = check_beta("beta", beta)
    pol = check_policies(policies, observation=params.observation)
    if params.observation in COMING_OBSERVATIONS:  # no paper state to lift to: the heuristics on the same flows
        from lagpair.extensions import evaluate

        H = all_heuristics()
        fc = forecast_taus([params.replace(observation="paper")], [beta], n_flows, seed, stream, start,
                           policies_list=[H])[0]
        mine = evaluate(pol, params, n_flows=n_flows, seed=seed, stream=stream, start=start)
        R = np.vstack([fc.policies.R_tot(beta), mine.R_tot(beta)])
    else:
        H = lift(all_heuristics(), params.observation)  # the 81 heuristics as tables of params' observation model
        fc = forecast_taus([params], [beta], n_flows, seed, stream, start, policies_list=[np.vstack([H, pol])])[0]
        R = fc.policies.R_tot(beta)
    row = int(np.argmax(R[:H.shape[0]].mean(axis=1))) if heuristic is None else \
        check_int("heuristic", heuristic, 0, H.shape[0] - 1)
    return gap_fraction(R[H.shape[0]:], R[row], fc.R_tot(beta), row)


def gains(forecasts, beta: float, n_heuristics: int = 81) -> dict:
    """Gains over the best heuristic at ``beta`` of the forecast and of every further policy, one row per tau.

    ``forecasts``: :class:`Forecast` objects (one per tau) whose policies' first ``n_heuristics`` rows are the
    heuristics (``policies.all_heuristics()``, as :func:`forecast_gap` stacks them) and the rest the policies
    to place.  Returns taus (T,), heuristic (T,) the row of the best heuristic on these flows,
    forecast, forecast_stderr (T,), policies, policies_stderr (T, P) (paired <R_tot> differences with the best
    heuristic), and fraction, fraction_stderr (T, P) (:func:`gap_fraction`).
    """
    beta = check_beta("beta", beta)
    n_heuristics = check_int("n_heuristics", n_heuristics, 1, len(all_heuristics()))
    if isinstance(forecasts, Forecast) or not isinstance(forecasts, (list, tuple)) or not forecasts or \
            not all(isinstance(fc, Forecast) for fc in forecasts):
        fail("forecasts", "must be a non-empty list of Forecast objects (forecast_taus, one per tau)",
             type(forecasts).__name__)
    out = {k: [] for k in ("taus", "heuristic", "forecast", "forecast_stderr", "policies", "policies_stderr",
                           "fraction", "fraction_stderr")}
    for fc in forecasts:
        R = fc._policies().R_tot(beta)
        if R.shape[0] < n_heuristics:
            fail("forecasts", f"must hold the {n_heuristics} heuristics as their first policies", R.shape[0])
        row = int(np.argmax(R[:n_heuristics].mean(axis=1)))
        g = gap_fraction(R[n_heuristics:] if R.shape[0] > n_heuristics else R[row], R[row], fc.R_tot(beta), row)
        extra = R.shape[0] - n_heuristics
        out["taus"].append(fc.params.tau)
        out["heuristic"].append(row)
        out["forecast"].append(g.reach)
        out["forecast_stderr"].append(g.reach_stderr)
        out["policies"].append(g.gain[:extra])
        out["policies_stderr"].append(g.gain_stderr[:extra])
        out["fraction"].append(g.fraction[:extra])
        out["fraction_stderr"].append(g.stderr[:extra])
    return {k: np.array(v) for k, v in out.items()}


# ---------------------------------------------------------------------------
# plain-NumPy reference
# ---------------------------------------------------------------------------

def forecast_reference(Phi, Psi, theta, beta, relative, swimmers, steps, dt, f, lam_norm, T_max):
    """Plain-NumPy forecast episode on one realization's maps (Phi, Psi (J, 2, 2)): the oracle of the kernel.

    A plain loop over the 15 actions per decision with matrices, the unit separation n renormalized at each
    decision: b = f (alpha n + gamma n_perp), R' = Phi_j n + Psi_j b, r = -ln|R'| / T_max (Eq. rlambda)
    + beta (-lam_norm steps_j dt N_a / T_max) (Eqs. rE, rtot); the first action of largest r is taken.
    Returns (R_lambda, R_E, actions (J,)).
    """
    n = np.array([np.cos(theta), np.sin(theta)])
    R_lambda = R_E = 0.0
    actions = np.empty(len(steps), dtype=np.int64)
    for j in range(len(steps)):
        perp = np.array([-n[1], n[0]])
        best, best_a, best_R = -np.inf, 0, None
        for a in range(len(swimmers)):
            b = f * (relative[a, 0] * n + relative[a, 1] * perp)
            R = Phi[j] @ n + Psi[j] @ b
            r = -np.log(np.linalg.norm(R)) / T_max - beta * lam_norm * steps[j] * dt * swimmers[a] / T_max
            if r > best:
                best, best_a, best_R = r, a, R
        actions[j] = best_a
        R_lambda -= np.log(np.linalg.norm(best_R)) / T_max
        R_E -= lam_norm * steps[j] * dt * swimmers[best_a] / T_max
        n = best_R / np.linalg.norm(best_R)
    return R_lambda, R_E, actions


# ---------------------------------------------------------------------------
# the two-interval forecast: the best pair of actions over the next two intervals, acting on the first
# ---------------------------------------------------------------------------

@jit
def two_interval_episode(model, Phi, Psi, theta, betas, out_lambda, out_E, v):
    """The two-interval forecast's episode on one realization's maps, for every beta of ``betas`` (B,).

    At decision j every pair of actions (a, a') is tried on the true maps of intervals j and j + 1
    (:func:`lagpair.model.linear.advance`, a' from where a leaves R), and the first action of the pair of
    largest r_tot(j, a) + r_tot(j + 1, a') (Eqs. rlambda, rE, rtot) is taken (receding horizon: at t_{j+1}
    the choice is made again from the next two intervals); at the last decision only one interval is left
    and the choice is :func:`forecast_episode`'s.  Ties go to the lowest first action, strict ``>`` as
    there.  Writes out_lambda[b, v], out_E[b, v] (the episode's R_lambda, R_E).
    """
    B = betas.shape[0]
    J = model.steps.shape[0]
    c0 = np.cos(theta)
    s0 = np.sin(theta)
    start = 0.5 * np.log(c0 * c0 + s0 * s0)
    for b in range(B):
        beta = betas[b]
        rx = c0
        ry = s0
        scale = 0
        counts = np.zeros(3, dtype=np.int64)
        for j in range(J):
            r2 = rx * rx + ry * ry
            best = -np.inf
            best_a = 0
            bx = rx
            by = ry
            for a in range(N_ACTIONS):
                r, nx, ny, n2 = _interval_reward(model, Phi, Psi, j, rx, ry, r2, a, beta)
                if j + 1 < J:
                    second = -np.inf
                    for a2 in range(N_ACTIONS):
                        r_next = _interval_reward(model, Phi, Psi, j + 1, nx, ny, n2, a2, beta)[0]
                        if r_next > second:
                            second = r_next
                    r += second
                if r > best:
                    best = r
                    best_a = a
                    bx = nx
                    by = ny
            rx, ry, k = rescale(bx, by)
            scale += k
            counts[model.swimmers[best_a]] += model.steps[j]
        out_lambda[b, v], out_E[b, v] = _episode_rewards(model, rx, ry, scale, start, counts)


@jit
def _block_two(rng, models, unit, count, betas, re, maps, f_lambda, f_E, offset):
    """``count`` realizations of a block on one flow pass: the two-interval forecast at each beta and every tau."""
    for g in range(0, count, LANES):
        lanes = min(LANES, count - g)
        pass_maps(rng, models, unit, re, maps, lanes)
        for t in range(len(models)):
            G, Phi, Psi = maps[t]
            for w in range(lanes):
                two_interval_episode(models[t], Phi[w], Psi[w], re.theta[w], betas, f_lambda[t], f_E[t],
                                     offset + g + w)


def two_interval_taus(params_list, betas, n_flows: int = 20_000, seed: int = 0, stream: str = "test",
                      start: int = 0, progress: bool = False) -> list:
    """The two-interval forecast (:func:`two_interval_episode`) at every beta of ``betas`` for each ControlParams of
    ``params_list``, on one flow pass: flows ``start .. start + n_flows - 1`` of ``(seed, stream)``, the flows of
    :func:`forecast_taus` and :func:`lagpair.control.evaluation.evaluate` with these arguments (paired flow by
    flow).  Returns one :class:`~lagpair.control.evaluation.Evaluation` per ControlParams, one row per beta.
    Like the one-interval forecast it reads no observation: a clairvoyant, myopic reference (two intervals
    ahead, not the episode), not an optimum.  ValueErrors as :func:`forecast_taus`."""
    params_list, betas, n_flows, seed, stream, start = _check_pass_arguments(params_list, betas, n_flows, seed,
                                                                             stream, start)
    B = betas.size
    check_memory("n_flows", n_flows, 8 * 2 * len(params_list) * B,
                 split=f"split the flows into calls with start = multiples of {BLOCK} and combine them")
    models = tuple(p.model() for p in params_list)
    unit = pass_unit(models)
    f_lambda = tuple(np.empty((B, n_flows)) for _ in models)
    f_E = tuple(np.empty((B, n_flows)) for _ in models)
    re = allocate_realizations(models[0], unit=unit)
    maps = tuple(allocate_maps(m) for m in models)

    def run(rng, offset, count):
        _block_two(rng, models, unit, count, betas, re, maps, f_lambda, f_E, offset)

    for_each_block(n_flows, seed, stream, start, run, progress="two-interval forecast" if progress else None)
    out = []
    for t, params in enumerate(params_list):
        if not (np.isfinite(f_lambda[t]).all() and np.isfinite(f_E[t]).all()):
            fail("params", "must give finite rewards (the model overflows for these parameters)", params)
        out.append(Evaluation(f_lambda[t], f_E[t], params, seed, "linear", None))
    return out


def two_interval_reference(Phi, Psi, theta, beta, relative, swimmers, steps, dt, f, lam_norm, T_max):
    """Plain-NumPy two-interval forecast episode on one realization's maps (Phi, Psi (J, 2, 2)): the oracle of
    :func:`two_interval_episode`.  A plain double loop over the 15 x 15 pairs of actions per decision, with
    matrices and the unit separation n renormalized at each decision (as :func:`forecast_reference`): the first
    action of the pair of largest r(j, a) + r(j + 1, a') is taken, a' from the separation a leaves; at the last
    decision the best single action.  Returns (R_lambda, R_E, actions (J,))."""
    J = len(steps)

    def reward(j, n, a):
        perp = np.array([-n[1], n[0]])
        R = Phi[j] @ n + Psi[j] @ (f * (relative[a, 0] * n + relative[a, 1] * perp))
        return -np.log(np.linalg.norm(R)) / T_max - beta * lam_norm * steps[j] * dt * swimmers[a] / T_max, R

    n = np.array([np.cos(theta), np.sin(theta)])
    R_lambda = R_E = 0.0
    actions = np.empty(J, dtype=np.int64)
    for j in range(J):
        best, best_a, best_R = -np.inf, 0, None
        for a in range(len(swimmers)):
            r, R = reward(j, n, a)
            if j + 1 < J:
                m = R / np.linalg.norm(R)
                r += max(reward(j + 1, m, a2)[0] for a2 in range(len(swimmers)))
            if r > best:
                best, best_a, best_R = r, a, R
        actions[j] = best_a
        R_lambda -= np.log(np.linalg.norm(best_R)) / T_max
        R_E -= lam_norm * steps[j] * dt * swimmers[best_a] / T_max
        n = best_R / np.linalg.norm(best_R)
    return R_lambda, R_E, actions
