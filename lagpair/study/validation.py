"""Validating learned policies with the 81 heuristics on common flows (paper Sec. 3).

Every learned greedy policy is validated on flows 0..V-1 of stream
"validation" together with the 81 heuristics (naive and passive are two of
them): common random numbers, so that the differences learned - heuristic are
paired.  The flows are streamed in chunks; for every policy the engine keeps
the mean of x = (R_lambda, R_E), its centred second moments and its centred
co-moments with each heuristic (:class:`lagpair.control.stats.CrossMoments`), so the
mean and the standard error of <R_tot> = <R_lambda> + beta <R_E> (Eq. totreward)
at any beta, and of any paired difference, come out of one pass without
storing V numbers per policy.  Chunks are combined exactly and may go to
several processes; the numbers do not depend on how.

The 81 heuristics are defined on the paper's 16 states.  When the learned
policies see a richer observation (``ControlParams.observation``), each
heuristic is lifted to its state space (``extensions.observations.lift``: the action of a richer
state is the heuristic's at its paper state), which acts as the 16-state
heuristic on every flow, bit for bit: the heuristics' moments do not depend on
the observation, and the learned and heuristic policies share one flow pass.  An observation of the coming flow
(``conventions.COMING_OBSERVATIONS``, "ahead") has no paper state to lift to: its policies are evaluated
under it and the 81 heuristics under the paper's observation, on the same flows (the same seed, stream and
flow indices, so the same realizations): every difference is paired as before, in two flow passes.
"""
from __future__ import annotations

import numpy as np

from lagpair.conventions import COMING_OBSERVATIONS
from lagpair.extensions import evaluate_taus
from lagpair.model.params import ControlParams, check_params
from lagpair._runtime.parallel import n_processes, parallel_map
from lagpair.control.policies import all_heuristics, check_policies
from lagpair.model.sampling import BLOCK, STREAMS
from lagpair.extensions.observations import lift
from lagpair.control.stats import CoMoments, CrossMoments
from lagpair._runtime.checks import MIN_FLOWS, check_choice, check_count, check_memory, check_seed

__all__ = ["CHUNK", "TASK_FLOWS", "HEURISTICS", "heuristics_for", "ValidationMoments", "validate_policies", "validation_task", "validation_task_taus",
           "validation_ranges", "fold", "moments_arrays", "moments_from_arrays"]

#: The 81 heuristic policies, rows in the order of ``policies.heuristic_codes``.
HEURISTICS = all_heuristics()
HEURISTICS.flags.writeable = False
def heuristics_for(params: ControlParams) -> np.ndarray:
    """The 81 heuristics as tables over the states of ``params.observation`` (81, S): lifted from the paper's
    16 states (``extensions.observations.lift``), the same actions on every flow as :data:`HEURISTICS`."""
    return HEURISTICS if params.observation == "paper" else lift(HEURISTICS, params.observation)


#: Flows per validation chunk (a multiple of sampling.BLOCK; fixed, so sums do not depend on n_jobs).
CHUNK = 8 * BLOCK
#: Chunks per validation task (one task of a study's sweep, :mod:`lagpair._runtime.tasks`): its chunks are folded in
#: order inside the task, and the tasks in order (:func:`fold`), so the numbers do not depend on where tasks run.
#: One chunk: 2 x 49 tasks for the paper's 2 x 100,000 flows, so that a cluster of 100 workers has validation
#: work for every worker (``lagpair bench``'s "cluster_efficiency_100"; with 8 chunks it had 14 tasks).
TASK_CHUNKS = 1
#: Flows per validation task.
TASK_FLOWS = TASK_CHUNKS * CHUNK
#: Tasks evaluated before their moments are folded into the total: bounds the memory of a long validation.
FOLD_EVERY = 64


def validation_bytes(n_policies: int, n_jobs: int = 1) -> int:
    """Bytes a validation of ``n_policies`` holds: per process the rewards of one chunk (policies and the 81
    heuristics, with their centred copies), and the co-moments (P x 81 x 2 x 2) of FOLD_EVERY + 1 chunks."""
    per_chunk = 8 * (n_policies + len(HEURISTICS)) * 2 * CHUNK * 3
    moments = 8 * (n_policies * len(HEURISTICS) * 4 + (n_policies + len(HEURISTICS)) * 6)
    return max(1, n_jobs) * per_chunk + (FOLD_EVERY + 1) * moments


