"""Studies as tasks (lagpair._runtime.tasks): the same bits serially, on processes and on a Dask cluster; resumable after
SIGKILL; bad folders, caches and schedulers refused with one line before any computation."""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from lagpair.study.config import StudyConfig
from lagpair.study.validation import validation_ranges
from lagpair.study.result import Study
from lagpair.study.protocol import run_study, verify_slice
from lagpair._runtime.tasks import TaskStore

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


@pytest.mark.cluster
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
    # 3 learning runs; the selection and the test flows (3000 each) in tasks of scoring.TASK_FLOWS
    assert len(names) == SMALL.seeds + 2 * len(validation_ranges(SMALL.validate))
    for name in names:
        _assert_same_file(tmp_path / "procs" / "tasks" / name, tmp_path / "dask" / "tasks" / name)


def test_a_cached_study_recomputes_nothing(serial, tmp_path, monkeypatch):
    st, serial_file = serial
    run_study(SMALL, cache=tmp_path / "c")
    from lagpair.study import protocol

    def boom(*args):
        raise AssertionError("a finished task was recomputed")

    monkeypatch.setattr(protocol, "learning_task", boom)
    monkeypatch.setattr(protocol, "_validation_task", boom)
    again = run_study(SMALL, cache=tmp_path / "c")
    _assert_same_file(serial_file, again.save(tmp_path / "again.npz", timings=False))


def test_verify_slice_recomputes_bit_for_bit(serial):
    st, _ = serial
    out = verify_slice(st, runs=(0, 2), betas=(0, 2))
    assert out == {"runs": [True, True], "policies": [True, True], "first_task": [True] * 4, "heuristics": True,
                   "heuristics_diff": 0.0, "max_diff": 0.0}
    st.first_task_mean[0, 0, 0] += 1e-16 * abs(st.first_task_mean[0, 0, 0]) + 1e-300  # one bit off is found
    assert verify_slice(st, runs=(0,), betas=(0,))["first_task"] == [False]


def _study_cmd(out, cache):
    return [sys.executable, "-m", "lagpair", "study", "--out", str(out), "--cache", str(cache), "--jobs", "1",
            "--betas", "0", "0.5", "--episodes", "4000", "--seeds", "6", "--validate", "3000", "--seed", "3",
            "--no-timings", "--json"]


@pytest.mark.subprocess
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
    from lagpair.study import protocol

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


@pytest.mark.subprocess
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
    from lagpair.study.reproduce import HeuristicMoments, reproduce, study_path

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
    from lagpair._runtime.tasks import open_store

    config = SMALL.replace(episodes=20, validate=256)
    store = open_store(tmp_path / "c", config.to_dict())
    assert open_store(store, config.replace(jobs=2).to_dict()) is store
    with pytest.raises(ValueError, match=r"^cache: holds the tasks of another configuration \(it differs in "
                                         r"episodes: 20 instead of 30\)"):
        run_study(config.replace(episodes=30), cache=store)


# -- task files know their study, the cache knows its code, nothing hangs, two processes share ---------
def _store(folder, seed=1):
    return TaskStore(folder, {"seed": seed, "episodes": 5}).open()


def test_a_task_file_of_another_study_is_refused_by_name(tmp_path):
    a, b = _store(tmp_path / "a", seed=1), _store(tmp_path / "b", seed=2)
    a.save("learn-0000", {"x": np.arange(3.0)})
    assert np.array_equal(_store(tmp_path / "a")["learn-0000"]["x"], np.arange(3.0))
    # copied from another seed's cache, same key
    (b.tasks / "learn-0000.npz").write_bytes(a.path("learn-0000").read_bytes())
    with pytest.raises(ValueError, match=r"^cache: holds a task file of another study: learn-0000.npz records the "
                                         r"key 'learn-0000' and the configuration digest \w{16}, this folder's is "):
        _store(tmp_path / "b", seed=2)
    # renamed within its own cache: the key it records is not its name
    (a.tasks / "learn-0001.npz").write_bytes(a.path("learn-0000").read_bytes())
    with pytest.raises(ValueError, match=r"learn-0001.npz records the key 'learn-0000'"):
        _store(tmp_path / "a")


