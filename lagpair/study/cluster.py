"""How a task graph spreads over a cluster: a list-scheduling simulation, the reproduction's graph, Dask's overhead.

:func:`simulate` runs a task graph on W identical workers as the Dask
scheduler would: a task becomes ready when all its dependencies have finished;
whenever a worker is free, the ready task submitted first starts on the free
worker of lowest index; each task occupies its worker for its duration plus
the per-task scheduler overhead.  It is deterministic (ties go to the lower
index) and returns a :class:`Schedule`: the makespan, the critical path (the
longest chain of dependencies, overhead included: no number of workers beats
it), the ideal time (the work, overhead excluded, divided by W) and the
efficiency ideal / makespan.  Two bounds hold for every graph (Graham 1969,
list scheduling): ``max(critical path, ideal) <= makespan`` and, for zero
overhead, ``makespan <= ideal + critical path``.

:func:`reproduction_graph` is the graph of ``python -m lagpair reproduce``: n_learn
independent learning tasks ``learn-k`` (every tau and beta of run k on one
flow pass), then n_validate validation tasks (a fixed chunk of selection or
test flows each, every tau's distinct learned policies and the 81
heuristics), each waiting for *all* learning tasks, since the distinct
policies are known only then.

:func:`measure_task_overhead` measures the per-task cost of the Dask scheduler
on a two-worker ``distributed.LocalCluster``, the ``overhead_s`` of the
simulation.  The Dask scheduler is one process, so its overhead is partly a
serial cost that the simulation, which charges it to each task's worker,
spreads over the workers: for tasks of seconds and an overhead of a few
milliseconds the difference is below a second per thousand tasks
(:attr:`Schedule.scheduler_serial_s` gives that bound).  Only that measurement
needs Dask (the cluster extra, ``pip install 'lagpair[cluster]'``), imported
inside it; :func:`dask_available` says whether it can run.

:func:`dask_matches_serial` runs one study serially and on such a cluster and says whether the two hold
the same arrays bit for bit (appendix A2), as every task's random numbers come from its key.
"""
from __future__ import annotations

import heapq
import time
from typing import NamedTuple, Sequence

from lagpair._runtime.checks import check_count, check_int, check_nonnegative, fail
from lagpair._runtime.tasks import CLUSTER_EXTRA

__all__ = ["Schedule", "simulate", "reproduction_graph", "project", "validation_chunks",
           "dask_available", "measure_task_overhead", "dask_matches_serial"]

#: Worker counts of the projection shown by ``lagpair bench`` and appendix A2.
WORKERS = (10, 100, 1000)


class Schedule(NamedTuple):
    """The simulated run of a task graph on ``workers`` workers (times in seconds).

    makespan_s: wall time from the first start to the last finish;
    critical_path_s: the longest dependency chain of (duration + overhead);
    ideal_s: the work (sum of durations, overhead excluded) / workers;
    efficiency: ideal_s / makespan_s (1 = every worker busy with work all the time);
    busy_s: per worker, the time it spent on tasks (durations + overheads);
    start_s, worker: per task, when it started and on which worker (0-based);
    scheduler_serial_s: tasks x overhead, the time a single scheduler spends if its overhead is serial.
    """

    makespan_s: float
    critical_path_s: float
    ideal_s: float
    efficiency: float
    workers: int
    overhead_s: float
    busy_s: tuple
    start_s: tuple
    worker: tuple
    scheduler_serial_s: float

    def summary(self) -> dict:
        """The JSON-ready figures (no per-task or per-worker lists)."""
        return {"workers": self.workers, "makespan_s": self.makespan_s, "critical_path_s": self.critical_path_s,
                "ideal_s": self.ideal_s, "efficiency": self.efficiency,
                "scheduler_serial_s": self.scheduler_serial_s}


