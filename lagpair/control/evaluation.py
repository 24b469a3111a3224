"""Evaluation of many policies on common random numbers.

Each flow realization (stationary OU amplitudes, a random place and a random
orientation, see ``lagpair.model.sampling``) is simulated once and every policy is
applied to it, so differences between policies are paired and their standard
errors small.  Two models share the flow code: ``"linear"``, the exact tangent
model (``lagpair.model.linear``), where a realization is reduced once to per-decision
matrices and the policies then advance side by side decision by decision, and
``"pair"``, the two-particle model at finite initial separation
(``lagpair.model.pair``).

Returns cumulative rewards per policy and per flow: R_lambda (Eq. totalRlambda,
the summed r_lambda of Eq. rlambda) and R_E (summed r_E of Eq. rE); R_tot =
R_lambda + beta R_E (Eq. totreward) for any beta follows without new
simulations.  The time spent with 0, 1 and 2 agents swimming (T_0, T_1, T_2 of
Sec. 4.2) comes from the same kernel (:func:`evaluate` with ``times=True``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair._runtime.jit import jit, jit_inline
from lagpair import conventions as cv
from lagpair.model.linear import (LANES, advance, allocate_maps, allocate_realizations, log_length, observe_paper,
                                  pass_maps, pass_unit, rescale)
from lagpair.model.pair import pair_episode
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import check_policies
from lagpair.model.rewards import energy_reward, separation_reward, total_reward
from lagpair.model.sampling import BLOCK, draw_realization, for_each_block
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import MIN_FLOWS, check_beta, check_choice, check_count, check_int, check_memory, check_seed, fail

__all__ = ["Evaluation", "evaluate", "evaluate_taus", "MODELS", "policy_episodes", "policy_episodes_with",
           "block_linear", "block_linear_with", "EVALUATION_KERNELS", "evaluation_kernel"]

MODELS = ("linear", "pair")


@jit_inline
def policy_episodes_with(observe, model, G, Phi, Psi, theta, policies, out_lambda, out_E, out_counts, v):
    """Every policy of ``policies`` (P, S) through one realization's maps, side by side (linear model).

    S = ``model.n_states``: the tables are over the states of the observation model whose kernel is
    ``observe`` (the paper's: :func:`lagpair.model.linear.observe_paper`; the others:
    :mod:`lagpair.extensions.observations`).

    Each decision is :func:`lagpair.model.linear.decision` with that observation; the policies' separation
    vectors start at (cos theta, sin theta) and are never renormalized, so
    R_lambda is read off their final lengths (Eq. totalRlambda) and R_E off the
    time steps spent with 1 and 2 agents swimming (Eq. rE summed).  Writes
    out_lambda[p, v], out_E[p, v] and, if ``out_counts`` is not empty, the steps
    with 0, 1, 2 swimmers into out_counts[p, v].  The per-policy state is
    allocated here, so that LLVM can vectorize the loop over policies.
    """
    P = policies.shape[0]
    rx = np.empty(P)
    ry = np.empty(P)
    state = np.empty(P, dtype=np.int64)
    scale = np.zeros(P, dtype=np.int64)
    counts = np.zeros((3, P), dtype=np.int64)
    c0 = np.cos(theta)
    s0 = np.sin(theta)
    first = observe(model, G, 0, c0, s0, cv.FIRST_PREV_ACTION, c0, s0)
    for p in range(P):
        rx[p] = c0
        ry[p] = s0
        state[p] = first
    for j in range(model.steps.shape[0]):
        n_j = model.steps[j]
        for p in range(P):
            a = policies[p, state[p]]
            x, y = advance(model, Phi, Psi, j, rx[p], ry[p], a)
            s = observe(model, G, j + 1, x, y, a, rx[p], ry[p])
            x, y, k = rescale(x, y)
            rx[p] = x
            ry[p] = y
            state[p] = s
            scale[p] += k
            counts[model.swimmers[a], p] += n_j
    start = 0.5 * np.log(c0 * c0 + s0 * s0)
    for p in range(P):
        out_lambda[p, v] = separation_reward(log_length(rx[p], ry[p], scale[p]) - start, model.T_max)
        out_E[p, v] = energy_reward((counts[1, p] + 2 * counts[2, p]) * model.dt, model.lam_norm, model.T_max)
    if out_counts.shape[0] > 0:
        for p in range(P):
            for k in range(3):
                out_counts[p, v, k] = counts[k, p]


@jit
def policy_episodes(model, G, Phi, Psi, theta, policies, out_lambda, out_E, out_counts, v):
    """:func:`policy_episodes_with` the paper's 16 states (:func:`lagpair.model.linear.observe_paper`)."""
    policy_episodes_with(observe_paper, model, G, Phi, Psi, theta, policies, out_lambda, out_E, out_counts, v)