def test_a_cache_of_other_code_is_refused_naming_both_digests(tmp_path):
    from lagpair._runtime.codeid import code_digest
    from lagpair._runtime import tasks

    _store(tmp_path / "c")
    meta = tmp_path / "c" / "config.json"
    record = json.loads(meta.read_text())
    assert record["code"]["digest"] == code_digest() and record["format"] == tasks.STORE_FORMAT
    record["code"]["digest"] = "f" * 64
    meta.write_text(json.dumps(record))
    with pytest.raises(ValueError, match=rf"^cache: holds tasks computed by other code \(lagpair '.*', code digest "
                                         rf"ffffffffffffffff; this is lagpair '.*', code digest {code_digest()[:16]}\): "
                                         r"delete the folder or pass another --cache to start a fresh cache"):
        _store(tmp_path / "c")
    record["code"] = {"digest": code_digest(), "commit": "another commit"}  # the same code in other words
    meta.write_text(json.dumps(record))
    _store(tmp_path / "c")


def test_code_digest_reads_every_source_file(tmp_path):
    from lagpair._runtime import codeid

    root = tmp_path / "pkg"
    shutil.copytree(codeid.PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__"))
    before = codeid.code_digest(root)
    assert before == codeid.code_digest(codeid.PACKAGE)
    for name in ("tasks.py", "plots/widgets/static.js"):
        edited = tmp_path / f"edit-{name.replace('/', '-')}"
        shutil.copytree(root, edited)
        with open(edited / name, "ab") as f:
            f.write(b"\n")
        assert codeid.code_digest(edited) != before, name
    (root / "notes.txt").write_text("not code")
    assert codeid.code_digest(root) == before


def _special(path, kind):
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "socket":
        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(path))
        return sock
    elif kind == "folder":
        path.mkdir()
    elif kind == "symlink loop":
        path.symlink_to(path)
    elif kind == "dangling symlink":
        path.symlink_to(path.parent / "nowhere")
    elif kind == "symlink to a file":
        (path.parent.parent / "elsewhere.npz").write_bytes(b"")
        path.symlink_to(path.parent.parent / "elsewhere.npz")


def _opens_within(folder, seconds=10):
    """The error of opening the store at ``folder``, run in a thread that must end within ``seconds``."""
    out = []

    def target():
        try:
            _store(folder)
        except ValueError as err:
            out.append(str(err))

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), "opening the cache hangs"
    return out[0] if out else None


@pytest.mark.parametrize("kind", ["fifo", "socket", "folder", "symlink loop", "dangling symlink",
                                  "symlink to a file"])
def test_an_entry_of_tasks_that_is_not_a_regular_file_is_refused_by_name(tmp_path, kind):
    _store(tmp_path / "c")
    _special(tmp_path / "c" / "tasks" / "learn-0000.npz", kind)
    message = _opens_within(tmp_path / "c")
    assert message and message.startswith("cache: holds tasks/learn-0000.npz, a ") and "\n" not in message, message


@pytest.mark.parametrize("kind", ["fifo", "folder", "symlink loop"])
def test_a_config_json_that_is_not_a_regular_file_is_refused(tmp_path, kind):
    (tmp_path / "c").mkdir()
    _special(tmp_path / "c" / "config.json", kind)
    message = _opens_within(tmp_path / "c")
    assert message and message.startswith("cache: must hold config.json as a regular file, not a "), message