def _check_graph(durations, deps) -> tuple[list[float], list[tuple[int, ...]]]:
    """Durations as floats >= 0 and deps as tuples of distinct earlier indices; one ValueError otherwise."""
    if isinstance(durations, (str, bytes)) or not hasattr(durations, "__len__"):
        fail("durations", "must be a sequence of seconds", durations)
    d = [check_nonnegative("durations", x) for x in durations]
    if isinstance(deps, (str, bytes)) or not hasattr(deps, "__len__") or len(deps) != len(d):
        fail("deps", f"must be one sequence of task indices per task ({len(d)} tasks)", deps)
    graph = []
    for i, before in enumerate(deps):
        if isinstance(before, (str, bytes)) or not hasattr(before, "__iter__"):
            fail("deps", f"must list task indices for each task (task {i})", before)
        idx = set()
        for j in before:
            j = check_int("deps", j, minimum=0)
            if j >= i:
                fail("deps", f"must name earlier tasks only, as submitted futures do (task {i} names {j})", j)
            idx.add(j)
        graph.append(tuple(sorted(idx)))
    return d, graph


def simulate(durations: Sequence[float], deps: Sequence[Sequence[int]], workers: int,
             overhead_s: float = 0.0) -> Schedule:
    """List-schedule the task graph on ``workers`` identical workers (module docstring); returns a Schedule.

    ``durations[i]``: seconds of work of task i (>= 0); ``deps[i]``: the indices of
    the tasks that task i waits for, all < i (tasks are listed in submission
    order, as futures can only depend on futures already submitted);
    ``overhead_s``: the scheduler's cost added to every task (>= 0).
    """
    d, graph = _check_graph(durations, deps)
    W = check_int("workers", workers)
    o = check_nonnegative("overhead_s", overhead_s)
    n = len(d)
    children: list[list[int]] = [[] for _ in range(n)]
    waiting = [len(before) for before in graph]
    for i, before in enumerate(graph):
        for j in before:
            children[j].append(i)
    ready = [i for i in range(n) if waiting[i] == 0]   # a heap ordered by submission
    free = list(range(W))                               # a heap ordered by worker index
    running: list[tuple[float, int, int]] = []          # (finish, task, worker)
    start, where, busy = [0.0] * n, [0] * n, [0.0] * W
    now = 0.0
    while ready or running:
        while ready and free:
            i, w = heapq.heappop(ready), heapq.heappop(free)
            start[i], where[i] = now, w
            busy[w] += d[i] + o
            heapq.heappush(running, (now + d[i] + o, i, w))
        now = running[0][0]
        while running and running[0][0] == now:        # every task finishing now frees its worker first
            _, i, w = heapq.heappop(running)
            heapq.heappush(free, w)
            for c in children[i]:
                waiting[c] -= 1
                if waiting[c] == 0:
                    heapq.heappush(ready, c)
    finish = [0.0] * n
    for i in range(n):                                  # deps are earlier: one pass in submission order
        finish[i] = max((finish[j] for j in graph[i]), default=0.0) + d[i] + o
    critical = max(finish, default=0.0)
    ideal = sum(d) / W
    return Schedule(makespan_s=now, critical_path_s=critical, ideal_s=ideal,
                    efficiency=ideal / now if now > 0 else 1.0, workers=W, overhead_s=o, busy_s=tuple(busy),
                    start_s=tuple(start), worker=tuple(where), scheduler_serial_s=n * o)


def reproduction_graph(learn_s: float, n_learn: int, validate_s,
                       n_validate: int) -> tuple[list[float], list[tuple[int, ...]]]:
    """(durations, deps) of the reproduction: ``n_learn`` independent learning tasks of ``learn_s`` seconds,
    then ``n_validate`` validation tasks, each waiting for every learning task.

    ``validate_s``: the seconds of a validation task, one number for all or one
    per task (a last, shorter chunk: :func:`validation_chunks`).
    """
    learn_s = check_nonnegative("learn_s", learn_s)
    n_learn, n_validate = check_count("n_learn", n_learn), check_int("n_validate", n_validate, minimum=0)
    if isinstance(validate_s, (str, bytes)):
        fail("validate_s", "must be seconds (one number, or one per validation task)", validate_s)
    if hasattr(validate_s, "__len__"):
        if len(validate_s) != n_validate:
            fail("validate_s", f"must give one duration per validation task ({n_validate})", validate_s)
        validation = [check_nonnegative("validate_s", x) for x in validate_s]
    else:
        validation = [check_nonnegative("validate_s", validate_s)] * n_validate
    learning = tuple(range(n_learn))
    return [learn_s] * n_learn + validation, [()] * n_learn + [learning] * n_validate