class ValidationMoments(CrossMoments):
    """Means and centred co-moments over V flows of x = (R_lambda, R_E), for P policies and the 81 heuristics.

    ``x``: the policies' :class:`~lagpair.control.stats.CoMoments` (mean (P, 2), M2 (P, 2, 2));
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


def _chunk_moments(policies_list, params_list, first, count, seed, stream) -> list:
    # each tau's policies with its heuristics (lifted) in one table list; under an observation of the coming
    # flow, the heuristics apart, under the paper's observation on the same flows
    pols, pars, where = [], [], []
    for p, q in zip(policies_list, params_list):
        if q.observation in COMING_OBSERVATIONS:
            where.append((len(pols), len(pols) + 1))
            pols += [np.asarray(p), HEURISTICS]
            pars += [q, q.replace(observation="paper")]
        else:
            where.append((len(pols), None))
            pols.append(np.vstack([p, heuristics_for(q)]))
            pars.append(q)
    evs = evaluate_taus(pols, pars, n_flows=count, seed=seed, stream=stream, start=first)
    out = []
    for policies, (i, h) in zip(policies_list, where):
        x = np.stack([evs[i].R_lambda, evs[i].R_E], axis=1)  # (P + 81, 2, V), or (P, 2, V) with h apart
        if h is not None:
            x = np.concatenate([x, np.stack([evs[h].R_lambda, evs[h].R_E], axis=1)])
        P = len(policies)
        out.append(ValidationMoments.from_data(x[:P], x[P:]))
    return out


def validation_task(policies, params: ControlParams, seed: int, stream: str, first: int,
                    count: int) -> ValidationMoments:
    """One task of a validation: flows first..first+count-1 of (seed, stream), chunk by chunk, folded in order."""
    return validation_task_taus([policies], [params], seed, stream, first, count)[0]


def validation_task_taus(policies_list, params_list, seed: int, stream: str, first: int, count: int) -> list:
    """:func:`validation_task` at several decision times on one flow pass (:func:`lagpair.control.evaluation.evaluate_taus`):
    the policies ``policies_list[t]`` (P_t, S_t, possibly none) with the 81 heuristics at ``params_list[t]``;
    one :class:`ValidationMoments` per tau, each the same bits as that tau's task alone."""
    chunks = [_chunk_moments(policies_list, params_list, s, min(CHUNK, first + count - s), seed, stream)
              for s in range(first, first + count, CHUNK)]
    return [fold(chunk[t] for chunk in chunks) for t in range(len(params_list))]


def validation_ranges(n_flows: int) -> list[tuple[int, int]]:
    """(first, count) of the tasks of a validation on ``n_flows`` flows: TASK_CHUNKS chunks each (the last fewer)."""
    return [(s, min(TASK_FLOWS, n_flows - s)) for s in range(0, n_flows, TASK_FLOWS)]


def fold(parts, total: ValidationMoments | None = None) -> ValidationMoments:
    """The moments of the union of the tasks' flows: ``parts`` combined in task order after ``total`` (the one
    fold: a left fold, so folding the tasks in several batches gives the same numbers as in one)."""
    for part in parts:
        total = part if total is None else total.combine(part)
    return total


def moments_arrays(m: ValidationMoments) -> dict:
    """A task result as a dict of arrays (what :class:`lagpair._runtime.tasks.TaskStore` stores)."""
    return {"n": np.array(m.n, dtype=np.int64), "mean": m.x.mean, "M2": m.x.M2, "h_mean": m.y.mean,
            "h_M2": m.y.M2, "C": m.C}


def moments_from_arrays(a: dict) -> ValidationMoments:
    """The inverse of :func:`moments_arrays`."""
    n = int(a["n"])
    return ValidationMoments(CoMoments(n, a["mean"], a["M2"]), CoMoments(n, a["h_mean"], a["h_M2"]), a["C"])


def validate_policies(policies, params: ControlParams | None = None, n_flows: int = 10_000, seed: int = 0,
                      n_jobs: int | None = 1, stream: str = "validation") -> ValidationMoments:
    """Validate ``policies`` (P, S) (S = ``params.n_states``) with the 81 heuristics on flows 0..n_flows-1 of (seed, ``stream``).

    The flows are cut into the tasks of :func:`validation_ranges` and folded in
    task order (:func:`fold`): the same numbers as a study's validation tasks,
    whatever ``n_jobs``.
    """
    params = check_params(params)
    pol = check_policies(policies, n_states=params.n_states)
    n_flows = check_count("validate", n_flows, MIN_FLOWS)
    seed = check_seed("seed", seed)
    check_choice("stream", stream, tuple(STREAMS))
    procs = n_processes(n_jobs, FOLD_EVERY)
    # each policy adds its share of a chunk's rewards and of the co-moments; the 81 heuristics are the fixed part
    check_memory("policies", len(pol), validation_bytes(1, procs) - validation_bytes(0, procs),
                 validation_bytes(0, procs), split="validate the policies in several calls")
    ranges = validation_ranges(n_flows)
    total = None
    for i in range(0, len(ranges), FOLD_EVERY):
        tasks = [(pol, params, seed, stream, first, count) for first, count in ranges[i:i + FOLD_EVERY]]
        total = fold(parallel_map(validation_task, tasks, n_jobs), total)  # in task order, whatever n_jobs
    return total
