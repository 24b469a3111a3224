r"""The learning protocol of paper Sec. 3: many learning runs per beta, an honest selection, the best policy.

For each beta of a grid, K independent learning runs (seeds) of E episodes
(:func:`lagpair.control.learning.learn`; one simulated flow serves every beta of a
run).  Every learned greedy policy is then validated twice with the 81
heuristics (naive and passive are two of them), each time on flows common to
all (common random numbers, :mod:`lagpair.study.validation`): on V **selection** flows
(stream "validation"), which choose the best learned policy of each beta (the
highest <R_tot> = <R_lambda> + beta <R_E>, Eq. totreward) and the best
heuristic, and on V independent **test** flows (stream "test"), on which the
chosen ones are reported.  The best of K runs looks better on the flows that
chose it than it is: :meth:`lagpair.study.result.Study.selection_bias` measures by how much.

A study is defined by one :class:`lagpair.study.config.StudyConfig` (the named
scales ``StudyConfig.book()``, the default, and ``StudyConfig.paper()``:
K = 100, E = 50,000, V = 100,000); :func:`run_study` runs it as tasks
(:mod:`lagpair._runtime.tasks`: serially, on local processes or on a Dask cluster,
resumable from a folder of finished tasks) and returns a :class:`lagpair.study.result.Study`,
which keeps its configuration and provenance and saves them with the compact results::

    python -m lagpair study --scale paper --out results/morl_tau0.3.npz

The numbers do not depend on where the tasks ran.  The paper's claims checked
on a study are in :mod:`lagpair.analyses.claims`; the file the book loads at paper
scale comes from ``python -m lagpair reproduce --scale paper``.
"""
from __future__ import annotations

import hashlib
import re
import time
from dataclasses import dataclass

import numpy as np

from lagpair import __version__
from lagpair.study.config import StudyConfig
from lagpair.control.learning import episode_bytes, run_fixed_bytes
from lagpair.extensions import learn_taus
from lagpair.control.stats import CoMoments
from lagpair.model.actions import N_ACTIONS
from lagpair._runtime.fileio import BadFile, check_values
from lagpair._runtime.parallel import n_processes, parallel_map
from lagpair.study.validation import HEURISTICS, ValidationMoments, fold, validation_bytes, validation_ranges, \
    validation_task, validation_task_taus
from lagpair.study.result import FLOWS, Study, Validated
from lagpair._runtime.tasks import TaskFile, connect, open_store, run_tasks
from lagpair._runtime.checks import check_beta, check_memory, fail

__all__ = ["run_study", "run_studies", "morl_study", "learn_study", "learning_task", "run_digest", "verify_slice",
           "provenance", "LearnedRun", "LearningTaskResult", "ValidationTaskResult"]

def _bin_curve(x, width):
    n = x.shape[-1] // width
    xb = x[..., : n * width].reshape(x.shape[:-1] + (n, width))
    return xb.mean(-1), xb.std(-1)


