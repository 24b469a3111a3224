"""Spreading independent tasks over processes: the one place that uses joblib.

The runs of a study and the chunks of its validation are independent tasks
whose results do not depend on how they are split (every task draws its own
seeded random numbers), so they can go to several processes.
"""
from __future__ import annotations

from lagpair._runtime.resources import cpu_count

__all__ = ["cpu_count", "n_processes", "parallel_map"]


def n_processes(jobs: int | None, tasks: int) -> int:
    """Processes to use for ``tasks`` tasks: ``jobs`` (-1 or None: every CPU this process may use, its affinity
    and cgroup quota counted: :func:`lagpair._runtime.resources.cpu_count`), at most one per task."""
    if jobs is None or jobs < 1:
        jobs = cpu_count()
    return max(1, min(int(jobs), tasks))


def parallel_map(func, tasks, jobs: int | None = 1) -> list:
    """``[func(*args) for args in tasks]``, on :func:`n_processes` processes (in order)."""
    tasks = list(tasks)
    n = n_processes(jobs, len(tasks))
    if n == 1:
        return [func(*args) for args in tasks]
    from joblib import Parallel, delayed  # imported only when several processes are asked for

    return Parallel(n_jobs=n)(delayed(func)(*args) for args in tasks)