@jit_inline
def block_linear_with(observe, rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts, offset):
    """``count`` realizations of a block on one flow pass at ``unit`` steps: for every t, the rewards of every
    policy of ``policies[t]`` at the decision time of ``models[t]`` into out_*[t][:, offset + i] (the interval
    maps of each tau composed from the pass, :func:`lagpair.model.linear.compose`), the states those of the
    observation kernel ``observe`` (:func:`policy_episodes_with`)."""
    for g in range(0, count, LANES):
        lanes = min(LANES, count - g)
        pass_maps(rng, models, unit, re, maps, lanes)
        for t in range(len(models)):
            G, Phi, Psi = maps[t]
            for w in range(lanes):
                policy_episodes_with(observe, models[t], G[w], Phi[w], Psi[w], re.theta[w], policies[t],
                                     out_lambda[t], out_E[t], out_counts[t], offset + g + w)


@jit
def block_linear(rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts, offset):
    """:func:`block_linear_with` the paper's 16 states: compiled once, kept on disk."""
    block_linear_with(observe_paper, rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts,
                      offset)


#: The evaluation kernel of each observation model: a module-level wrapper of :func:`block_linear_with` (so
#: that numba keeps it on disk), the paper's here; :mod:`lagpair.extensions.kernels` adds the others.
EVALUATION_KERNELS = {"paper": block_linear}


def evaluation_kernel(observation: str):
    """The kernel of :data:`EVALUATION_KERNELS` for ``observation``, chosen once per call of :func:`evaluate_taus`;
    a model the core does not hold is added by :mod:`lagpair.extensions` (else a ValueError names it)."""
    kernel = EVALUATION_KERNELS.get(observation)
    if kernel is None:
        fail("observation", "is an extension of the paper's model: evaluate it with lagpair.extensions.evaluate "
                            "(importing lagpair.extensions adds its kernels)", observation)
    return kernel


@jit
def _block_pair(rng, model, count, policies, amps, out_lambda, out_E, offset):
    for i in range(count):
        x0, y0, theta = draw_realization(rng, model.L, model.sigma, model.decay, model.noise, amps)
        for p in range(policies.shape[0]):
            rl, re, _ = pair_episode(model, amps, x0, y0, theta, policies[p])
            out_lambda[p, offset + i] = rl
            out_E[p, offset + i] = re


@dataclass(frozen=True)
class Evaluation:
    """Per-flow cumulative rewards of P policies on the same V flows.

    R_lambda, R_E : arrays (P, V).  All statistics are means over flows with
    their standard errors (sample std / sqrt(V), ``stats.mean_stderr``).
    counts : (P, V, 3) time steps with 0, 1, 2 agents swimming, or None.
    """

    R_lambda: np.ndarray
    R_E: np.ndarray
    params: ControlParams
    seed: int
    model: str
    counts: np.ndarray | None = None

    @property
    def n_policies(self) -> int:
        return self.R_lambda.shape[0]

    @property
    def n_flows(self) -> int:
        return self.R_lambda.shape[1]

    def R_tot(self, beta: float) -> np.ndarray:
        """Per-flow R_tot = R_lambda + beta R_E (Eq. totreward), shape (P, V)."""
        return total_reward(self.R_lambda, self.R_E, check_beta("beta", beta))

    def _values(self, what, beta):
        check_choice("what", what, ("R_lambda", "R_E", "R_tot"))
        check_count("n_flows", self.n_flows, MIN_FLOWS)  # a standard error needs 2 flows, as on the command line
        return self.R_tot(beta) if what == "R_tot" else getattr(self, what)

    def mean(self, what: str = "R_lambda", beta: float = 0.0):
        """(mean, stderr) arrays over flows, for ``what`` in {"R_lambda", "R_E", "R_tot"}."""
        return mean_stderr(self._values(what, beta))

    def paired_difference(self, i: int, j: int, beta: float = 0.0, what: str = "R_tot"):
        """(mean, stderr) of the per-flow difference policy i - policy j (common random numbers)."""
        x = self._values(what, beta)
        return tuple(float(v) for v in mean_stderr(x[i] - x[j]))

    def times(self):
        """(T_0, T_1, T_2) per policy and flow, (P, V, 3): time with 0, 1, 2 agents swimming (Sec. 4.2)."""
        if self.counts is None:
            raise ValueError("times: this evaluation did not record them; call evaluate(..., times=True)")
        return self.counts * self.params.flow.dt

    def summary(self, i: int, beta: float | None = None) -> dict:
        """JSON-ready figures of policy i: R_lambda, R_E (and R_tot at ``beta``) with stderrs."""
        check_count("n_flows", self.n_flows, MIN_FLOWS)
        ml, sl = mean_stderr(self.R_lambda[i])
        me, se = mean_stderr(self.R_E[i])
        out = {"R_lambda": float(ml), "R_lambda_stderr": float(sl), "R_E": float(me), "R_E_stderr": float(se)}
        if beta is not None:
            mt, st = mean_stderr(self.R_tot(beta)[i])
            out.update({"beta": float(beta), "R_tot": float(mt), "R_tot_stderr": float(st)})
        return out