def project(learn_s: float, n_learn: int, validate_s, n_validate: int, overhead_s: float,
            workers: Sequence[int] = WORKERS) -> dict:
    """{W: Schedule.summary()} of :func:`reproduction_graph` simulated on each worker count of ``workers``."""
    durations, deps = reproduction_graph(learn_s, n_learn, validate_s, n_validate)
    return {int(W): simulate(durations, deps, W, overhead_s).summary() for W in workers}


def validation_chunks(n_flows: int, chunk: int) -> list[int]:
    """Flows of each validation task: ``n_flows`` selection, then ``n_flows`` test flows, in chunks of
    ``chunk`` (the last of each set shorter when ``chunk`` does not divide ``n_flows``)."""
    n, c = check_count("n_flows", n_flows), check_count("chunk", chunk)
    return [min(c, n - first) for first in range(0, n, c)] * 2


# ---------------------------------------------------------------------------
# the Dask scheduler's overhead
# ---------------------------------------------------------------------------

def _noop(_):
    """A trivial task: returns its own duration (s), the "work" of the overhead measurement."""
    t0 = time.perf_counter()
    return time.perf_counter() - t0


def dask_available() -> bool:
    """Whether the cluster extra (dask and distributed) can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def measure_task_overhead(n_tasks: int = 200) -> float:
    """Per-task overhead (ms) of the Dask scheduler: (wall - work) / n for ``n_tasks`` trivial tasks.

    On a ``distributed.LocalCluster`` of 2 worker processes of 1 thread (started
    and warmed up first, not timed): ``client.map`` of a no-op over n items,
    results taken with ``as_completed`` and gathered; wall is that whole round,
    work the summed durations of the no-ops.  The cluster is closed before
    returning; its logs below ERROR are silenced and its HTTP server takes a
    free port, so that nothing reaches stderr.  Without the cluster extra: one ValueError naming it.
    """
    import logging

    n = check_count("n_tasks", n_tasks)
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ValueError("measure_task_overhead: " + CLUSTER_EXTRA) from None
    # the scheduler's HTTP server (metrics, health) on a free port: on its default 8787, taken by any
    # other cluster of the machine, it warns that it moved
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, \
            Client(cluster, set_as_default=False) as client:
        client.gather(client.map(_noop, range(-4, 0), pure=False))   # workers up, the function shipped
        t0 = time.perf_counter()
        futures = client.map(_noop, range(n), pure=False)
        done = list(as_completed(futures, loop=client.loop))
        work = sum(client.gather(done))
        wall = time.perf_counter() - t0
    return max(0.0, wall - work) / n * 1e3


def dask_matches_serial(config, n_workers: int = 2) -> dict:
    """Run the study of ``config`` (a :class:`~lagpair.study.config.StudyConfig`) twice: serially and on a
    ``distributed.LocalCluster`` of ``n_workers`` processes of one thread, and compare the results.

    Every task draws its random numbers from its key (:mod:`lagpair._runtime.tasks`), so the two studies must
    hold the same arrays bit for bit: every array of :attr:`~lagpair.study.result.Study.ARRAYS` and the test
    flows' paired differences to the heuristics.  Returns {"serial", "on_dask" (the two studies), "serial_s",
    "dask_s" (their total times), "scheduler" (the cluster's address), "identical"}.  The cluster is closed
    before returning, its HTTP server on a free port and its logs below ERROR silenced (a slow shutdown on a
    busy machine is no result).  Without the cluster extra: one ValueError naming it.
    """
    import logging

    import numpy as np

    from lagpair.study.protocol import run_study
    from lagpair.study.result import Study

    n_workers = check_int("n_workers", n_workers, 1, 64)
    try:
        from distributed import LocalCluster
    except ImportError:
        raise ValueError("dask_matches_serial: " + CLUSTER_EXTRA) from None
    serial = run_study(config)
    with LocalCluster(n_workers=n_workers, threads_per_worker=1, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        on_dask = run_study(config, scheduler=cluster.scheduler_address)
    identical = all(np.array_equal(getattr(serial, a), getattr(on_dask, a)) for a in Study.ARRAYS) \
        and np.array_equal(serial.test.minus_heuristics, on_dask.test.minus_heuristics)
    return {"serial": serial, "on_dask": on_dask, "serial_s": float(serial.timings["total_s"]),
            "dask_s": float(on_dask.timings["total_s"]), "scheduler": on_dask.timings["scheduler"],
            "identical": bool(identical)}