def test_a_tasks_entry_that_is_a_file_and_deep_config_json(tmp_path):
    _store(tmp_path / "c")
    shutil.rmtree(tmp_path / "c" / "tasks")
    (tmp_path / "c" / "tasks").write_text("x")
    with pytest.raises(ValueError, match=r"^cache: must hold a folder 'tasks', not a file"):
        _store(tmp_path / "c")
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "config.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValueError, match=r"^cache: must hold a readable config.json \(nests JSON 100000 levels"):
        _store(tmp_path / "d")


def test_a_read_only_cache_with_missing_tasks_is_refused_before_computing(tmp_path, monkeypatch):
    from lagpair._runtime import tasks

    store = _store(tmp_path / "c")
    store.save("a", {"x": np.zeros(1)})
    monkeypatch.setattr(tasks, "_can_write", lambda folder: False)  # as a read-only folder answers (root writes)
    store = _store(tmp_path / "c")
    tasks.run_tasks(lambda: pytest.fail("computed"), {"a": ()}, store)  # complete: read from a read-only copy
    with pytest.raises(ValueError, match=r"^cache: is read-only and lacks 1 of its 2 tasks \(b, ...\)"):
        tasks.run_tasks(lambda: pytest.fail("computed before the check"), {"a": (), "b": ()}, store)


def _writer_code(folder, hold):
    return f"""
import sys, time
from pathlib import Path
from lagpair._runtime.fileio import atomic_write
def slow(f):
    f.write(b"partial")
    print("writing", flush=True)
    while not Path({str(hold)!r}).exists():
        time.sleep(0.02)
atomic_write(Path({str(folder)!r}) / "x.bin", slow)
print("done", flush=True)
"""


def test_opening_a_cache_keeps_the_temporaries_of_live_processes(tmp_path):
    """Two processes on one folder: while one is writing, the other opens the cache; the first's temporary is
    kept and its write completes; a temporary of a process that is gone is removed, one of another host kept."""
    from lagpair._runtime.fileio import _temporary_prefix

    store = _store(tmp_path / "c")
    hold = tmp_path / "hold"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([sys.executable, "-c", _writer_code(store.tasks, hold)], stdout=subprocess.PIPE,
                            text=True, env=env)
    try:
        assert proc.stdout.readline().strip() == "writing"
        live = [p.name for p in store.tasks.glob(".*.tmp")]
        assert len(live) == 1 and f"~{proc.pid}~" in live[0]
        gone = subprocess.Popen([sys.executable, "-c", "pass"])
        gone.wait()
        stale = store.tasks / (_temporary_prefix("learn-0002.npz").replace(f"~{os.getpid()}~", f"~{gone.pid}~")
                               + "abc.tmp")
        foreign = store.tasks / f".learn-0003.npz~{gone.pid}~another-host~abc.tmp"
        for p in (stale, foreign):
            p.write_bytes(b"cut")
        _store(tmp_path / "c")
        assert sorted(p.name for p in store.tasks.glob(".*.tmp")) == sorted([live[0], foreign.name])
        hold.touch()
        assert proc.stdout.readline().strip() == "done" and proc.wait(timeout=30) == 0
    finally:
        hold.touch()
        proc.wait(timeout=30)
    assert (store.tasks / "x.bin").read_bytes() == b"partial"


@pytest.mark.subprocess
def test_two_studies_on_one_cache_share_it(tmp_path):
    """Two `lagpair study` processes started together on one cache: both end, with the file of a lone run."""
    ref = tmp_path / "ref.npz"
    subprocess.run(_study_cmd(ref, tmp_path / "ref_cache"), check=True, capture_output=True, timeout=600)
    outs = [tmp_path / f"out{i}.npz" for i in range(2)]
    procs = [subprocess.Popen(_study_cmd(out, tmp_path / "shared"), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True) for out in outs]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
    assert all(out.read_bytes() == ref.read_bytes() for out in outs)
    assert not list((tmp_path / "shared" / "tasks").glob(".*.tmp"))


# -- Dask: bounded connections ----------------------------------------------------------------------------------
@pytest.mark.parametrize("address", ["tcp://", "inproc://x", "http://127.0.0.1:8786", "tcp://127.0.0.1",
                                     "tcp://127.0.0.1:99999", "127.0.0.1:8786:1", "", " tcp://a:1", 8786])
def test_malformed_scheduler_addresses_are_refused_at_once(address, monkeypatch):
    # refused from the text alone: no connection is attempted (a Client or an rpc would fail the test)
    import distributed
    import distributed.core

    from lagpair._runtime.tasks import connect

    def no_connection(*args, **kwargs):
        raise AssertionError("connect tried to reach a malformed address")

    monkeypatch.setattr(distributed, "Client", no_connection)
    monkeypatch.setattr(distributed.core, "rpc", no_connection)
    with pytest.raises(ValueError, match=r"^scheduler: must be the address of a Dask scheduler, tcp://HOST:PORT"):
        connect(address)


class _Listener:
    """A TCP server on 127.0.0.1 that accepts and then says ``reply`` (nothing if None), never Dask."""

    def __init__(self, reply):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.reply, self.conns = reply, []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            if self.reply:
                conn.sendall(self.reply)

    def close(self):
        self.sock.close()
        for c in self.conns:
            c.close()


@pytest.mark.parametrize("reply, message", [
    (None, r"the listener there said nothing Dask-like within 1.5 s"),
    (b"HTTP/1.1 200 OK\r\n\r\nhello" * 20, r"the listener there answered something else"),
    ((24).to_bytes(8, "little") + b"x" * 24, r"the listener there answered something else"),
])
def test_a_listener_that_is_not_dask_is_refused_within_the_timeout(reply, message):
    from lagpair._runtime.tasks import connect

    listener = _Listener(reply)
    try:
        start = time.monotonic()
        with pytest.raises(ValueError, match=rf"^scheduler: must be a Dask scheduler \({message}\), got "):
            connect(listener.address, timeout=1.5)
        assert time.monotonic() - start < 60  # bounded by the timeout, never a hang (generous: CI may be loaded)
    finally:
        listener.close()


@pytest.mark.cluster
def test_a_scheduler_without_workers_and_a_worker_of_other_code(monkeypatch):
    from distributed import Client, LocalCluster

    from lagpair._runtime import tasks

    with LocalCluster(n_workers=0, processes=True, dashboard_address=":0") as cluster:
        start = time.monotonic()
        with pytest.raises(ValueError, match=r"^scheduler: must have a worker \(none joined within 1 s\): start one "
                                             r"with `dask worker tcp://"):
            tasks.connect(cluster.scheduler_address, timeout=5, wait=1)
        assert time.monotonic() - start < 60  # bounded, never a hang (generous: CI may be loaded)
    real = tasks.worker_identity

    def other_code_on_workers(dask_worker=None):  # client.run passes the worker; the client calls it bare
        return real() if dask_worker is None else {**real(), "digest": "0" * 64}

    monkeypatch.setattr(tasks, "worker_identity", other_code_on_workers)
    store = {}
    with LocalCluster(n_workers=1, processes=False, dashboard_address=":0") as cluster, Client(cluster) as client:
        with pytest.raises(ValueError, match=r"^scheduler: must have workers running this code, but worker \S+ has "
                                             r"digest 0000000000000000 instead of "):
            tasks.run_tasks(lambda: {"x": np.ones(1)}, {"a": ()}, store, scheduler=client)
        assert not store  # refused before any task was sent
        monkeypatch.setattr(tasks, "worker_identity", real)
        tasks.check_workers(client)  # the same code passes (a whole study on a cluster: the first test above)


def test_reproduce_extension_writes_each_variant_and_reads_back(tmp_path):
    from lagpair.study.config import EXTENSIONS
    from lagpair.study.reproduce import extension_path, load_extension, reproduce_extension

    out = reproduce_extension("open_choices", "book", out=tmp_path / "data", cache=tmp_path / "cache", jobs=1,
                              episodes=20, seeds=2, validate=600, betas=(0.0, 0.3))
    assert len(out["files"]) == len(EXTENSIONS["open_choices"])
    got = load_extension(tmp_path / "data", "open_choices")
    assert got["c2"][0.3].config.c == 2.0 and got["q0_0"][0.3].q0 == 0.0 and got["drop"][0.3].config.last == "drop"
    assert extension_path(tmp_path / "data", "open_choices", "c2", 0.3).is_file()
    with pytest.raises(ValueError, match="^extension: must be one of"):
        load_extension(tmp_path / "data", "nothing")
    with pytest.raises(ValueError, match="^folder: must hold replications/"):
        load_extension(tmp_path / "data", "replications")


def test_reproduce_extension_runs_only_the_variants_named(tmp_path, capsys):
    from lagpair.__main__ import main
    from lagpair.study.reproduce import extension_path, reproduce_extension

    out = reproduce_extension("open_choices", "book", out=tmp_path / "data", cache=tmp_path / "cache", jobs=1,
                              variants=["drop"], episodes=20, seeds=2, validate=600, betas=(0.0, 0.3))
    assert out["files"] == [str(extension_path(tmp_path / "data", "open_choices", "drop", 0.3))]
    assert sorted(p.name for p in (tmp_path / "data" / "open_choices").iterdir()) == ["morl_tau0.3_drop.npz"]
    for bad, message in ((["c9"], "^variant: must be one of c2, c3.6, q0_0, drop, got 'c9'$"),
                         ([], "^variant: must name at least one variant of the set")):
        with pytest.raises(ValueError, match=message):
            reproduce_extension("open_choices", "book", out=tmp_path / "other", cache=tmp_path / "cache2",
                                variants=bad)
    assert not (tmp_path / "other").exists() and not (tmp_path / "cache2").exists()
    assert main(["reproduce", "--variant", "c2", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err == "lagpair: error: --variant: needs --extension (a set of studies whose variants it names)\n"


# -- a worker of other code that joins after the check ---------------------------------------------------------
def _start_other_code_worker(address: str, folder: Path) -> subprocess.Popen:
    """A Dask worker process on 127.0.0.1 that imports a copy of lagpair with one byte more (a newline at the end
    of conventions.py): the same numbers, another code digest."""
    import lagpair

    copy = folder / "other-code"
    shutil.copytree(Path(lagpair.__file__).parent, copy / "lagpair")
    target = copy / "lagpair" / "conventions.py"
    target.write_bytes(target.read_bytes() + b"\n")
    env = {**os.environ, "PYTHONPATH": str(copy)}
    log = open(folder / "other-code.log", "wb")
    return subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                             "--no-nanny", "--host", "127.0.0.1", "--name", "other-code", "--no-dashboard"],
                            env=env, stdout=log, stderr=subprocess.STDOUT, cwd=folder)


def _address_of(client, name: str) -> str:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        for address, info in client.scheduler_info()["workers"].items():
            if info.get("name") == name:
                return address
        time.sleep(0.1)
    pytest.fail(f"worker {name} did not join")


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.mark.cluster
def test_a_worker_of_other_code_that_joins_after_the_check_is_refused_and_nothing_it_computed_is_stored(
        tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    from lagpair._runtime import tasks
    from lagpair._runtime.codeid import code_digest

    gate, mine = tmp_path / "gate", code_digest()

    def task(i, mine, gate):
        # the worker of this code computes the first task, then holds its one thread until released: every task
        # left is the other worker's
        from lagpair._runtime.codeid import code_digest

        if i > 0 and code_digest() == mine:
            deadline = time.monotonic() + 120
            while not os.path.exists(gate) and time.monotonic() < deadline:
                time.sleep(0.05)
        return {"x": np.full(3, float(i))}

    store = _store(tmp_path / "c")
    saved, procs = [], []
    save = tasks.TaskStore.save

    def save_then_start_a_worker(self, key, result):
        save(self, key, result)
        saved.append(key)
        if len(saved) == 1:  # the first task is stored: a worker of other code joins now, after the check
            procs.append(_start_other_code_worker(cluster.scheduler_address, tmp_path))

    monkeypatch.setattr(tasks.TaskStore, "save", save_then_start_a_worker)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        try:
            with pytest.raises(ValueError) as err:
                tasks.run_tasks(task, {f"t{i:02d}": (i, mine, str(gate)) for i in range(8)}, store,
                                scheduler=client)
            other = _address_of(client, "other-code")
        finally:
            gate.touch()
            for proc in procs:
                _stop(proc)
    message = str(err.value)
    assert "\n" not in message and message.startswith(
        f"scheduler: must have workers running this code, but worker {other} computed task t")
    assert f"with code digest {code_digest(tmp_path / 'other-code' / 'lagpair')[:16]} instead of {mine[:16]}" \
        in message
    refused = message.split("computed task ")[1].split()[0]
    assert saved == ["t00"] and refused != "t00"
    files = sorted(p.stem for p in store.tasks.glob("*.npz"))
    assert files == ["t00"] and np.array_equal(_store(tmp_path / "c")["t00"]["x"], np.zeros(3))


@pytest.mark.cluster
def test_the_study_command_fails_naming_a_worker_of_other_code_that_joins_late_and_stores_nothing_of_it(
        tmp_path, monkeypatch, capsys):
    from distributed import Client, LocalCluster

    from lagpair.__main__ import main
    from lagpair._runtime import tasks
    from lagpair._runtime.codeid import code_digest

    gate, saved, procs = tmp_path / "gate", [], []
    save = tasks.TaskStore.save

    def hold(gate):  # the worker of this code, held once the first task is stored: the tasks left go elsewhere
        deadline = time.monotonic() + 120
        while not os.path.exists(gate) and time.monotonic() < deadline:
            time.sleep(0.05)

    def save_then_start_a_worker(self, key, result):
        save(self, key, result)
        saved.append(key)
        if len(saved) == 1:
            good = list(client.scheduler_info()["workers"])
            held.append(client.submit(hold, str(gate), workers=good, priority=10**9, pure=False))
            procs.append(_start_other_code_worker(cluster.scheduler_address, tmp_path))

    held = []
    monkeypatch.setattr(tasks.TaskStore, "save", save_then_start_a_worker)
    out, cache = tmp_path / "s.npz", tmp_path / "c"
    argv = ["study", "--out", str(out), "--cache", str(cache), "--episodes", "600", "--seeds", "6", "--validate",
            "256", "--betas", "0", "0.3", "--jobs", "1", "--no-timings"]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        try:
            capsys.readouterr()
            status = main(argv + ["--scheduler", cluster.scheduler_address])
            other = _address_of(client, "other-code")
        finally:
            gate.touch()
            for proc in procs:
                _stop(proc)
    lines = capsys.readouterr().err.splitlines()
    assert status == 2 and len(lines) == 1, lines
    assert lines[0].startswith("lagpair: error: --scheduler: must have workers running this code, but worker "
                               f"{other} ") and code_digest()[:16] in lines[0]
    assert not out.exists()
    stored = sorted(p.stem for p in (cache / "tasks").glob("*.npz"))
    assert stored == sorted(saved) and stored  # every stored task passed the check of its code
    if "computed task " in lines[0]:  # refused with its result (else by the check of the next stage)
        assert lines[0].split("computed task ")[1].split()[0] not in stored
    monkeypatch.setattr(tasks.TaskStore, "save", save)
    assert main(argv) == 0  # the same command without the cluster: the tasks left, computed here
    reference = tmp_path / "ref.npz"
    assert main([*argv[:2], str(reference), "--cache", str(tmp_path / "ref"), *argv[5:]]) == 0
    _assert_same_file(out, reference)