def flow_bytes(n_policies: int, times: bool = False) -> int:
    """Bytes an evaluation holds per flow: R_lambda and R_E of every policy and, for the statistics that
    follow (R_tot, centred copies), as much again; the swimming counts with ``times``."""
    return 8 * n_policies * (4 + (3 if times else 0))


def check_policies_list(policies_list, params_list, name: str = "policies") -> tuple:
    """One stack of tables per ControlParams, each checked against its observation model (``check_policies``:
    shape (P_t, params_list[t].n_states), actions in 0..14, cast to C-contiguous int64): what the kernels
    read, ``policies[p, state]`` for every state of the model, stays in bounds."""
    if isinstance(policies_list, (str, bytes)) or not hasattr(policies_list, "__len__"):
        fail(name, f"must be a list holding one array of policies per ControlParams ({len(params_list)})",
             type(policies_list).__name__)
    if len(policies_list) != len(params_list):
        fail(name, f"must hold one array of policies per ControlParams ({len(params_list)})", len(policies_list))
    many = len(params_list) > 1
    return tuple(check_policies(p, f"{name}[{t}]" if many else name, observation=q.observation)
                 for t, (p, q) in enumerate(zip(policies_list, params_list)))


def _check_outputs_finite(params, *arrays):
    """The guard behind the bounds of the validation layer: refuse, with the parameters, non-finite rewards."""
    for arr in arrays:
        if not np.isfinite(arr).all():
            fail("params", "must give finite rewards (the model overflows for these parameters: bring f, u_rms, "
                           "L, dt, delta0 closer to the paper's)", params)


