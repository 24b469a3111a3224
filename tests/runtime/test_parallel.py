"""How many processes a run starts: the usable cores (CPU affinity, container quotas), not the machine's."""
import os
import subprocess
import sys

import pytest

from lagpair._runtime.parallel import cpu_count, n_processes


def test_n_processes_at_most_one_per_task():
    assert n_processes(4, 2) == 2 and n_processes(1, 10) == 1 and n_processes(3, 0) == 1
    assert n_processes(-1, 10**6) == n_processes(None, 10**6) == cpu_count() >= 1


@pytest.mark.subprocess
@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="no CPU affinity on this platform")
def test_all_cores_means_the_cores_this_process_may_use():
    # pinned to one core, "-1: all cores" is one process, whatever os.cpu_count() says of the machine
    code = ("import os; os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})\n"
            "from lagpair._runtime.parallel import cpu_count, n_processes\n"
            "print(cpu_count(), n_processes(-1, 100))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["1", "1"]
