"""CPU and memory counts that respect the affinity mask and the cgroup limits (lagpair._runtime.resources).

The cgroup files are written under ``tmp_path`` and the module pointed at them, so every layout (v2, v1,
hybrid, nested cgroups, a container's namespace whose /proc path does not exist) is tested on any machine.
"""
import os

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
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(8)), raising=False)
    monkeypatch.delenv("LAGPAIR_MEMORY_LIMIT", raising=False)

    def write(path, text):
        if path == "/proc/self/cgroup":
            proc.write_text(text)
            return
        file = root / path
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text(text)

    return write


def test_no_limits_count_the_affinity_and_the_physical_memory(cgroup):
    assert resources.cgroup_cpu_quota() is None and resources.cgroup_memory_limit() is None
    assert resources.cpu_count() == 8
    assert resources.memory_total() == 64 * 2**30
    cgroup("cpu.max", "max 100000\n")
    cgroup("memory.max", "max\n")
    assert resources.cpu_count() == 8 and resources.memory_total() == 64 * 2**30


def test_affinity_below_the_machine(cgroup, monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3})
    assert resources.cpu_count() == 1
    assert parallel.n_processes(-1, 100) == 1 and parallel.n_processes(None, 100) == 1
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 2, 5})
    assert parallel.n_processes(-1, 100) == 3 and parallel.n_processes(-1, 2) == 2
    assert parallel.n_processes(6, 100) == 6  # an explicit count is the user's


def test_cgroup_v2_quota_and_memory(cgroup):
    cgroup("cpu.max", "250000 100000\n")  # 2.5 CPUs' worth: three processes, rounded up as joblib does
    cgroup("memory.max", str(3 * 2**30))
    assert resources.cgroup_cpu_quota() == 2.5
    assert resources.cpu_count() == 3 and parallel.n_processes(-1, 100) == 3
    assert resources.memory_total() == 3 * 2**30
    # the memory guard plans half of it, not half of the 64 GiB of the machine
    assert validation.memory_limit() == int(validation.MEMORY_FRACTION * 3 * 2**30)
    with pytest.raises(ValueError, match=r"^episodes: at most 1536 fit in the memory limit of 1\.5 GB"):
        validation.check_memory("episodes", 2000, 2**20)
    cgroup("cpu.max", "50000 100000\n")  # half a CPU: still one process
    assert resources.cpu_count() == 1


def test_nested_v2_cgroups_the_lowest_limit_wins(cgroup):
    cgroup("/proc/self/cgroup", "0::/system.slice/job.scope\n")
    cgroup("system.slice/memory.max", str(2 * 2**30))
    cgroup("system.slice/job.scope/memory.max", "max\n")
    cgroup("system.slice/cpu.max", "max 100000")
    cgroup("system.slice/job.scope/cpu.max", "400000 100000")
    cgroup("cpu.max", "200000 100000")  # the namespace root's quota binds too
    assert resources.memory_total() == 2 * 2**30
    assert resources.cpu_count() == 2


def test_container_namespace_path_missing_reads_the_root(cgroup):
    # inside a cgroup namespace /proc/self/cgroup may name a host path that the mount does not have
    cgroup("/proc/self/cgroup", "0::/../../kubepods/pod42\n")
    cgroup("memory.max", str(512 * 2**20))
    cgroup("cpu.max", "100000 100000")
    assert resources.memory_total() == 512 * 2**20 and resources.cpu_count() == 1


def test_cgroup_v1(cgroup):
    cgroup("/proc/self/cgroup", "4:memory:/process_api/abc\n2:cpu,cpuacct:/docker/x\n0::/\n")
    cgroup("memory/memory.limit_in_bytes", "9223372036854771712\n")  # v1's "no limit"
    cgroup("cpu,cpuacct/docker/x/cpu.cfs_quota_us", "-1\n")
    cgroup("cpu,cpuacct/docker/x/cpu.cfs_period_us", "100000\n")
    assert resources.cgroup_memory_limit() is None and resources.cgroup_cpu_quota() is None
    assert resources.memory_total() == 64 * 2**30 and resources.cpu_count() == 8
    cgroup("memory/process_api/abc/memory.limit_in_bytes", str(6 * 2**30))
    cgroup("cpu,cpuacct/docker/x/cpu.cfs_quota_us", "300000\n")
    assert resources.memory_total() == 6 * 2**30
    assert resources.cpu_count() == 3


def test_a_limit_above_the_machine_and_garbage_change_nothing(cgroup):
    cgroup("memory.max", str(128 * 2**30))
    assert resources.memory_total() == 64 * 2**30
    for text in ("", "lots", "-5", "0", "12 34 56"):
        cgroup("memory.max", text)
        cgroup("cpu.max", text)
        assert resources.memory_total() == 64 * 2**30 and resources.cpu_count() == 8


def test_unknown_physical_memory_uses_the_cgroup_limit(cgroup, monkeypatch):
    monkeypatch.setattr(resources, "physical_memory", lambda: 0)
    assert resources.memory_total() == 0
    cgroup("memory.max", "1073741824")
    assert resources.memory_total() == 2**30


def test_this_machine_within_joblib_and_the_physical_memory(monkeypatch):
    # joblib reads the quota of the root cgroup only; this reads the process's own and its ancestors' too
    joblib = pytest.importorskip("joblib")
    assert 1 <= resources.cpu_count() <= joblib.cpu_count()
    assert 0 < resources.memory_total() <= resources.physical_memory()
    monkeypatch.delenv("LAGPAIR_MEMORY_LIMIT", raising=False)
    assert validation.memory_limit() == int(validation.MEMORY_FRACTION * resources.memory_total())