def evaluate(policies, params: ControlParams | None = None, n_flows: int = 10_000, seed: int = 0,
             model: str = "linear", stream: str = "validation", start: int = 0, progress: bool = False,
             times: bool = False) -> Evaluation:
    """Evaluate each policy of ``policies`` (P, S) on the same ``n_flows`` flow realizations.

    S = ``params.n_states``, the states of ``params.observation`` (16 for "paper"; ``extensions.observations.lift`` makes a
    richer observation's table of a 16-state one, acting as it does); a table of another size, an action
    outside 0..14 or a non-integer is refused with a ValueError naming ``policies``.  The two-particle
    model ("pair") sees the paper's states only.

    Realizations ``start .. start + n_flows - 1`` of ``(seed, stream)`` are used
    (``start`` a multiple of ``sampling.BLOCK``), so two calls with the same
    arguments, or one call split in block-aligned pieces, give identical numbers.
    ``times=True`` (linear model) also records the swimming time budget
    (:meth:`Evaluation.times`).

    Parameters
    ----------
    policies : array_like of int, shape (P, S) or (S,)
        The policy tables, entries in 0..14 (:mod:`lagpair.control.policies`).
    params : ControlParams, optional
        The control problem (default: the paper's values, ``ControlParams()``).
    n_flows : int, default 10,000
        Flow realizations, >= 1; every policy plays on the same ones (common random numbers).
    seed : int, default 0
        Seed of the realizations.
    model : {"linear", "pair"}
        The exact tangent model (:mod:`lagpair.model.linear`) or the two-particle model at separation
        ``params.delta0`` (:mod:`lagpair.model.pair`).
    stream : str, default "validation"
        The stream of random numbers (``sampling.STREAMS``: "validation", "test", ...).
    start : int, default 0
        The first realization, a multiple of ``sampling.BLOCK``.
    progress : bool, default False
        Show a progress bar.
    times : bool, default False
        Also record the time with 0, 1, 2 agents swimming (linear model only).

    Returns
    -------
    Evaluation
        The per-flow cumulative rewards ``R_lambda``, ``R_E`` (P, V), with ``summary(i, beta)``,
        ``mean(what, beta)`` and ``paired_difference(i, j, beta)`` (means with their standard errors).

    Raises
    ------
    ValueError
        If a policy, a count, the seed, the stream or the model is invalid, or the flows would not fit in
        memory (the message names the parameter).

    Examples
    --------
    >>> import numpy as np
    >>> import lagpair as lp
    >>> both = np.stack([lp.policies.naive(), lp.policies.passive()])
    >>> ev = lp.evaluate(both, lp.ControlParams(tau=0.3), n_flows=256, seed=1)
    >>> ev.R_lambda.shape
    (2, 256)
    >>> d, se = ev.paired_difference(0, 1, beta=0.0)  # naive - passive on the same flows
    >>> bool(d > 5 * se)
    True
    """
    params = check_params(params)
    check_choice("model", model, MODELS)
    if times and model != "linear":
        raise ValueError("times: the swimming time budget is recorded by the linear model only")
    if model == "pair" and params.observation != "paper":
        fail("observation", "must be paper with model='pair' (the two-particle model sees the paper's 16 states)",
             params.observation)
    if model == "linear":
        return evaluate_taus([policies], [params], n_flows, seed, stream, start, progress, times)[0]
    pol = check_policies(policies, observation=params.observation)
    n_flows = check_count("n_flows", n_flows)
    seed = check_seed("seed", seed)
    start = check_int("start", start, 0)
    P = pol.shape[0]
    check_memory("n_flows", n_flows, flow_bytes(P, times),
                 split=f"split the flows into calls with start = multiples of {BLOCK} and combine them")
    m = params.model()
    out_lambda = np.empty((P, n_flows))
    out_E = np.empty((P, n_flows))
    amps = np.empty((params.n_steps + 1, m.sigma.size, 2))

    def run(rng, offset, count):
        _block_pair(rng, m, count, pol, amps, out_lambda, out_E, offset)

    for_each_block(n_flows, seed, stream, start, run, progress=f"evaluate ({model})" if progress else None)
    _check_outputs_finite(params, out_lambda, out_E)
    return Evaluation(out_lambda, out_E, params, seed, model, None)


def evaluate_taus(policies_list, params_list, n_flows: int = 10_000, seed: int = 0, stream: str = "validation",
                  start: int = 0, progress: bool = False, times: bool = False) -> list:
    """:func:`evaluate` (linear model) at several decision times on one flow pass: for each t, the policies
    ``policies_list[t]`` (P_t, S_t) (S_t = ``params_list[t].n_states``) with ``params_list[t]``, on the same flows.

    Each flow is integrated once (:func:`lagpair.model.linear.draw_lanes`) and every tau's interval maps composed
    from it; result t is bit for bit ``evaluate(policies_list[t], params_list[t], ...)``.  The
    ControlParams must share the flow, the integrator and the episode length
    (:func:`lagpair.control.learning.check_pass`).
    """
    from lagpair.control.learning import check_pass

    params_list = check_pass(params_list, same_observation=True)
    kernel = evaluation_kernel(params_list[0].observation)
    pols = check_policies_list(policies_list, params_list)
    n_flows = check_count("n_flows", n_flows)
    seed = check_seed("seed", seed)
    start = check_int("start", start, 0)
    P = sum(p.shape[0] for p in pols)
    check_memory("n_flows", n_flows, flow_bytes(P, times),
                 split=f"split the flows into calls with start = multiples of {BLOCK} and combine them")
    models = tuple(p.model() for p in params_list)
    unit = pass_unit(models)
    out_lambda = tuple(np.empty((p.shape[0], n_flows)) for p in pols)
    out_E = tuple(np.empty((p.shape[0], n_flows)) for p in pols)
    out_counts = tuple(np.zeros((p.shape[0], n_flows, 3) if times else (0, 0, 3), dtype=np.int64) for p in pols)
    re = allocate_realizations(models[0], unit=unit)
    maps = tuple(allocate_maps(m) for m in models)

    def run(rng, offset, count):
        kernel(rng, models, unit, count, pols, re, maps, out_lambda, out_E, out_counts, offset)

    for_each_block(n_flows, seed, stream, start, run, progress="evaluate (linear)" if progress else None)
    out = []
    for t, params in enumerate(params_list):
        _check_outputs_finite(params, out_lambda[t], out_E[t])
        out.append(Evaluation(out_lambda[t], out_E[t], params, seed, "linear", out_counts[t] if times else None))
    return out