@dataclass(frozen=True)
class LearnedRun:
    """One learning run at one tau, for every beta of the study (B betas, S states of the observation model).

    policies (B, S) int64: the greedy policies of the final Q tables; Q (B, S, 15) float64 and visits (B, S, 15)
    int64: the tables; curves (B, bins, 4) float32: per bin of the study's ``curve_bin`` episodes the mean
    R_tot, R_lambda, R_E and the std of single-episode R_tot.
    """

    policies: np.ndarray
    Q: np.ndarray
    visits: np.ndarray
    curves: np.ndarray

    #: The arrays of a run, in the order of :func:`run_digest`, with their dtypes.
    ARRAYS = {"policies": np.dtype(np.int64), "Q": np.dtype(np.float64), "visits": np.dtype(np.int64),
              "curves": np.dtype(np.float32)}

    def digest(self) -> np.ndarray:
        """SHA-256 (32 bytes) of the run's arrays (:func:`run_digest`)."""
        return run_digest(self)

    def training_tail(self) -> np.ndarray:
        """Mean training R_tot over the last 10% of the curve bins, per beta (B,)."""
        return self.curves[:, -max(1, self.curves.shape[1] // 10):, 0].astype(float).mean(axis=1)


@dataclass(frozen=True)
class LearningTaskResult:
    """Task ``learn-<k>`` of a study: learning run k at every tau of one flow pass, one :class:`LearnedRun` per
    tau; its task file holds each array of the runs stacked on a leading tau axis (T, ...)."""

    runs: tuple

    def to_arrays(self) -> dict:
        """The task file's arrays: {name: (T, ...) stacked over the taus} for every name of LearnedRun.ARRAYS."""
        return {name: np.stack([getattr(r, name) for r in self.runs]) for name in LearnedRun.ARRAYS}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "LearningTaskResult":
        """The inverse of :meth:`to_arrays`, checked: each array of its dtype, of shapes (T, B, S), (T, B, S, 15),
        (T, B, S, 15), (T, B, bins, 4) that agree, actions in 0..14, finite Q and curves, visits >= 0
        (:class:`~lagpair._runtime.fileio.BadFile` naming the array otherwise)."""
        if set(arrays) != set(LearnedRun.ARRAYS):
            raise BadFile(f"has the arrays {sorted(arrays)}, expected {sorted(LearnedRun.ARRAYS)}")
        for name, dtype in LearnedRun.ARRAYS.items():
            if arrays[name].dtype != dtype:
                raise BadFile(f"array {name!r} must have dtype {dtype}, got {arrays[name].dtype}")
        pol, Q, visits, curves = (arrays[name] for name in LearnedRun.ARRAYS)
        if pol.ndim != 3 or Q.shape != pol.shape + (N_ACTIONS,) or visits.shape != Q.shape \
                or curves.ndim != 4 or curves.shape[:2] != pol.shape[:2] or curves.shape[3] != 4:
            raise BadFile(f"arrays of shapes policies {pol.shape}, Q {Q.shape}, visits {visits.shape}, curves "
                          f"{curves.shape} do not agree (T, B, S), (T, B, S, {N_ACTIONS}), (T, B, bins, 4)")
        if pol.size and (pol.min() < 0 or pol.max() >= N_ACTIONS):
            raise BadFile(f"array 'policies' holds actions outside 0..{N_ACTIONS - 1}")
        if visits.size and visits.min() < 0:
            raise BadFile("array 'visits' holds negative counts")
        check_values({"Q": Q, "curves": curves})
        return cls(tuple(LearnedRun(pol[t], Q[t], visits[t], curves[t]) for t in range(pol.shape[0])))

    @staticmethod
    def file(T: int, B: int, S: int, bins: int) -> TaskFile:
        """The :class:`~lagpair._runtime.tasks.TaskFile` of a learning task of T taus, B betas, S states and
        ``bins`` curve bins: every shape exact, so that nothing else is decompressed."""
        shapes = {"policies": (T, B, S), "Q": (T, B, S, N_ACTIONS), "visits": (T, B, S, N_ACTIONS),
                  "curves": (T, B, bins, 4)}
        return TaskFile({name: (shape, LearnedRun.ARRAYS[name].kind) for name, shape in shapes.items()},
                        LearningTaskResult.from_arrays)


@dataclass(frozen=True)
class ValidationTaskResult:
    """A validation task of a study: for every tau of one flow pass the :class:`ValidationMoments` of its
    distinct learned policies (possibly none) with the 81 heuristics, on the task's flows.

    Its task file: ``n`` the number of flows, ``sizes`` (T,) the policies of each tau, the policies' ``mean``
    (P, 2), ``M2`` (P, 2, 2) and cross co-moments ``C`` (P, 81, 2, 2) of all taus one after the other
    (P = sizes.sum()), and the heuristics' ``h_mean`` (T, 81, 2), ``h_M2`` (T, 81, 2, 2).
    """

    moments: tuple

    def to_arrays(self) -> dict:
        m = self.moments
        return {"n": np.array(m[0].n, dtype=np.int64), "sizes": np.array([len(x.x.mean) for x in m], dtype=np.int64),
                "mean": np.concatenate([x.x.mean for x in m]), "M2": np.concatenate([x.x.M2 for x in m]),
                "C": np.concatenate([x.C for x in m]), "h_mean": np.stack([x.y.mean for x in m]),
                "h_M2": np.stack([x.y.M2 for x in m])}

    @classmethod
    def from_arrays(cls, arrays: dict, count: int | None = None) -> "ValidationTaskResult":
        """The inverse of :meth:`to_arrays`, checked: shapes that agree with ``sizes``, n >= 1 (``count`` if
        given), finite moments with non-negative sums of squares (BadFile naming the array otherwise)."""
        names = ("n", "sizes", "mean", "M2", "C", "h_mean", "h_M2")
        if set(arrays) != set(names):
            raise BadFile(f"has the arrays {sorted(arrays)}, expected {sorted(names)}")
        n, sizes, mean, M2, C, h_mean, h_M2 = (arrays[k] for k in names)
        H = len(HEURISTICS)
        if n.shape != () or n.dtype.kind not in "iu" or int(n) < 1 or (count is not None and int(n) != count):
            raise BadFile(f"array 'n' must be the number of flows of the task{'' if count is None else f', {count}'}"
                          f", got {n!r}")
        T = sizes.shape[0] if sizes.ndim == 1 else -1
        if sizes.dtype.kind not in "iu" or T < 1 or (sizes < 0).any():
            raise BadFile(f"array 'sizes' must hold the number of policies of each tau, got {sizes!r:.80}")
        P = int(sizes.sum())
        shapes = {"mean": (P, 2), "M2": (P, 2, 2), "C": (P, H, 2, 2), "h_mean": (T, H, 2), "h_M2": (T, H, 2, 2)}
        for name, shape in shapes.items():
            if arrays[name].shape != shape or arrays[name].dtype != np.float64:
                raise BadFile(f"array {name!r} must have shape {shape} and dtype float64 (sizes {sizes.tolist()}), "
                              f"got shape {arrays[name].shape}, dtype {arrays[name].dtype}")
        check_values({k: arrays[k] for k in shapes}, sums_of_squares=("M2", "h_M2"))
        ends = np.cumsum(sizes)
        return cls(tuple(ValidationMoments(CoMoments(int(n), mean[e - s:e], M2[e - s:e]),
                                           CoMoments(int(n), h_mean[t], h_M2[t]), C[e - s:e])
                         for t, (s, e) in enumerate(zip(sizes.tolist(), ends.tolist()))))

    @staticmethod
    def file(T: int, count: int, max_policies: int) -> TaskFile:
        """The TaskFile of a validation task of T taus on ``count`` flows, of at most ``max_policies`` policies
        in all (its arrays' bytes bounded by theirs)."""
        H = len(HEURISTICS)
        schema = {"n": ((), "iu"), "sizes": ((T,), "iu"), "mean": ((None, 2), "f"), "M2": ((None, 2, 2), "f"),
                  "C": ((None, H, 2, 2), "f"), "h_mean": ((T, H, 2), "f"), "h_M2": ((T, H, 2, 2), "f")}
        most = 8 * (2 + T + max_policies * (2 + 4 + 4 * H) + T * H * 6)
        return TaskFile(schema, lambda arrays: ValidationTaskResult.from_arrays(arrays, count), max_bytes=most)


def learning_task(config: StudyConfig, params_list, run: int, curve_bin: int) -> LearningTaskResult:
    """Task ``learn-<run>`` of a study: learning run ``run`` for every beta and every tau of ``params_list``, on
    one flow pass (:func:`lagpair.control.learning.learn_taus`).

    Returns one :class:`LearnedRun` per tau: greedy ``policies`` (B, S), ``Q`` and ``visits`` (B, S, 15)
    (S the states of the observation model), and ``curves`` (B, bins, 4): per bin of ``curve_bin`` episodes
    the mean R_tot, R_lambda, R_E and the std of single-episode R_tot.  Run t is the same bits as the task of
    ``params_list[t]`` alone.
    """
    results = learn_taus(np.asarray(config.betas), list(params_list), episodes=config.episodes, seed=config.seed,
                         run=run, q0=config.q0, schedule_exponent=config.schedule_exponent, coding=config.coding)
    runs = []
    for lr in results:
        mean_l, _ = _bin_curve(lr.R_lambda, curve_bin)
        mean_e, _ = _bin_curve(lr.R_E, curve_bin)
        mean_t, std_t = _bin_curve(lr.R_tot, curve_bin)
        curves = np.stack([mean_t, mean_l, mean_e, std_t], axis=-1).astype(np.float32)  # (B, bins, 4)
        runs.append(LearnedRun(lr.policies, lr.Q, lr.visits, curves))
    return LearningTaskResult(tuple(runs))


def run_digest(run: LearnedRun) -> np.ndarray:
    """SHA-256 (32 bytes) of a learning run's arrays (policies, Q, visits, curves, in that order)."""
    h = hashlib.sha256()
    for name in LearnedRun.ARRAYS:
        arr = np.ascontiguousarray(getattr(run, name))
        h.update(f"{name}{arr.dtype.str}{arr.shape}".encode())
        h.update(arr.tobytes())
    return np.frombuffer(h.digest(), dtype=np.uint8).copy()


def check_study_memory(config: StudyConfig) -> None:
    """Refuse at once a study whose arrays would not fit in memory (:func:`lagpair._runtime.checks.check_memory`).

    Each process holds one learning run at a time (R_lambda, R_E per episode and beta, the schedule tables);
    the study keeps per run and beta its Q and visit tables and its curve bins until the end, its validated
    figures, and the validation holds the co-moments of every policy with the 81 heuristics.
    """
    params = config.params()
    B, J, S = len(config.betas), params.n_decisions, params.n_states
    procs = n_processes(config.jobs, config.seeds)
    check_memory("episodes", config.episodes, procs * episode_bytes(B, J), procs * run_fixed_bytes(B, J, S),
                 split="fewer episodes per run, or fewer jobs (each process holds one run)")
    bins = config.episodes // config.bin_width
    # the validation's share of a run: its B policies, with the estimate validate_policies itself checks
    per_run = B * (8 * 2 * S * 15 + 4 * 4 * bins + 8 * S + 8 * 8 * len(HEURISTICS)) \
        + validation_bytes(B, procs) - validation_bytes(0, procs)
    check_memory("seeds", config.seeds, per_run, validation_bytes(0, procs),
                 split="fewer runs per study (studies of other seeds are independent runs)")


def check_pass_memory(configs) -> None:
    """Refuse at once studies whose learning pass would not fit in memory: each process holds one learning run
    of every tau of a pass at a time (:func:`lagpair.control.learning.episode_bytes` summed over the taus)."""
    B = len(configs[0].betas)
    procs = n_processes(configs[0].jobs, configs[0].seeds)
    ps = [c.params() for c in configs]
    check_memory("episodes", configs[0].episodes, procs * sum(episode_bytes(B, p.n_decisions) for p in ps),
                 procs * sum(run_fixed_bytes(B, p.n_decisions, p.n_states) for p in ps),
                 split="fewer episodes per run, fewer taus per command, or fewer jobs (each process holds one run)")


def provenance(command: str | None = None) -> dict:
    """Where and how a results file was made: the command, the package version, the git commit (if the package
    runs from a checkout; "+local changes" when tracked files differ from it), the machine (platform, cores,
    memory) and the date (UTC).  Taken when a computation starts."""
    import datetime
    import os
    import platform

    from lagpair._runtime.codeid import git_state

    commit, dirty = git_state()
    if commit is not None and dirty:
        commit += "+local changes"
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        memory = None
    return {"command": command, "lagpair": __version__, "commit": commit,
            "machine": {"platform": platform.platform(), "python": platform.python_version(),
                        "cores": os.cpu_count(), "memory_GiB": None if memory is None else round(memory / 2**30, 1)},
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def _check_configs(configs) -> list:
    """A non-empty list of StudyConfig that differ in tau alone, each tau once."""
    configs = list(configs)
    if not configs or not all(isinstance(c, StudyConfig) for c in configs):
        raise ValueError("config must be a StudyConfig (or a non-empty list of them that differ in tau alone)")
    base = configs[0]
    for c in configs[1:]:
        if c.replace(tau=base.tau) != base:
            raise ValueError(f"configs must differ in tau alone (tau = {c.tau:g} differs from tau = {base.tau:g} "
                             "in other fields)")
    taus = [c.tau for c in configs]
    if len(set(taus)) != len(taus):
        raise ValueError(f"configs must have distinct taus, got {taus}")
    return configs


def study_record(configs) -> dict:
    """What the numbers of the studies of ``configs`` depend on (the task store's record): the configuration,
    its tau replaced by the list of taus when there are several."""
    record = configs[0].to_dict()
    if len(configs) > 1:
        record["tau"] = [c.tau for c in configs]
    return record


def study_tasks(configs, curve_bin: int) -> dict:
    """The learning tasks of the studies of ``configs``: ``learn-<k>`` (one pass, every tau) or, when the taus
    need several passes, ``learn-<k>-p<i>``; each maps to (its task function's arguments, the taus' indices)."""
    params = [c.params() for c in configs]
    groups = _passes_of([c.params() for c in configs])
    tasks = {}
    for k in range(configs[0].seeds):
        for i, group in enumerate(groups):
            key = f"learn-{k:04d}" if len(groups) == 1 else f"learn-{k:04d}-p{i}"
            tasks[key] = ((configs[0], [params[t] for t in group], k, curve_bin), group)
    return tasks


def run_study(config: StudyConfig | None = None, cache=None, scheduler=None, progress: bool = False,
              command: str | None = None, record: dict | None = None) -> Study:
    """Sec. 3's protocol at one tau, as tasks: ``config.seeds`` learning runs of ``config.episodes`` episodes for
    every beta, then the validation of every learned policy with the 81 heuristics on ``config.validate``
    selection flows, which choose the best run of each beta, and on as many independent test flows, which
    report it.  :func:`run_studies` with one configuration (the arguments are those of :func:`run_studies`).

    Parameters
    ----------
    config : StudyConfig, optional
        The study (default: ``StudyConfig()``, the book's scale).
    cache : path-like or TaskStore, optional
        A folder where every finished task is kept, so that a stopped study started again recomputes only
        what is missing (a cache of other code or another configuration is refused).
    scheduler : str or distributed.Client, optional
        A Dask scheduler (``"tcp://host:8786"``) to run the tasks on, instead of ``config.jobs`` local
        processes; the numbers are the same.
    progress : bool, default False
        One progress bar over the tasks.
    command : str, optional
        The command recorded in the study's provenance.
    record : dict, optional
        The provenance itself (default: taken now).

    Returns
    -------
    Study
        The study's result, held as moments (:class:`~lagpair.study.result.Study`).

    Raises
    ------
    ValueError
        If the configuration, the cache or the scheduler is refused, or the study would not fit in memory.

    Examples
    --------
    >>> import lagpair as lp
    >>> config = lp.StudyConfig(tau=0.3, betas=(0.0, 0.5), episodes=200, seeds=2, validate=256, jobs=1)
    >>> study = lp.run_study(config)
    >>> study.policies.shape  # (runs, betas, states)
    (2, 2, 16)
    >>> sorted(study.best(0))[:3]
    ['R_E', 'R_E_stderr', 'R_lambda']
    """
    config = StudyConfig() if config is None else config
    return run_studies([config], cache=cache, scheduler=scheduler, progress=progress, command=command,
                       record=record)[config.tau]


def run_studies(configs, cache=None, scheduler=None, progress: bool = False, command: str | None = None,
                record: dict | None = None, heuristic_taus=()) -> dict:
    """Sec. 3's protocol at every tau of ``configs`` (StudyConfigs that differ in tau alone), as one set of tasks.

    All betas and all taus of run k learn on the same flows (stream "learning" of
    ``learning.run_seed(config.seed, k)``), integrated once per run (:func:`learning_task`).  Then every tau's
    distinct learned policies are validated with the 81 heuristics on flows 0..validate-1 of (seed,
    "validation") and of (seed, "test"), all taus on one flow pass per task
    (:func:`lagpair.study.validation.validation_task_taus`); ``heuristic_taus`` (taus without a study) join that pass
    with the heuristics alone.  The tasks (:mod:`lagpair._runtime.tasks`: ``learn-<k>``, then
    ``<flows>-<digest>-<first>+<count>`` over every tau's distinct policies and a range of flows) run on ``config.jobs`` local processes or,
    with ``scheduler`` (an address or a ``distributed.Client``), on a Dask cluster; with ``cache`` (a folder,
    or an opened :class:`~lagpair._runtime.tasks.TaskStore`) each finished task is stored there as it completes and a
    computation started again with the same folder recomputes only the missing ones.  The task results are
    :class:`LearningTaskResult` and :class:`ValidationTaskResult` (a task file is their ``to_arrays()``, read
    back checked by their ``from_arrays``); each comes back with the code digest of the process that computed
    it, and one of other code is refused, naming its worker, before it is stored.  The numbers do not
    depend on any of this.  ``progress``: one tqdm bar over all the tasks; ``command``: recorded in the
    provenance, which is taken now (or is ``record``).  Returns {tau: Study} and, under "heuristics",
    {tau: {flows: CoMoments}} of the heuristic taus.
    """
    configs = _check_configs(configs)
    base = configs[0]
    heuristic_taus = [float(t) for t in heuristic_taus if float(t) not in {c.tau for c in configs}]
    params = [c.params() for c in configs] + [base.replace(tau=t).params() for t in heuristic_taus]
    curve_bin = base.bin_width
    for c in configs:
        check_study_memory(c)
    check_pass_memory(configs)
    learning = study_tasks(configs, curve_bin)
    ranges = validation_ranges(base.validate)
    passes = _passes_of(params)
    # the scheduler first: a refused one leaves no cache folder behind
    client = connect(scheduler) if isinstance(scheduler, str) else scheduler  # unreachable: refused now
    try:
        store = open_store(cache, {**study_record(configs),
                                   **({"heuristic_taus": heuristic_taus} if heuristic_taus else {})},
                           _task_files(configs, params, learning, passes, ranges, curve_bin))
    except ValueError:
        if client is not None and client is not scheduler:
            client.close()
        raise
    record = dict(provenance(command) if record is None else record)  # at the start: what runs is what was loaded
    where = None if client is None else str(client.scheduler.address)
    jobs = base.jobs
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(learning) + len(passes) * len(FLOWS) * len(ranges), desc="tasks", unit="task")
    try:
        t0 = time.perf_counter()
        run_tasks(_any_task, {key: ("learn", args) for key, (args, _) in learning.items()}, store, jobs, client, bar)
        t1 = time.perf_counter()
        runs = {t: [] for t in range(len(configs))}
        for key in sorted(learning):
            task, group = store[key], learning[key][1]
            for i, t in enumerate(group):
                runs[t].append(task.runs[i])
        distinct = []
        for t in range(len(params)):
            if t < len(configs):
                distinct.append(_distinct(runs[t]))
            else:
                distinct.append((None, np.zeros((0, params[t].n_states), dtype=np.int64), None))
        validations = {}
        for g, group in enumerate(passes):
            uniques = [distinct[t][1] for t in group]
            digest = hashlib.sha256()
            for t, u in zip(group, uniques):
                digest.update(f"{params[t].tau!r}".encode() + np.ascontiguousarray(u, dtype=np.int64).tobytes())
            tag = digest.hexdigest()[:8] + ("" if len(passes) == 1 else f"-p{g}")
            for flows, stream in FLOWS.items():
                for first, count in ranges:
                    # the key names the flows it covers: a task of another chunking is never taken for this one
                    validations[f"{flows}-{tag}-{first:07d}+{count}"] = (g, flows, (uniques, [params[t] for t in group],
                                                                                base.seed, stream, first, count))
        run_tasks(_any_task, {key: ("validate", args) for key, (_, _, args) in validations.items()}, store, jobs,
                  client, bar)
        t2 = time.perf_counter()
    finally:
        if bar is not None:
            bar.close()
        if client is not None and client is not scheduler:
            client.close()
    moments = {t: {flows: [] for flows in FLOWS} for t in range(len(params))}
    for key in sorted(validations):
        g, flows, args = validations[key]
        task = store[key]
        sizes = [len(m.x.mean) for m in task.moments]
        if sizes != [len(u) for u in args[0]]:  # the key's digest names these policies: never, short of a forgery
            fail("cache", f"holds {key}.npz with the moments of {sizes} policies where the study validates "
                          f"{[len(u) for u in args[0]]}; delete that file and run again to recompute that task",
                 str(getattr(store, "folder", "")))
        for i, t in enumerate(passes[g]):
            moments[t][flows].append(task.moments[i])
    out = {}
    for t, c in enumerate(configs):
        policies, unique, inverse = distinct[t]
        out[c.tau] = _assemble(c, curve_bin, runs[t], policies, unique, inverse, moments[t],
                               {"learning_s": t1 - t0, "validation_s": t2 - t1, "total_s": t2 - t0,
                                "n_jobs": n_processes(jobs, c.seeds), "distinct_policies": int(unique.shape[0]),
                                "scheduler": where, "taus_in_pass": len(params)}, record)
    out["heuristics"] = {tau: {flows: fold(moments[len(configs) + h][flows]).y for flows in FLOWS}
                         for h, tau in enumerate(heuristic_taus)}
    return out


def _passes_of(params) -> list:
    """The indices of ``params`` grouped into flow passes: equal episode lengths (every one under "truncate")."""
    groups: dict = {}
    for t, p in enumerate(params):
        groups.setdefault(p.n_steps, []).append(t)
    return list(groups.values())


_VALIDATION_KEY = re.compile(r"(?:selection|test)-[0-9a-f]{8}(?:-p(?P<g>[0-9]+))?-(?P<first>[0-9]{7,})\+"
                             r"(?P<count>[0-9]+)")


def _task_files(configs, params, learning, passes, ranges, curve_bin):
    """The :class:`~lagpair._runtime.tasks.TaskFile` of each task key of the studies of ``configs`` (None for a
    key that is no task of theirs): exact shapes for the learning tasks; for a validation task its taus and
    flows exact, its policies at most every run and beta of each tau."""
    base = configs[0]
    K, B, S, bins = base.seeds, len(base.betas), params[0].n_states, base.episodes // curve_bin
    learn = {key: LearningTaskResult.file(len(group), B, S, bins) for key, (_, group) in learning.items()}
    known = set(ranges)

    def files(key: str):
        if key in learn:
            return learn[key]
        m = _VALIDATION_KEY.fullmatch(key)
        if m is None or (int(m["first"]), int(m["count"])) not in known or (m["g"] is None) != (len(passes) == 1):
            return None
        g = int(m["g"] or 0)
        if g >= len(passes):
            return None
        return ValidationTaskResult.file(len(passes[g]), int(m["count"]), K * B * len(passes[g]))

    return files


def _distinct(runs):
    """(policies (K, B, S), the distinct policies (P, S), ``inverse``: the row of each run and beta, K * B) of a
    tau's learning runs."""
    policies = np.stack([r.policies for r in runs])
    K, B = policies.shape[:2]
    unique, inverse = np.unique(policies.reshape(K * B, -1), axis=0, return_inverse=True)
    return policies, unique, inverse.ravel()


def _validation_task(policies_list, params_list, seed, stream, first, count) -> ValidationTaskResult:
    """A validation task of :func:`run_studies`: the moments of every tau of a pass."""
    return ValidationTaskResult(tuple(validation_task_taus(policies_list, params_list, seed, stream, first, count)))


def _any_task(kind: str, args):
    """The one task function of :func:`run_studies`: a learning task or a validation task."""
    if kind == "learn":
        return learning_task(*args)
    if kind == "validate":
        return _validation_task(*args)
    raise ValueError(f"kind must be 'learn' or 'validate', got {kind!r}")


def _assemble(config, curve_bin, runs, policies, unique, inverse, moments, timings, record) -> Study:
    """The :class:`Study` of one tau from its learning runs and the moments of its two validations."""
    K, B = policies.shape[:2]
    betas = np.asarray(config.betas, dtype=float)
    sel_R_tot = np.empty((K, B))
    selection = fold(moments["selection"])
    for b, beta in enumerate(betas):
        sel_R_tot[:, b] = selection.R_tot(beta)[0][inverse[np.arange(b, K * B, B)]]
    best_run = np.argmax(sel_R_tot, axis=0).astype(np.int64)
    first = moments["selection"][0]
    return Study(
        config=config, curve_bin=curve_bin, policies=policies, run_digest=np.stack([run_digest(r) for r in runs]),
        best_run=best_run, best_Q=np.stack([runs[best_run[b]].Q[b] for b in range(B)]),
        curves=np.stack([runs[best_run[b]].curves[b] for b in range(B)]),
        training_tail=np.stack([r.training_tail() for r in runs]),
        selection=Validated.from_moments("selection", selection, inverse, betas, K, best_run),
        test=Validated.from_moments("test", fold(moments["test"]), inverse, betas, K, best_run),
        first_task_mean=first.x.mean[inverse].reshape(K, B, 2), first_task_heuristic_mean=first.y.mean,
        timings=timings, provenance=record)


def verify_slice(study: Study, runs=(0, 1), betas=(0, -1)) -> dict:
    """Recompute a slice of ``study`` and compare it: learning runs ``runs`` (their full results, by
    :func:`run_digest`, and their policies) and, for their policies at beta indices ``betas``, the means on
    the flows of the first selection task.  Returns {"runs": [bool] (digest and policies equal),
    "policies": [bool] (policies equal), "first_task": [bool], "heuristics": bool (means equal bit for bit),
    "heuristics_diff" (the 81 heuristics' means) and "max_diff" (all means): the largest absolute differences}.

    Bit for bit holds on the CPU model that made the file.  On another CPU model the flows differ in the last
    bits (glibc and NumPy pick the sin, cos and exp implementations by the CPU's instruction set; measured:
    2.5e-10 in a heuristic's mean between two machines here), and a learning run, whose greedy choices amplify
    any difference, may then end in another table: across machines only the heuristics' means (fixed tables,
    no learning) are comparable, to round-off."""
    config, params = study.config, study.params
    out = {"runs": [], "policies": [], "first_task": []}
    first, count = validation_ranges(config.validate)[0]
    pols = []
    for k in runs:
        run = learning_task(config, [params], int(k), study.curve_bin).runs[0]
        same = bool(np.array_equal(run.policies, study.policies[k]))
        out["policies"].append(same)
        out["runs"].append(bool(np.array_equal(run.digest(), study.run_digest[k]) and same))
        pols += [run.policies[b] for b in betas]
    mom = validation_task(np.array(pols), params, config.seed, FLOWS["selection"], first, count)
    i, diff = 0, 0.0
    for k in runs:
        for b in betas:
            out["first_task"].append(bool(np.array_equal(mom.x.mean[i], study.first_task_mean[k, b])))
            diff = max(diff, float(np.max(np.abs(mom.x.mean[i] - study.first_task_mean[k, b]))))
            i += 1
    out["heuristics"] = bool(np.array_equal(mom.y.mean, study.first_task_heuristic_mean))
    out["heuristics_diff"] = float(np.max(np.abs(mom.y.mean - study.first_task_heuristic_mean)))
    out["max_diff"] = max(diff, out["heuristics_diff"])
    return out


def morl_study(**fields) -> Study:
    """:func:`run_study` with the configuration given as keywords: ``morl_study(tau=0.3, seeds=4)`` is
    ``run_study(StudyConfig(tau=0.3, seeds=4))`` (fields and defaults: :class:`~lagpair.study.config.StudyConfig`)."""
    return run_study(StudyConfig(**fields))


def learn_study(config: StudyConfig | None = None, *, beta: float | None = None, **changes) -> Study:
    """The ``learn`` command: Sec. 3's protocol at one beta, computed directly (no task store, nothing to resume).

    The study is ``config`` (default: ``StudyConfig()``) with the fields ``changes`` replaced and, if given,
    ``betas = (beta,)``; it must hold one beta.  Its ``config.seeds`` learning runs
    (:func:`learning_task`) and the validation of their distinct policies with the 81 heuristics on the
    selection and on the test flows (:func:`lagpair.study.validation.validation_task` over
    :func:`~lagpair.study.validation.validation_ranges`, folded in order) run on ``config.jobs`` processes:
    the same numbers as :func:`run_study` of that configuration, bit for bit.  Returns the :class:`Study`
    (its ``timings``: "learning_s", "validation_s", "total_s"; no provenance).
    """
    config = StudyConfig() if config is None else config
    if not isinstance(config, StudyConfig):
        raise ValueError(f"config must be a StudyConfig, got {type(config).__name__}")
    if beta is not None:
        changes["betas"] = (check_beta("beta", beta),)
    config = config.replace(**changes) if changes else config
    if len(config.betas) != 1:
        raise ValueError(f"betas must hold exactly one beta for learn_study, got {list(config.betas)}")
    check_study_memory(config)
    params, curve_bin = config.params(), config.bin_width
    t0 = time.perf_counter()
    runs = [task.runs[0] for task in parallel_map(learning_task, [(config, [params], k, curve_bin)
                                                                  for k in range(config.seeds)], config.jobs)]
    t1 = time.perf_counter()
    policies, unique, inverse = _distinct(runs)
    moments = {flows: parallel_map(validation_task, [(unique, params, config.seed, stream, first, count)
                                                     for first, count in validation_ranges(config.validate)],
                                   config.jobs)
               for flows, stream in FLOWS.items()}
    t2 = time.perf_counter()
    return _assemble(config, curve_bin, runs, policies, unique, inverse, moments,
                     {"learning_s": t1 - t0, "validation_s": t2 - t1, "total_s": t2 - t0,
                      "n_jobs": n_processes(config.jobs, config.seeds), "distinct_policies": int(unique.shape[0])},
                     {})
