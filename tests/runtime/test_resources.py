"""CPU and memory counts that respect the affinity mask and the cgroup limits (lagpair._runtime.resources).

The CPUs are joblib's count, tested through what it reads of the process (the affinity mask, the machine's
count, ``LOKY_MAX_CPU_COUNT``).  The cgroup files of the memory limit are written under ``tmp_path`` and the
module pointed at them, so every layout (v2, v1, hybrid, nested cgroups, a container's namespace whose /proc
path does not exist) is tested on any machine.
"""
import os

import joblib
import pytest

from lagpair._runtime import parallel, resources, checks as validation


@pytest.fixture
def cgroup(tmp_path, monkeypatch):
    """A fake cgroup tree: returns write(relative path, text) and sets /proc/self/cgroup's text with it."""
    root = tmp_path / "cgroup"
    root.mkdir()
    proc = tmp_path / "proc_self_cgroup"
    proc.write_text("0::/\n")
    monkeypatch.setattr(resources, "CGROUP_ROOT", root)
    monkeypatch.setattr(resources, "PROC_SELF_CGROUP", proc)
    monkeypatch.setattr(resources, "physical_memory", lambda: 64 * 2**30)
    monkeypatch.delenv("LAGPAIR_MEMORY_LIMIT", raising=False)

    def write(path, text):
        if path == "/proc/self/cgroup":
            proc.write_text(text)
            return
        file = root / path
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text(text)

    return write


@pytest.fixture
def machine(monkeypatch):
    """A machine of 64 CPUs whose affinity mask the test sets: returns set_mask(cpus); the count joblib then
    gives for the whole mask (64, or the root cgroup's quota of the real machine, which joblib reads too)."""
    monkeypatch.delenv("LOKY_MAX_CPU_COUNT", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 64)

    def set_mask(cpus):
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(cpus), raising=False)

    set_mask(range(64))
    return set_mask, resources.cpu_count()


def test_the_cpus_are_joblibs_count(machine):
    _, whole = machine
    assert 1 <= whole <= 64 and whole == joblib.cpu_count()


def test_affinity_below_the_machine(machine, monkeypatch):
    set_mask, whole = machine
    set_mask({3})
    assert resources.cpu_count() == 1 == joblib.cpu_count()
    assert parallel.n_processes(-1, 100) == 1 and parallel.n_processes(None, 100) == 1
    set_mask({0, 2, 5})
    assert resources.cpu_count() == min(3, whole)
    assert parallel.n_processes(-1, 100) == min(3, whole) and parallel.n_processes(-1, 2) == min(2, whole)
    assert parallel.n_processes(6, 100) == 6  # an explicit count is the user's
    monkeypatch.setenv("LOKY_MAX_CPU_COUNT", "2")  # the user's own bound, which joblib honours
    assert resources.cpu_count() == min(2, whole)


def test_no_limits_count_the_physical_memory(cgroup):
    assert resources.cgroup_memory_limit() is None
    assert resources.memory_total() == 64 * 2**30
    cgroup("memory.max", "max\n")
    assert resources.memory_total() == 64 * 2**30


def test_cgroup_v2_memory(cgroup):
    cgroup("memory.max", str(3 * 2**30))
    assert resources.memory_total() == 3 * 2**30
    # the memory guard plans half of it, not half of the 64 GiB of the machine
    assert validation.memory_limit() == int(validation.MEMORY_FRACTION * 3 * 2**30)
    with pytest.raises(ValueError, match=r"^episodes: at most 1536 fit in the memory limit of 1\.5 GB"):
        validation.check_memory("episodes", 2000, 2**20)


def test_nested_v2_cgroups_the_lowest_limit_wins(cgroup):
    cgroup("/proc/self/cgroup", "0::/system.slice/job.scope\n")
    cgroup("system.slice/memory.max", str(2 * 2**30))
    cgroup("system.slice/job.scope/memory.max", "max\n")
    assert resources.memory_total() == 2 * 2**30
    cgroup("memory.max", str(2**30))  # the namespace root's limit binds too
    assert resources.memory_total() == 2**30


def test_container_namespace_path_missing_reads_the_root(cgroup):
    # inside a cgroup namespace /proc/self/cgroup may name a host path that the mount does not have
    cgroup("/proc/self/cgroup", "0::/../../kubepods/pod42\n")
    cgroup("memory.max", str(512 * 2**20))
    assert resources.memory_total() == 512 * 2**20


def test_cgroup_v1(cgroup):
    cgroup("/proc/self/cgroup", "4:memory:/process_api/abc\n2:cpu,cpuacct:/docker/x\n0::/\n")
    cgroup("memory/memory.limit_in_bytes", "9223372036854771712\n")  # v1's "no limit"
    assert resources.cgroup_memory_limit() is None
    assert resources.memory_total() == 64 * 2**30
    cgroup("memory/process_api/abc/memory.limit_in_bytes", str(6 * 2**30))
    assert resources.memory_total() == 6 * 2**30


def test_a_limit_above_the_machine_and_garbage_change_nothing(cgroup):
    cgroup("memory.max", str(128 * 2**30))
    assert resources.memory_total() == 64 * 2**30
    for text in ("", "lots", "-5", "0", "12 34 56"):
        cgroup("memory.max", text)
        assert resources.memory_total() == 64 * 2**30


def test_unknown_physical_memory_uses_the_cgroup_limit(cgroup, monkeypatch):
    monkeypatch.setattr(resources, "physical_memory", lambda: 0)
    assert resources.memory_total() == 0
    cgroup("memory.max", "1073741824")
    assert resources.memory_total() == 2**30


def test_this_machine_within_the_physical_memory(monkeypatch):
    assert resources.cpu_count() == joblib.cpu_count() >= 1
    assert 0 < resources.memory_total() <= resources.physical_memory()
    monkeypatch.delenv("LAGPAIR_MEMORY_LIMIT", raising=False)
    assert validation.memory_limit() == int(validation.MEMORY_FRACTION * resources.memory_total())
