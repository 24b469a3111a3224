"""Diagnostics of the control problem: what the agents see, decision by decision.

What lives here (chapter 3):

* **traces** -- per-decision records of episodes in the linear model:
  (sigma_par, sigma_perp) of Eqs. (long_vel), (perp_vel), the state, the action
  and the log growth of the separation, for several policies on the same flows
  (:func:`trace_episodes`; kernel :func:`linear_trace`, reference
  :func:`lagpair.model.linear.episode_reference`).  They feed Fig. 2 rebuilt and the 16-state
  visitation histogram (:func:`visitation`, :func:`visitation_vs_c`).

The sensitivity of the results to the open choices is :mod:`lagpair.analyses.sensitivity`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair._runtime.jit import jit
from lagpair.model.actions import RELATIVE, SWIMMERS
from lagpair.model.flow import ou_series_reference
from lagpair.model.linear import LANES, allocate_realizations, decision, episode_reference, interval_maps_reference, realize, rescale
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import check_policies
from lagpair.model.rewards import energy_reward, separation_reward, swim_time
from lagpair.model.sampling import BLOCK, STREAMS, block_generator, blocks, for_each_block
from lagpair.model.states import N_STATES, sigmas, state_index, state_of_sigmas
from lagpair._runtime.checks import check_choice, check_int, check_positive, check_seed

__all__ = [
    "Trace",
    "linear_trace",
    "trace_episodes",
    "trace_episodes_reference",
    "visitation",
    "visitation_vs_c",
]


# ---------------------------------------------------------------------------
# per-decision traces of the linear model
# ---------------------------------------------------------------------------

@jit
def linear_trace(model, G, Phi, Psi, theta, policy, sig_par, sig_perp, states, actions, log_growth):
    """Record one episode of a policy table in the linear model, decision by decision.

    The episode of :func:`lagpair.control.evaluation.policy_episodes`, one
    :func:`lagpair.model.linear.decision` per interval; fills, for each decision j,
    sigma_par and sigma_perp at t_j (Eqs. long_vel, perp_vel in the linear limit),
    the state, the action and ln(dX(t_{j+1}) / dX(t_j)), whose sum over j is
    -T_max R_lambda (Eqs. rlambda, totalRlambda).
    """
    rx = np.cos(theta)
    ry = np.sin(theta)
    for j in range(model.steps.shape[0]):
        sp, sq = sigmas(G[j, 0], G[j, 1], G[j, 2], G[j, 3], rx, ry)
        s = state_index(sp, sq, model.c)
        a = policy[s]
        sig_par[j] = sp
        sig_perp[j] = sq
        states[j] = s
        actions[j] = a
        _, rx, ry, g = decision(model, G, Phi, Psi, j, rx, ry, a)
        rx, ry, _ = rescale(rx, ry)
        log_growth[j] = g


@jit
def _block_trace(rng, model, count, policies, re, sig_par, sig_perp, states, actions, log_growth, offset):
    for g in range(0, count, LANES):
        lanes = min(LANES, count - g)
        realize(rng, model, re, lanes)
        for w in range(lanes):
            v = offset + g + w
            for p in range(policies.shape[0]):
                linear_trace(model, re.G[w], re.Phi[w], re.Psi[w], re.theta[w], policies[p],
                             sig_par[p, v], sig_perp[p, v], states[p, v], actions[p, v], log_growth[p, v])


@dataclass(frozen=True)
class Trace:
    """Decision-by-decision records of P policies on the same V flows, J decisions each.

    sig_par, sig_perp, log_growth : float arrays (P, V, J); states, actions :
    int arrays (P, V, J); steps : (J,) time steps of each interval.
    """

    sig_par: np.ndarray
    sig_perp: np.ndarray
    states: np.ndarray
    actions: np.ndarray
    log_growth: np.ndarray
    steps: np.ndarray
    params: ControlParams
    seed: int
    stream: str | int

    def R_lambda(self, n_intervals: int | None = None) -> np.ndarray:
        """Per-flow R_lambda (P, V) over the first ``n_intervals`` intervals (all by default), Eqs. (rlambda), (Rtot)."""
        n = self.steps.size if n_intervals is None else check_int("n_intervals", n_intervals, 1, self.steps.size)
        return separation_reward(self.log_growth[..., :n].sum(axis=-1), self.params.T_max)

    def R_E(self, n_intervals: int | None = None) -> np.ndarray:
        """Per-flow R_E (P, V) over the first ``n_intervals`` intervals, Eq. (rE) with tau_j = steps[j] dt."""
        n = self.steps.size if n_intervals is None else check_int("n_intervals", n_intervals, 1, self.steps.size)
        swim = swim_time(self.steps[:n], SWIMMERS[self.actions[..., :n]], self.params.flow.dt)
        return energy_reward(swim.sum(axis=-1), self.params.lam_norm, self.params.T_max)


def _check_stream(stream):
    if isinstance(stream, str):
        return check_choice("stream", stream, tuple(STREAMS))
    return check_int("stream", stream, 0)


def trace_episodes(policies, params: ControlParams | None = None, n_flows: int = 2000, seed: int = 0,
                   stream: str | int = "diagnostics", start: int = 0) -> Trace:
    """Trace each policy of ``policies`` (P, 16) on the same ``n_flows`` realizations (linear model).

    Realizations are those of :func:`lagpair.control.evaluation.evaluate` for the same
    (seed, stream, start), so with ``stream="validation"`` the traced rewards
    equal the evaluated ones flow by flow.
    """
    params = check_params(params)
    pol = check_policies(policies)
    n_flows = check_int("n_flows", n_flows, 1)
    seed = check_seed("seed", seed)
    stream = _check_stream(stream)
    start = check_int("start", start, 0)
    steps = params.steps
    model = params.model()
    shape = (pol.shape[0], n_flows, steps.size)
    sig_par, sig_perp, log_growth = np.empty(shape), np.empty(shape), np.empty(shape)
    states, actions = np.empty(shape, dtype=np.int64), np.empty(shape, dtype=np.int64)
    re = allocate_realizations(model)

    def run(rng, offset, count):
        _block_trace(rng, model, count, pol, re, sig_par, sig_perp, states, actions, log_growth, offset)

    for_each_block(n_flows, seed, stream, start, run)
    return Trace(sig_par, sig_perp, states, actions, log_growth, steps, params, seed, stream)


def trace_episodes_reference(policies, params: ControlParams | None = None, n_flows: int = 2, seed: int = 0,
                             stream: str | int = "diagnostics") -> Trace:
    """Plain-NumPy reference of :func:`trace_episodes` (slow: a few flows only).

    Draws each realization in the order of :func:`lagpair.model.sampling.draw_realization`
    (x0, y0, theta, then the OU series) with :func:`lagpair.model.flow.ou_series_reference`.
    """
    params = check_params(params)
    pol = check_policies(policies)
    fp = params.flow
    steps = params.steps
    shape = (pol.shape[0], n_flows, steps.size)
    out = {name: np.empty(shape) for name in ("sig_par", "sig_perp", "log_growth")}
    out.update({name: np.empty(shape, dtype=np.int64) for name in ("states", "actions")})
    for b, first, count in blocks(n_flows, block=BLOCK):
        rng = block_generator(seed, stream, b)
        for i in range(count):
            x0, y0, theta = fp.L * rng.random(), fp.L * rng.random(), 2.0 * np.pi * rng.random()
            amps = ou_series_reference(rng, int(steps.sum()), fp.sigma, fp.decay, fp.noise)
            G, Phi, Psi = interval_maps_reference(amps, fp.k, fp.dt, x0, y0, steps)
            for p in range(pol.shape[0]):
                _, _, st, ac, growth, sp, sq = episode_reference(G, Phi, Psi, theta, pol[p], RELATIVE, SWIMMERS, steps,
                                                                 fp.dt, params.f, params.c, params.lam_norm,
                                                                 params.T_max)
                for name, value in zip(("sig_par", "sig_perp", "states", "actions", "log_growth"),
                                       (sp, sq, st, ac, growth)):
                    out[name][p, first + i] = value
    return Trace(steps=steps, params=params, seed=seed, stream=stream, **out)


def visitation(states: np.ndarray, stderr: bool = False):
    """Visitation frequencies of the 16 states over the last two axes of ``states`` (..., V, J) -> (..., 16).

    Every decision of every episode counts once.  With ``stderr=True`` also
    returns the standard error of each frequency, from the spread of the
    per-episode frequencies over the V episodes (decisions within an episode
    are correlated, episodes are independent).
    """
    states = np.asarray(states)
    if states.ndim < 2:
        raise ValueError(f"states must have shape (..., episodes, decisions), got {states.shape}")
    per_episode = np.stack([(states == s).mean(axis=-1) for s in range(N_STATES)], axis=-1)  # (..., V, 16)
    freqs = per_episode.mean(axis=-2)
    if not stderr:
        return freqs
    n = per_episode.shape[-2]
    return freqs, per_episode.std(axis=-2, ddof=1) / np.sqrt(n)


def _state_blind(policy) -> bool:
    # a constant table takes the same action whatever the state, so its episodes do not depend on c
    return bool(np.all(policy == policy[0]))


def visitation_vs_c(policies, cs, params: ControlParams | None = None, n_flows: int = 2000, seed: int = 0,
                    stream: str | int = "diagnostics") -> np.ndarray:
    """State visitation frequencies (C, P, 16) for each state constant c in ``cs``.

    The thresholds (-c, 0, c) of ``conventions.STATE_THRESHOLDS``.  For policies
    whose table is constant (naive, passive) the episodes do not depend on c and
    one trace is re-binned; other policies are traced again for each c.
    """
    params = check_params(params)
    pol = check_policies(policies)
    cs = [check_positive("c", c) for c in np.atleast_1d(cs)]
    out = np.empty((len(cs), pol.shape[0], N_STATES))
    blind = [p for p in range(pol.shape[0]) if _state_blind(pol[p])]
    if blind:
        tr = trace_episodes(pol[blind], params, n_flows, seed, stream)
        for ic, c in enumerate(cs):
            out[ic, blind] = visitation(state_of_sigmas(tr.sig_par, tr.sig_perp, c))
    other = [p for p in range(pol.shape[0]) if p not in blind]
    if other:
        for ic, c in enumerate(cs):
            tr = trace_episodes(pol[other], params.replace(c=c), n_flows, seed, stream)
            out[ic, other] = visitation(tr.states)
    return out
