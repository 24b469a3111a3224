"""Connecting to a Dask scheduler (lagpair._runtime.tasks.connect): a real LocalCluster on 127.0.0.1 is accepted,
its worker's address and a closed port are refused with one line naming the scheduler, leaving no client open."""
import gc
import logging
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from lagpair._runtime import tasks  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def cluster():
    """A scheduler and one worker of this process, both on TCP ports of 127.0.0.1."""
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=":0", silence_logs=logging.ERROR) as c:
        c.wait_for_workers(1, timeout=60)
        yield c


def _worker(cluster) -> str:
    (address,) = cluster.scheduler_info["workers"]
    return address


def _open_clients() -> list:
    gc.collect()
    return [c for c in gc.get_objects() if isinstance(c, distributed.Client) and c.status not in ("closed",)]


def _closed_port() -> int:
    with socket.socket() as s:  # a port the system just gave out and nobody listens on now
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_scheduler_is_accepted(cluster):
    before = len(_open_clients())
    client = tasks.connect(cluster.scheduler_address, timeout=20, wait=20)
    try:
        assert client.status == "running"
        assert str(client.scheduler.address) == cluster.scheduler_address
        assert len(client.scheduler_info()["workers"]) == 1
    finally:
        client.close()
    assert len(_open_clients()) == before


def test_a_worker_is_refused_in_one_line_naming_its_scheduler(cluster):
    worker = _worker(cluster)
    assert worker.startswith("tcp://127.0.0.1:") and worker != cluster.scheduler_address
    before = len(_open_clients())
    with pytest.raises(ValueError) as err:
        tasks.connect(worker, timeout=20)
    message = str(err.value)
    assert message == (f"scheduler: must be a Dask scheduler, not a Dask worker: pass its scheduler, "
                       f"{cluster.scheduler_address}, got {worker!r}")
    assert "\n" not in message
    assert len(_open_clients()) == before  # no client was made, so none is left to time out at exit


def test_a_closed_port_is_refused_in_one_line():
    address = f"tcp://127.0.0.1:{_closed_port()}"
    # Dask names the refusal where its last attempt got one; under load the timeout can come first
    with pytest.raises(ValueError, match=r"^scheduler: must be a reachable Dask scheduler \(OSError: Timed out "
                                         r"trying to connect to tcp://127\.0\.0\.1:\d+ after [\d.]+ s"
                                         r"( \(Connection refused\))?\), got 'tcp://127\.0\.0\.1:\d+'$"):
        tasks.connect(address, timeout=2)
    assert not [c for c in _open_clients() if str(getattr(c.scheduler, "address", "")) == address]


@pytest.mark.cluster
def test_the_command_line_refuses_a_worker_with_one_line_and_status_2(cluster, tmp_path):
    # the whole process: one line on stderr, exit status 2, no traceback, no client timing out at exit
    worker = _worker(cluster)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "lagpair", "study", "--out", str(tmp_path / "s.npz"),
                           "--scheduler", worker, "--episodes", "5", "--seeds", "1", "--validate", "64"],
                          capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""
    assert done.stderr == (f"lagpair: error: --scheduler: must be a Dask scheduler, not a Dask worker: pass its "
                           f"scheduler, {cluster.scheduler_address}, got {worker!r}\n")
    assert not (tmp_path / "s.tasks").exists()  # refused before any cache folder was made
