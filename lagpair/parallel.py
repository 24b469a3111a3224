"""Spreading independent tasks over processes: the one place that uses joblib.

The runs of a study and the chunks of its validation are independent tasks
whose results do not depend on how they are split (every task draws its own
seeded random numbers), so they can go to several processes.
"""
from __future__ import annotations

__all__ = ["cpu_count", "n_processes", "parallel_map"]


def cpu_count() -> int:
    """The cores this process may use: ``joblib.cpu_count()``, which heeds the CPU affinity and a container's
    CPU quota (``os.cpu_count()`` counts the machine's cores, more than a job on a cluster node may use)."""
    from joblib import cpu_count as joblib_cpu_count  # joblib is imported only where processes are counted

    return max(1, int(joblib_cpu_count()))


def n_processes(jobs: int | None, tasks: int) -> int:
    """Processes to use for ``tasks`` tasks: ``jobs`` (-1 or None: all usable cores, :func:`cpu_count`), at most
    one per task."""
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
