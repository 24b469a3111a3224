"""Studies as tasks (lagpair.tasks): the same bits serially, on processes and on a Dask cluster; resumable after
SIGKILL; bad folders, caches and schedulers refused with one line before any computation."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lagpair.config import StudyConfig
from lagpair.protocol import Study, run_study, verify_slice
from lagpair.tasks import TaskStore

SMALL = StudyConfig(betas=(0.0, 0.3, 1.0), episodes=300, seeds=3, validate=3000, seed=5, jobs=1)


def _file_arrays(path):
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files if k != "meta"}


def _assert_same_file(a, b):
    fa, fb = _file_arrays(a), _file_arrays(b)
    assert sorted(fa) == sorted(fb)
    for k in fa:
        assert fa[k].dtype == fb[k].dtype and np.array_equal(fa[k], fb[k]), k


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    st = run_study(SMALL)
    return st, st.save(tmp_path_factory.mktemp("serial") / "s.npz", timings=False)


@pytest.mark.slow
def test_serial_processes_and_dask_cluster_give_the_same_bits(serial, tmp_path):
    from distributed import LocalCluster

    _, serial_file = serial
    procs = run_study(SMALL.replace(jobs=2), cache=tmp_path / "procs")
    _assert_same_file(serial_file, procs.save(tmp_path / "p.npz", timings=False))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        dask = run_study(SMALL, cache=tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert dask.timings["scheduler"] == cluster.scheduler_address
    _assert_same_file(serial_file, dask.save(tmp_path / "d.npz", timings=False))
    # and the stored tasks themselves: every task file of the two caches holds the same arrays
    names = sorted(p.name for p in (tmp_path / "procs" / "tasks").glob("*.npz"))
    assert names == sorted(p.name for p in (tmp_path / "dask" / "tasks").glob("*.npz"))
    assert len(names) == SMALL.seeds + 2  # 3 learning runs, one selection and one test task (3000 flows)
    for name in names:
        _assert_same_file(tmp_path / "procs" / "tasks" / name, tmp_path / "dask" / "tasks" / name)


def test_a_cached_study_recomputes_nothing(serial, tmp_path, monkeypatch):
    st, serial_file = serial
    run_study(SMALL, cache=tmp_path / "c")
    from lagpair import protocol

    def boom(*args):
        raise AssertionError("a finished task was recomputed")

    monkeypatch.setattr(protocol, "learning_task", boom)
    monkeypatch.setattr(protocol, "_validation_task", boom)
    again = run_study(SMALL, cache=tmp_path / "c")
    _assert_same_file(serial_file, again.save(tmp_path / "again.npz", timings=False))


def test_verify_slice_recomputes_bit_for_bit(serial):
    st, _ = serial
    out = verify_slice(st, runs=(0, 2), betas=(0, 2))
    assert out == {"runs": [True, True], "first_task": [True] * 4, "heuristics": True}
    st.first_task_mean[0, 0, 0] += 1e-16 * abs(st.first_task_mean[0, 0, 0]) + 1e-300  # one bit off is found
    assert verify_slice(st, runs=(0,), betas=(0,))["first_task"] == [False]


def _study_cmd(out, cache):
    return [sys.executable, "-m", "lagpair", "study", "--out", str(out), "--cache", str(cache), "--jobs", "1",
            "--betas", "0", "0.5", "--episodes", "4000", "--seeds", "6", "--validate", "3000", "--seed", "3",
            "--no-timings", "--json"]


@pytest.mark.slow
def test_killed_study_resumes_and_ends_with_the_same_file(tmp_path):
    # the uninterrupted run
    ref = tmp_path / "ref.npz"
    subprocess.run(_study_cmd(ref, tmp_path / "ref_cache"), check=True, capture_output=True, timeout=600)
    # the same study, killed with SIGKILL once some (not all) learning runs are stored
    out, cache = tmp_path / "out.npz", tmp_path / "cache"
    proc = subprocess.Popen(_study_cmd(out, cache), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    tasks = cache / "tasks"
    deadline = time.time() + 300
    while time.time() < deadline and len(list(tasks.glob("learn-*.npz"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in tasks.glob("*.npz")}
    assert 2 <= len(done) < 6 and not out.exists()
    # started again: the finished tasks are kept as they were (same inode, same time), the others computed
    subprocess.run(_study_cmd(out, cache), check=True, capture_output=True, timeout=600)
    after = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in tasks.glob("*.npz")}
    assert all(after[name] == stamp for name, stamp in done.items())
    assert sorted(after) == sorted(p.name for p in (tmp_path / "ref_cache" / "tasks").glob("*.npz"))
    assert not list(tasks.glob(".*.tmp"))  # a write the kill may have cut is removed when the study restarts
    assert out.read_bytes() == ref.read_bytes()  # the same bytes (no timings, no provenance)


def test_cache_of_another_configuration_is_refused_before_computing(tmp_path, monkeypatch):
    run_study(SMALL.replace(episodes=20, validate=256), cache=tmp_path / "c")
    from lagpair import protocol

    monkeypatch.setattr(protocol, "learning_task", lambda *a: pytest.fail("computed before the check"))
    with pytest.raises(ValueError, match=r"^cache: holds the tasks of another configuration \(it differs in "
                                         r"episodes: 20 instead of 30\)"):
        run_study(SMALL.replace(episodes=30, validate=256), cache=tmp_path / "c")
    # how the work is spread is not part of the configuration
    run_study(SMALL.replace(episodes=20, validate=256, jobs=2), cache=tmp_path / "c")


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty"])
def test_corrupt_task_file_is_named_before_computing(tmp_path, damage):
    config = SMALL.replace(episodes=20, validate=256)
    run_study(config, cache=tmp_path / "c")
    victim = tmp_path / "c" / "tasks" / "learn-0001.npz"
    data = victim.read_bytes()
    victim.write_bytes({"truncate": data[: len(data) // 2], "garbage": os.urandom(300), "empty": b""}[damage])
    with pytest.raises(ValueError, match=r"^cache: holds an unreadable task file learn-0001.npz \(truncated or "
                                         r"corrupt.*delete that file"):
        run_study(config, cache=tmp_path / "c")
    others = {p.name: p.read_bytes() for p in (tmp_path / "c" / "tasks").glob("*.npz") if p != victim}
    victim.unlink()  # as the message says: the rest is kept and only that task is computed again
    run_study(config, cache=tmp_path / "c")
    assert all((tmp_path / "c" / "tasks" / n).read_bytes() == b for n, b in others.items())


def test_cache_that_is_a_file_or_unwritable(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ValueError, match="^cache: must be a folder"):
        TaskStore(f, {}).open()
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        with pytest.raises(ValueError, match="^cache: must be a folder where files can be written"):
            TaskStore(ro / "c", {}).open()


def test_unreachable_scheduler_is_one_error(tmp_path):
    with pytest.raises(ValueError, match=r"^scheduler: must be a reachable Dask scheduler"):
        run_study(SMALL.replace(episodes=20, validate=256), cache=tmp_path / "c", scheduler="tcp://127.0.0.1:9")
    assert not list((tmp_path / "c" / "tasks").glob("*.npz"))


@pytest.mark.slow
@pytest.mark.parametrize("args, name", [
    (["study", "--out", "x.txt"], "--out"),
    (["study", "--out", "/proc/x.npz"], "--out"),
    (["study", "--out", "s.npz", "--scheduler", "tcp://127.0.0.1:9", "--episodes", "5", "--seeds", "1",
      "--validate", "64"], "--scheduler"),
    (["reproduce", "--scale", "huge"], "--scale"),
    (["reproduce", "--out", "/proc/nowhere"], "--out"),
])
def test_command_line_bad_input(tmp_path, args, name):
    proc = subprocess.run([sys.executable, "-m", "lagpair", *args], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lagpair: error: ") and name in lines[0], proc.stderr


def test_reproduce_writes_what_the_chapters_read(tmp_path):
    from lagpair.reproduce import HeuristicMoments, reproduce, study_path

    out = reproduce("book", out=tmp_path / "data", cache=tmp_path / "cache", jobs=1, taus=(0.3, 1.0),
                    episodes=40, seeds=2, validate=256)
    assert [Path(f).name for f in out["files"]] == ["morl_tau0.3.npz", "morl_tau1.npz", "heuristics.npz"]
    st = Study.load(study_path(tmp_path / "data", 0.3))
    hm = HeuristicMoments.load(tmp_path / "data" / "heuristics.npz")
    # the heuristics file and the study saw the same flows: the same numbers, bit for bit
    i = int(np.flatnonzero(hm.taus == 0.3)[0])
    assert np.array_equal(hm.mean["test"][i], st.test.heuristic_mean)
    assert np.array_equal(hm.M2["selection"][i], st.selection.heuristic_M2)
    assert st.provenance["lagpair"] and st.provenance["machine"]["cores"] >= 1


def test_an_opened_store_of_another_configuration_is_refused(tmp_path):
    from lagpair.tasks import open_store

    config = SMALL.replace(episodes=20, validate=256)
    store = open_store(tmp_path / "c", config.to_dict())
    assert open_store(store, config.replace(jobs=2).to_dict()) is store
    with pytest.raises(ValueError, match=r"^cache: holds the tasks of another configuration \(it differs in "
                                         r"episodes: 20 instead of 30\)"):
        run_study(config.replace(episodes=30), cache=store)
