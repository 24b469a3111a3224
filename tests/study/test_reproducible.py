"""``python -m lagpair reproduce`` gives the same bytes, keeps an account of its runs and refuses before computing.

The command line runs in subprocesses (real SIGKILL and SIGTERM) on a scale made small -- 2 runs of 40
episodes at one beta, 256 validation flows, the taus 0.3 and 1 (and the heuristics at 0.5) -- by a few lines
that change lagpair.study.config.SCALES["book"] and the tau grids before calling ``lagpair.__main__.main``.
The same lines can stop the run at a chosen point (after its first finished task, or inside the write of
an output file) so that a signal falls where the test says, however fast the machine; and they replace the
machine-speed benchmark by a stub that says on stderr that it ran.
"""
import json
import os
import select
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from lagpair import __main__ as cli
from lagpair._runtime.fileio import temporary_owner
from lagpair.study.reproduce import RUN_LOG, RunLog, extension_configs, reproduce_extension

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
TIMEOUT = 600

HARNESS = r"""
import sys, time
from functools import partial
import lagpair.study.config as config
import lagpair.study.reproduce as rp
import lagpair.study.result as result
config.SCALES["book"] = partial(config.StudyConfig, episodes=40, seeds=2, validate=256, betas=(0.0,))
rp.TAU_GRID, rp.HEURISTIC_TAUS = (0.3, 1.0), (0.3, 0.5, 1.0)

def speed():
    print("machine speed measured", file=sys.stderr, flush=True)
    return 50.0

rp.machine_speed = speed

def pause():
    print("paused", flush=True)
    time.sleep(600)

if sys.argv[1] == "task":  # stop after the first finished task is stored and logged
    task = rp.RunLog.task
    rp.RunLog.task = lambda self, key: (task(self, key), pause())
elif sys.argv[1] == "write":  # stop inside the write of the first output file, its temporary half written
    write_file = result.atomic_write
    result.atomic_write = lambda path, write: write_file(path, lambda f: (write(f), f.flush(), pause()))
from lagpair.__main__ import main
sys.exit(main(sys.argv[2:]))
"""


def _argv(out, cache, *extra, timed=False):
    return ["reproduce", "--out", str(out), "--cache", str(cache), "--jobs", "1", *extra,
            *(() if timed else ("--no-timings",))]


def run(argv, stop="none", prefix=()):
    """The finished subprocess of ``reproduce`` with ``argv``."""
    proc = subprocess.run([*prefix, sys.executable, "-c", HARNESS, stop, *argv], env=ENV, capture_output=True,
                          text=True, timeout=TIMEOUT)
    return proc


def run_until_paused(argv, stop):
    """A running subprocess of ``reproduce``, stopped at ``stop`` ("task" or "write")."""
    proc = subprocess.Popen([sys.executable, "-c", HARNESS, stop, *argv], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], TIMEOUT)
    line = proc.stdout.readline() if ready else ""
    if line.strip() != "paused":
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"the run did not reach its pause: {line!r} {err}")
    return proc


