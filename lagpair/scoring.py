"""Validating learned policies with the 81 heuristics on common flows (paper Sec. 3).

Every learned greedy policy is validated on flows 0..V-1 of stream
"validation" together with the 81 heuristics (naive and passive are two of
them): common random numbers, so that the differences learned - heuristic are
paired.  The flows are streamed in chunks; for every policy the engine keeps
the mean of x = (R_lambda, R_E), its centred second moments and its centred
co-moments with each heuristic (:class:`lagpair.stats.CrossMoments`), so the
mean and the standard error of <R_tot> = <R_lambda> + beta <R_E> (Eq. totreward)
at any beta, and of any paired difference, come out of one pass without
storing V numbers per policy.  Chunks are combined exactly and may go to
several processes; the numbers do not depend on how.
"""
from __future__ import annotations

import numpy as np

from .evaluation import evaluate
from .params import ControlParams
from .parallel import n_processes, parallel_map
from .policies import all_heuristics, check_policies
from .sampling import BLOCK
from .stats import CrossMoments
from .validation import MIN_FLOWS, check_count, check_memory, check_params, check_seed

__all__ = ["CHUNK", "HEURISTICS", "ValidationMoments", "validate_policies"]

#: The 81 heuristic policies, rows in the order of ``policies.heuristic_codes``.
HEURISTICS = all_heuristics()
#: Flows per validation chunk (a multiple of sampling.BLOCK; fixed, so sums do not depend on n_jobs).
CHUNK = 8 * BLOCK
#: Chunks evaluated before their moments are folded into the total: bounds the memory of a long validation
#: (the fold is always chunk 0, 1, 2, ... in order, so the numbers do not depend on it nor on n_jobs).
FOLD_EVERY = 64


def validation_bytes(n_policies: int, n_jobs: int = 1) -> int:
    """Bytes a validation of ``n_policies`` holds: per process the rewards of one chunk (policies and the 81
    heuristics, with their centred copies), and the co-moments (P x 81 x 2 x 2) of FOLD_EVERY + 1 chunks."""
    per_chunk = 8 * (n_policies + len(HEURISTICS)) * 2 * CHUNK * 3
    moments = 8 * (n_policies * len(HEURISTICS) * 4 + (n_policies + len(HEURISTICS)) * 6)
    return max(1, n_jobs) * per_chunk + (FOLD_EVERY + 1) * moments


class ValidationMoments(CrossMoments):
    """Means and centred co-moments over V flows of x = (R_lambda, R_E), for P policies and the 81 heuristics.

    ``x``: the policies' :class:`~lagpair.stats.CoMoments` (mean (P, 2), M2 (P, 2, 2));
    ``y``: the heuristics' (mean (81, 2), M2 (81, 2, 2)); ``C`` (P, 81, 2, 2) the
    cross co-moments.  Every statistic below follows for any beta.
    """

    # -- the moments, by the names of the validation -------------------------
    @property
    def mean(self) -> np.ndarray:
        """(P, 2): the policies' mean (R_lambda, R_E)."""
        return self.x.mean

    @property
    def M2(self) -> np.ndarray:
        return self.x.M2

    @property
    def h_mean(self) -> np.ndarray:
        """(81, 2): the heuristics' mean (R_lambda, R_E)."""
        return self.y.mean

    @property
    def h_M2(self) -> np.ndarray:
        return self.y.M2

    @property
    def cross(self) -> np.ndarray:
        return self.C

    # -- statistics -------------------------------------------------------------
    def R_tot(self, beta: float):
        """(mean, stderr) of <R_tot> = <R_lambda> + beta <R_E> (Eq. totreward) for the P policies, (P,) each."""
        return self.x.weighted(np.array([1.0, beta]))

    def means(self):
        """(mean, stderr) of (R_lambda, R_E), (P, 2) each."""
        return self.x.mean_stderr()

    def heuristic_means(self):
        """(mean, stderr) of (R_lambda, R_E) for the 81 heuristics, (81, 2) each."""
        return self.y.mean_stderr()

    def minus_heuristics(self, beta):
        """(mean, stderr) of the paired difference R_tot(policy p) - R_tot(heuristic q), (P, 81) each.

        ``beta`` is a number or a (P,) array (each policy at its own beta).
        """
        beta = np.broadcast_to(np.asarray(beta, dtype=float), (self.x.mean.shape[0],))
        return self.difference(np.stack([np.ones_like(beta), beta], axis=-1))


def _chunk_moments(policies, params, first, count, seed) -> ValidationMoments:
    ev = evaluate(np.vstack([policies, HEURISTICS]), params, n_flows=count, seed=seed, stream="validation",
                  start=first)
    x = np.stack([ev.R_lambda, ev.R_E], axis=1)  # (P + 81, 2, V)
    P = len(policies)
    return ValidationMoments.from_data(x[:P], x[P:])


def validate_policies(policies, params: ControlParams | None = None, n_flows: int = 10_000, seed: int = 0,
                      n_jobs: int | None = 1) -> ValidationMoments:
    """Validate ``policies`` (P, 16) with the 81 heuristics on flows 0..n_flows-1 of (seed, "validation")."""
    params = check_params(params)
    pol = check_policies(policies)
    n_flows = check_count("validate", n_flows, MIN_FLOWS)
    seed = check_seed("seed", seed)
    procs = n_processes(n_jobs, FOLD_EVERY)
    # each policy adds its share of a chunk's rewards and of the co-moments; the 81 heuristics are the fixed part
    check_memory("policies", len(pol), validation_bytes(1, procs) - validation_bytes(0, procs),
                 validation_bytes(0, procs), split="validate the policies in several calls")
    starts = range(0, n_flows, CHUNK)
    total = None
    for i in range(0, len(starts), FOLD_EVERY):
        tasks = [(pol, params, s, min(CHUNK, n_flows - s), seed) for s in starts[i:i + FOLD_EVERY]]
        for part in parallel_map(_chunk_moments, tasks, n_jobs):  # in chunk order, whatever n_jobs
            total = part if total is None else total.combine(part)
    return total
