"""What this process may use of the machine: CPUs (joblib's count) and memory (the cgroup limit).

``os.cpu_count()`` and the physical memory count the machine, not the share a
container, a batch scheduler or ``taskset`` gives the process.  Starting one
process per counted core under a quota of two only makes the processes wait
for each other, and planning half the physical memory under a cgroup limit of
a few GiB ends in the kernel's OOM killer instead of the package's one-line
refusal (:func:`lagpair._runtime.checks.check_memory`).  So:

* :func:`cpu_count`: ``joblib.cpu_count()``, which counts the CPUs of the
  process's affinity mask, at most the cgroup's CPU quota rounded up and
  ``LOKY_MAX_CPU_COUNT``; the same count joblib plans its processes with;
* :func:`memory_total`: the physical memory (``os.sysconf``), at most the
  cgroup's memory limit (v2 ``memory.max``, v1 ``memory.limit_in_bytes``),
  which joblib does not read.

A memory limit binds from the process's own cgroup and from each of its
ancestors, so every one of them is read (the paths of ``/proc/self/cgroup``
under :data:`CGROUP_ROOT`, and the root itself: inside a container's cgroup
namespace the path that ``/proc/self/cgroup`` names may not exist there); the
lowest limit wins.  A file that is missing or unreadable sets no limit.
"""
from __future__ import annotations

import os
from pathlib import Path, PurePosixPath

__all__ = ["cpu_count", "memory_total", "cgroup_memory_limit", "physical_memory"]

#: Where the cgroup file systems are mounted (v2: the unified hierarchy itself; v1: one folder per controller).
CGROUP_ROOT = Path("/sys/fs/cgroup")
#: The process's cgroups, one line ``hierarchy:controllers:path`` each (``0::path`` is v2).
PROC_SELF_CGROUP = Path("/proc/self/cgroup")
#: v1 writes "no memory limit" as the largest page-aligned 64-bit count (9223372036854771712): at and
#: beyond 2**62 bytes (4 EiB) a number is no limit.
NO_LIMIT = 2**62


def _read(path: Path) -> str | None:
    """The stripped text of a small file, or None if it cannot be read."""
    try:
        with open(path) as f:
            return f.read(4096).strip()
    except (OSError, UnicodeDecodeError):
        return None


def _membership() -> list[tuple[tuple[str, ...], str]]:
    """(controllers, path) of each line of ``/proc/self/cgroup``; controllers () for v2's line."""
    text = _read(PROC_SELF_CGROUP)
    entries = []
    for line in (text or "").splitlines():
        parts = line.split(":", 2)
        if len(parts) == 3 and parts[2].startswith("/"):
            controllers = tuple(c for c in parts[1].split(",") if c)
            entries.append((controllers, parts[2]))
    return entries


def _limit_dirs(controller: str) -> list[Path]:
    """Every cgroup folder whose ``controller`` limits could bind this process (own cgroup, ancestors, roots)."""
    v2 = [CGROUP_ROOT, CGROUP_ROOT / "unified"]  # unified alone, or the v2 half of a hybrid mount
    v1 = [CGROUP_ROOT / controller]
    dirs = []
    for controllers, path in _membership():
        if controllers == ():
            bases = v2
        elif controller in controllers:
            # a v1 controller is mounted under its own name or under the joined names ("cpu,cpuacct")
            bases = [CGROUP_ROOT / ",".join(controllers), *v1]
        else:
            continue
        parts = PurePosixPath(path).parts[1:]
        for base in bases:
            dirs.extend(base.joinpath(*parts[:k]) for k in range(len(parts), -1, -1))
    dirs.extend(v2 + v1)  # the roots, also when /proc/self/cgroup cannot be read
    return list(dict.fromkeys(dirs))


def _number(text: str | None) -> int | None:
    """A positive integer of a cgroup file ("max", "-1", empty or garbage: None)."""
    try:
        value = int(text)
    except (TypeError, ValueError):
        return None
    return value if value > 0 else None


def cpu_count() -> int:
    """CPUs this process may use: ``joblib.cpu_count()`` (the affinity mask, the cgroup's CPU quota rounded up,
    ``LOKY_MAX_CPU_COUNT``; at least 1), the count joblib's own processes are planned with."""
    from joblib import cpu_count as joblib_cpu_count  # here: the memory guard imports this module, not joblib

    return joblib_cpu_count()


def cgroup_memory_limit() -> int | None:
    """The lowest memory limit in bytes of the process's cgroups, None without one ("max", or v1's huge value)."""
    limits = []
    for folder in _limit_dirs("memory"):
        text = _read(folder / "memory.max")
        value = _number(text if text is not None else _read(folder / "memory.limit_in_bytes"))
        if value is not None and value < NO_LIMIT:
            limits.append(value)
    return min(limits) if limits else None


def physical_memory() -> int:
    """The machine's physical memory in bytes (``os.sysconf``), or 0 where it cannot be read."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return 0


def memory_total() -> int:
    """Bytes of memory this process may use: the physical memory, at most the cgroup limit (0: unknown)."""
    physical = physical_memory()
    limit = cgroup_memory_limit()
    if limit is None:
        return physical
    return min(physical, limit) if physical else limit