def files(folder) -> dict:
    """{relative path: bytes} of every file under ``folder``."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(Path(folder).rglob("*")) if p.is_file()}


def metas(folder) -> list:
    """The JSON meta of every .npz under ``folder``."""
    out = []
    for p in sorted(Path(folder).rglob("*.npz")):
        with np.load(p) as z:
            out.append(json.loads(str(z["meta"][()])))
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """(the output folder, the cache) of one uninterrupted run with --no-timings."""
    root = tmp_path_factory.mktemp("reference")
    proc = run(_argv(root / "out", root / "cache"))
    assert proc.returncode == 0, proc.stderr
    return root / "out", root / "cache"


@pytest.mark.subprocess
def test_the_same_command_gives_the_same_bytes(reference, tmp_path):
    out, cache = reference
    want = files(out)
    assert sorted(want) == ["heuristics.npz", "morl_tau0.3.npz", "morl_tau1.npz"]
    proc = run(_argv(tmp_path / "out", tmp_path / "cache"))
    assert proc.returncode == 0, proc.stderr
    assert files(tmp_path / "out") == want
    # nothing that differs between runs or machines: no date, wall time, run count, speed, command or path
    for meta in metas(out):
        assert meta.get("provenance", {}) == {} and meta.get("timings", {}) == {}
        assert str(tmp_path.parent) not in json.dumps(meta)
    # zip members of fixed dates
    with zipfile.ZipFile(out / "morl_tau0.3.npz") as z:
        assert {info.date_time for info in z.infolist()} == {(1980, 1, 1, 0, 0, 0)}
    # no benchmark under --no-timings; the run is in the cache's run log
    assert "machine speed" not in proc.stderr
    account = RunLog(tmp_path / "cache").account()
    assert account["runs"] == 1 and account["runs_s"][0] > 0


@pytest.mark.subprocess
@pytest.mark.parametrize("signum, timed", [(signal.SIGKILL, False), (signal.SIGTERM, False),
                                           (signal.SIGKILL, True)])
def test_a_run_killed_and_resumed_gives_the_same_bytes_and_counts_both_runs(reference, tmp_path, signum, timed):
    out, cache = tmp_path / "out", tmp_path / "cache"
    proc = run_until_paused(_argv(out, cache, timed=timed), "task")
    assert (cache / "tasks" / "learn-0000.npz").is_file()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == (-signal.SIGKILL if signum == signal.SIGKILL else 143), err
    assert not out.exists() or not any(out.iterdir())
    killed = RunLog(cache).account()
    assert killed["runs"] == 1 and killed["runs_s"][0] > 0
    resumed = run(_argv(out, cache, timed=timed))
    assert resumed.returncode == 0, resumed.stderr
    account = RunLog(cache).account()
    assert account["runs"] == 2 and all(s > 0 for s in account["runs_s"]), account
    assert account["runs_s"][0] == killed["runs_s"][0]
    lines = [json.loads(line) for line in (cache / RUN_LOG).read_text().splitlines()]
    ends = [e["status"] for e in lines if e["event"] == "end"]
    assert ends == (["done"] if signum == signal.SIGKILL else ["interrupted", "done"])
    if not timed:
        assert files(out) == files(reference[0])
        return
    # with the timings: every file sums both runs, and the arrays are those of the uninterrupted run
    for meta in metas(out):
        p = meta["provenance"]
        assert p["runs"] == 2 and p["wall_s"] == account["wall_s"] and p["learning_episode_us"] == 50.0
        assert p["date"] and p["this_run_s"] <= p["wall_s"]
    for name in ("morl_tau0.3.npz", "heuristics.npz"):
        with np.load(out / name) as got, np.load(reference[0] / name) as want:
            assert set(got.files) == set(want.files)
            assert all(np.array_equal(got[k], want[k]) for k in got.files if k != "meta")


@pytest.mark.subprocess
def test_a_temporary_left_by_a_kill_inside_a_write_is_removed_by_the_next_run(reference, tmp_path):
    out, cache = tmp_path / "out", tmp_path / "cache"
    proc = run_until_paused(_argv(out, cache), "write")
    proc.kill()
    proc.communicate(timeout=TIMEOUT)
    left = [p for p in out.iterdir() if p.name.endswith(".tmp")]
    assert len(left) == 1 and left[0].name.startswith(".morl_tau0.3.npz~") and temporary_owner(left[0].name)
    resumed = run(_argv(out, cache))
    assert resumed.returncode == 0, resumed.stderr
    assert files(out) == files(reference[0])  # the temporary is gone, the files are those of one run


@pytest.mark.subprocess
def test_a_temporary_left_by_a_kill_inside_the_write_of_a_study_is_removed_by_the_next_write(tmp_path):
    argv = ["study", "--episodes", "40", "--seeds", "2", "--validate", "256", "--betas", "0", "--jobs", "1",
            "--out", str(tmp_path / "s.npz"), "--no-timings"]
    proc = run_until_paused(argv, "write")
    proc.kill()
    proc.communicate(timeout=TIMEOUT)
    assert [temporary_owner(p.name) is not None for p in tmp_path.glob("*.tmp")] == [True]
    again = run(argv)
    assert again.returncode == 0, again.stderr
    assert not list(tmp_path.glob("*.tmp")) and (tmp_path / "s.npz").is_file()


@pytest.mark.subprocess
def test_an_extension_whose_last_cache_is_refused_computes_nothing(tmp_path):
    out, cache = tmp_path / "out", tmp_path / "cache"
    last = list(extension_configs("open_choices", "book"))[-1]
    (cache / "open_choices" / last).mkdir(parents=True)
    (cache / "open_choices" / last / "config.json").write_text('{"format": 2, "config": {"tau": 9}}')
    proc = run(_argv(out, cache, "--extension", "open_choices", timed=True))
    assert proc.returncode == 2
    assert proc.stderr.startswith("lagpair: error: --cache: holds the tasks of another configuration")
    assert len(proc.stderr.splitlines()) == 1, proc.stderr  # and no benchmark ran
    assert not list(cache.rglob("*.npz")) and not list(cache.rglob(RUN_LOG)) and not out.exists()
    assert [p.name for p in (cache / "open_choices").iterdir()] == [last]  # no other variant's folder made


def _limit_fits(configs, limit, monkeypatch) -> bool:
    from lagpair.study.protocol import check_pass_memory, check_study_memory

    monkeypatch.setenv("LAGPAIR_MEMORY_LIMIT", str(limit))
    try:
        for c in configs:
            check_study_memory(c)
        check_pass_memory(configs)
    except ValueError:
        return False
    return True


def _need(configs, monkeypatch) -> int:
    """The smallest memory limit (bytes) under which the studies of ``configs`` are accepted."""
    low, high = 1, 1 << 44
    while low < high:
        mid = (low + high) // 2
        low, high = (low, mid) if _limit_fits(configs, mid, monkeypatch) else (mid + 1, high)
    return low


def test_an_extension_whose_last_variant_does_not_fit_is_refused_before_any_check_of_speed(tmp_path, monkeypatch,
                                                                                              capsys):
    variants = extension_configs("observations", "book", jobs=1)
    needs = {v: _need(configs, monkeypatch) for v, configs in variants.items()}
    *first, last = variants
    assert needs[last] > max(needs[v] for v in first)  # the 240 states of the last learn twice as long
    monkeypatch.setenv("LAGPAIR_MEMORY_LIMIT", str(max(needs[v] for v in first)))
    speeds = []
    monkeypatch.setattr("lagpair.study.reproduce.machine_speed", lambda: speeds.append(1) or 50.0)
    code = cli.main(["reproduce", "--extension", "observations", "--out", str(tmp_path / "out"), "--cache",
                     str(tmp_path / "cache"), "--jobs", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"lagpair: error: --extension: variant {last!r} of observations"), err
    assert "fewer episodes" not in err and "LAGPAIR_MEMORY_LIMIT" in err and len(err.splitlines()) == 1
    assert speeds == [] and not (tmp_path / "cache").exists() and not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match=rf"^extension: variant '{last}' of observations"):
        reproduce_extension("observations", "book", out=tmp_path / "out", cache=tmp_path / "cache", jobs=1,
                            measure_speed=True)


@pytest.mark.subprocess
def test_a_read_only_complete_cache_is_read_without_writing(reference, tmp_path, read_only):
    out, cache = reference
    before = files(cache)
    argv = _argv(tmp_path / "out", cache)
    prefix = read_only(cache)
    proc = run(argv, prefix=prefix)
    if os.geteuid() == 0 and "mount" in proc.stderr and proc.returncode != 0:
        pytest.skip(f"no mount namespace here: {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr
    assert files(tmp_path / "out") == files(out) and files(cache) == before


@pytest.mark.subprocess
def test_an_unusable_run_log_is_one_line_before_any_task(tmp_path):
    cache = tmp_path / "cache"
    (cache / RUN_LOG).mkdir(parents=True)  # a folder where the log belongs: even root cannot append to it
    proc = run(_argv(tmp_path / "out", cache))
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith(f"lagpair: error: --cache: must hold a readable run log {RUN_LOG}")
    assert not list(cache.rglob("*.npz"))


# -- the run log itself ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("text", ["[\n", '{"run": "a", "event": "start", "t": -1}\n', '{"run": "a", "t": 0}\n',
                                  '{"run": 3, "event": "start", "t": 0}\n', '{"run": "a", "event": "task", "t": 1}\n',
                                  "[" * 200 + "]" * 200 + "\n", '{"run": "a", "event": "end", "t": 1e999}\n'])
def test_a_damaged_run_log_is_one_line(tmp_path, text):
    (tmp_path / RUN_LOG).write_text(text)
    with pytest.raises(ValueError, match=rf"^cache: must hold a readable run log {RUN_LOG} \(line 1 "):
        RunLog(tmp_path)


def test_the_wall_time_adds_over_the_runs_and_a_line_cut_by_a_kill_is_skipped(tmp_path):
    first = RunLog(tmp_path)
    first.start({"command": "a"})
    first.task("learn-0000")
    first.end("done", 1.0, 0.5)
    with open(tmp_path / RUN_LOG, "a") as f:  # a killed run: its start and a task, then a line cut short
        f.write('{"run": "k", "event": "start", "t": 0}\n{"run": "k", "event": "task", "key": "learn-0001", '
                '"t": 12.5}\n{"run": "k", "event": "task", "key": "sel')
    second = RunLog(tmp_path)
    assert [r["s"] for r in second.earlier][1] == 12.5
    account = second.account()
    assert account["runs"] == 2 and account["runs_s"][1] == 12.5 and account["wall_s"] >= 12.5
    assert account["learning_s"] >= 12.5  # killed while learning: all its time is learning time
    second.start({"command": "a"})
    assert second.account()["runs"] == 3
