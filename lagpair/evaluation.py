"""Evaluation of many policies on common random numbers.

Each flow realization (stationary OU amplitudes, a random place and a random
orientation, see ``lagpair.sampling``) is simulated once and every policy is
applied to it, so differences between policies are paired and their standard
errors small.  Two models share the flow code: ``"linear"``, the exact tangent
model (``lagpair.linear``), where a realization is reduced once to per-decision
matrices, and ``"pair"``, the two-particle model at finite initial separation
(``lagpair.pair``).

Returns cumulative rewards per policy and per flow: R_lambda (Eq. Rtot, summed
r_lambda of Eq. rlambda) and R_E (summed r_E of Eq. rE); R_tot = R_lambda + beta R_E
(Eq. totreward) for any beta follows without new simulations.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .actions import AGENT_DIRECTIONS, RELATIVE, SWIMMERS
from .linear import allocate_realization, linear_episode, realize
from .pair import pair_episode
from .params import ControlParams
from .policies import check_policies
from .sampling import BLOCK, block_generator, blocks, draw_realization
from .validation import check_choice, check_finite, check_int, check_seed

__all__ = ["Evaluation", "evaluate", "MODELS"]

MODELS = ("linear", "pair")


@njit(cache=True)
def _block_linear(rng, count, policies, L, sigma, decay, noise, k, dt, steps, relative, swimmers,
                  f, c, lam_norm, T_max, out_lambda, out_E, offset):
    amps, G, Phi, Psi = allocate_realization(sigma.shape[0], steps)
    for i in range(count):
        theta = realize(rng, L, sigma, decay, noise, k, dt, steps, amps, G, Phi, Psi)
        for p in range(policies.shape[0]):
            rl, re = linear_episode(G, Phi, Psi, theta, policies[p], relative, swimmers, steps, dt, f, c, lam_norm, T_max)
            out_lambda[p, offset + i] = rl
            out_E[p, offset + i] = re


@njit(cache=True)
def _block_pair(rng, count, policies, L, sigma, decay, noise, k, dt, steps, directions, swimmers,
                f, c, lam_norm, T_max, delta0, out_lambda, out_E, offset):
    n_steps = 0
    for j in range(steps.shape[0]):
        n_steps += steps[j]
    amps = np.empty((n_steps + 1, sigma.shape[0], 2))
    for i in range(count):
        x0, y0, theta = draw_realization(rng, L, sigma, decay, noise, amps)
        for p in range(policies.shape[0]):
            rl, re, _ = pair_episode(amps, k, dt, x0, y0, theta, delta0, policies[p], directions, swimmers,
                                     steps, f, c, lam_norm, T_max)
            out_lambda[p, offset + i] = rl
            out_E[p, offset + i] = re


@dataclass(frozen=True)
class Evaluation:
    """Per-flow cumulative rewards of P policies on the same V flows.

    R_lambda, R_E : arrays (P, V).  All statistics are means over flows with
    their standard errors (sample std / sqrt(V)).
    """

    R_lambda: np.ndarray
    R_E: np.ndarray
    params: ControlParams
    seed: int
    model: str

    @property
    def n_policies(self) -> int:
        return self.R_lambda.shape[0]

    @property
    def n_flows(self) -> int:
        return self.R_lambda.shape[1]

    def R_tot(self, beta: float) -> np.ndarray:
        """Per-flow R_tot = R_lambda + beta R_E (Eq. totreward), shape (P, V)."""
        beta = check_finite("beta", beta)
        return self.R_lambda + beta * self.R_E

    @staticmethod
    def _mean_se(x):
        x = np.asarray(x)
        n = x.shape[-1]
        se = x.std(axis=-1, ddof=1) / np.sqrt(n) if n > 1 else np.full(x.shape[:-1], np.nan)
        return x.mean(axis=-1), se

    def mean(self, what: str = "R_lambda", beta: float = 0.0):
        """(mean, stderr) arrays over flows, for ``what`` in {"R_lambda", "R_E", "R_tot"}."""
        check_choice("what", what, ("R_lambda", "R_E", "R_tot"))
        x = self.R_tot(beta) if what == "R_tot" else getattr(self, what)
        return self._mean_se(x)

    def paired_difference(self, i: int, j: int, beta: float = 0.0, what: str = "R_tot"):
        """(mean, stderr) of the per-flow difference policy i - policy j (common random numbers)."""
        check_choice("what", what, ("R_lambda", "R_E", "R_tot"))
        x = self.R_tot(beta) if what == "R_tot" else getattr(self, what)
        return tuple(float(v) for v in self._mean_se(x[i] - x[j]))

    def summary(self, i: int, beta: float | None = None) -> dict:
        """JSON-ready figures of policy i: R_lambda, R_E (and R_tot at ``beta``) with stderrs."""
        ml, sl = self._mean_se(self.R_lambda[i])
        me, se = self._mean_se(self.R_E[i])
        out = {"R_lambda": float(ml), "R_lambda_stderr": float(sl), "R_E": float(me), "R_E_stderr": float(se)}
        if beta is not None:
            mt, st = self._mean_se(self.R_tot(beta)[i])
            out.update({"beta": float(beta), "R_tot": float(mt), "R_tot_stderr": float(st)})
        return out


def evaluate(policies, params: ControlParams | None = None, n_flows: int = 10_000, seed: int = 0,
             model: str = "linear", stream: str = "validation", start: int = 0, progress: bool = False) -> Evaluation:
    """Evaluate each policy of ``policies`` (P, 16) on the same ``n_flows`` flow realizations.

    Realizations ``start .. start + n_flows - 1`` of ``(seed, stream)`` are used
    (``start`` a multiple of ``sampling.BLOCK``), so two calls with the same
    arguments, or one call split in block-aligned pieces, give identical numbers.
    """
    params = ControlParams() if params is None else params
    if not isinstance(params, ControlParams):
        raise ValueError(f"params must be a ControlParams, got {type(params).__name__}")
    pol = check_policies(policies)
    n_flows = check_int("n_flows", n_flows, 1)
    seed = check_seed("seed", seed)
    check_choice("model", model, MODELS)
    start = check_int("start", start, 0)
    fp = params.flow
    steps = params.steps
    out_lambda = np.empty((pol.shape[0], n_flows))
    out_E = np.empty((pol.shape[0], n_flows))
    chunks = list(blocks(n_flows, start=start, block=BLOCK))
    if progress:
        from tqdm.auto import tqdm

        chunks = tqdm(chunks, desc=f"evaluate ({model})", unit="block")
    for b, first, count in chunks:
        rng = block_generator(seed, stream, b)
        # a block's generator is shared by its realizations in order: skip the ones before `first`
        skip = first - b * BLOCK
        if skip:
            _skip_realizations(rng, skip, params)
        offset = first - start
        if model == "linear":
            _block_linear(rng, count, pol, fp.L, fp.sigma, fp.decay, fp.noise, fp.k, fp.dt, steps, RELATIVE, SWIMMERS,
                          params.f, params.c, params.lam_norm, params.T_max, out_lambda, out_E, offset)
        else:
            _block_pair(rng, count, pol, fp.L, fp.sigma, fp.decay, fp.noise, fp.k, fp.dt, steps, AGENT_DIRECTIONS,
                        SWIMMERS, params.f, params.c, params.lam_norm, params.T_max, params.delta0,
                        out_lambda, out_E, offset)
    return Evaluation(out_lambda, out_E, params, seed, model)


def _skip_realizations(rng, count, params: ControlParams):
    fp = params.flow
    amps = np.empty((params.n_steps + 1, fp.sigma.size, 2))
    for _ in range(count):
        draw_realization(rng, fp.L, fp.sigma, fp.decay, fp.noise, amps)
