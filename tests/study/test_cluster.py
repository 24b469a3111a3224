"""lagpair.study.cluster: the list-scheduling simulation against hand-worked graphs and its bounds, the
reproduction's graph, the measured Dask overhead, the scaling figure, and the package without the cluster extra."""
import json
import math
import os
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import matplotlib
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lagpair.study import cluster as schedule
from lagpair.study.cluster import reproduction_graph, simulate

matplotlib.use("Agg")


# ---------------------------------------------------------------------------
# hand-worked graphs
# ---------------------------------------------------------------------------

def test_three_independent_tasks_on_two_workers():
    # t = 0: task 0 on worker 0 (until 3), task 1 on worker 1 (until 2); t = 2: task 2 on worker 1 (until 3)
    s = simulate([3, 2, 1], [(), (), ()], workers=2)
    assert s.makespan_s == 3 and s.critical_path_s == 3 and s.ideal_s == 3 and s.efficiency == 1
    assert s.start_s == (0, 0, 2) and s.worker == (0, 1, 1) and s.busy_s == (3, 3)


def test_overhead_is_paid_by_every_task():
    # task 0: 0 -> 3.5 on w0; task 1: 0 -> 2.5 on w1; task 2: 2.5 -> 4 on w1
    s = simulate([3, 2, 1], [(), (), ()], workers=2, overhead_s=0.5)
    assert s.makespan_s == 4 and s.critical_path_s == 3.5 and s.ideal_s == 3
    assert s.efficiency == 0.75 and s.busy_s == (3.5, 4) and s.scheduler_serial_s == 1.5


def test_diamond_waits_for_both_branches():
    # a (1) -> b (2), c (3) -> d (1): d starts at 4 on worker 0 (free since 3, the lowest free index)
    s = simulate([1, 2, 3, 1], [(), (0,), (0,), (1, 2)], workers=2)
    assert s.start_s == (0, 1, 1, 4) and s.worker == (0, 0, 1, 0)
    assert s.makespan_s == 5 == s.critical_path_s and s.ideal_s == 3.5


def test_submission_order_not_longest_first():
    # a list scheduler starts the ready task submitted first: 2, 2 in parallel, then 4 -> 6 (best order: 4)
    s = simulate([2, 2, 4], [(), (), ()], workers=2)
    assert s.makespan_s == 6 and s.start_s == (0, 0, 2)


def test_one_worker_runs_everything_in_turn():
    d = [0.5, 1.25, 2.0, 0.25]
    s = simulate(d, [(), (0,), (), (1, 2)], workers=1, overhead_s=0.1)
    assert s.makespan_s == pytest.approx(sum(d) + 4 * 0.1)
    assert s.start_s == pytest.approx((0, 0.6, 1.95, 4.05))


def test_a_chain_takes_its_critical_path_on_any_number_of_workers():
    d = [1.0, 2.0, 3.0]
    for W in (1, 2, 5):
        s = simulate(d, [(), (0,), (1,)], workers=W, overhead_s=0.5)
        assert s.makespan_s == s.critical_path_s == 7.5


def test_an_empty_graph():
    s = simulate([], [], workers=3)
    assert s.makespan_s == 0 and s.efficiency == 1 and s.busy_s == (0, 0, 0)


# ---------------------------------------------------------------------------
# the reproduction's graph
# ---------------------------------------------------------------------------

def test_reproduction_graph_shape():
    durations, deps = reproduction_graph(10.0, 3, 4.0, 2)
    assert durations == [10, 10, 10, 4, 4]
    assert deps == [(), (), (), (0, 1, 2), (0, 1, 2)]


def test_reproduction_on_as_many_workers_as_runs():
    # 100 runs on 100 workers: one round of learning, then the 14 validation tasks at once
    durations, deps = reproduction_graph(10.0, 100, 50.0, 14)
    s = simulate(durations, deps, workers=100, overhead_s=0.01)
    assert s.makespan_s == pytest.approx(10 + 50 + 2 * 0.01)
    assert s.ideal_s == pytest.approx((100 * 10 + 14 * 50) / 100)
    # 10 workers: 10 rounds of learning, then two rounds of validation (10 + 4 tasks)
    s = simulate(durations, deps, workers=10)
    assert s.makespan_s == pytest.approx(10 * 10 + 2 * 50)
    assert s.efficiency == pytest.approx(170 / 200)


def test_a_shorter_last_chunk():
    assert schedule.validation_chunks(100_000, 16_384) == [16_384] * 6 + [1_696] + [16_384] * 6 + [1_696]
    assert len(schedule.validation_chunks(100_000, 2_048)) == 98
    assert schedule.validation_chunks(4, 2) == [2, 2, 2, 2]
    durations, deps = reproduction_graph(10.0, 2, [4.0, 1.0], 2)
    assert durations == [10, 10, 4, 1] and deps == [(), (), (0, 1), (0, 1)]
    with pytest.raises(ValueError, match="^validate_s: "):
        reproduction_graph(10.0, 2, [4.0], 2)


def test_project():
    out = schedule.project(10.0, 100, 50.0, 14, 0.0, workers=(10, 100))
    assert set(out) == {10, 100}
    assert out[100]["makespan_s"] == 60 and out[100]["efficiency"] == pytest.approx(17 / 60)


# ---------------------------------------------------------------------------
# bounds on random graphs
# ---------------------------------------------------------------------------

@st.composite
def graphs(draw):
    n = draw(st.integers(0, 25))
    durations = draw(st.lists(st.floats(0, 10, allow_nan=False), min_size=n, max_size=n))
    deps = [draw(st.lists(st.integers(0, i - 1), max_size=4)) if i else [] for i in range(n)]
    return durations, deps


@settings(max_examples=150, deadline=None)
@given(graphs(), st.integers(1, 6), st.sampled_from([0.0, 0.3]))
def test_bounds_and_a_valid_schedule(graph, W, overhead):
    durations, deps = graph
    s = simulate(durations, deps, W, overhead)
    eps = 1e-9 * (1 + sum(durations) + len(durations) * overhead)
    assert s.makespan_s >= max(s.critical_path_s, s.ideal_s) - eps
    # Graham's bound on the durations as the workers see them (duration + overhead)
    assert s.makespan_s <= (sum(durations) + len(durations) * overhead) / W + s.critical_path_s + eps
    if overhead == 0:
        assert s.makespan_s <= s.ideal_s + s.critical_path_s + eps
    assert sum(s.busy_s) == pytest.approx(sum(durations) + len(durations) * overhead)
    finish = [s.start_s[i] + durations[i] + overhead for i in range(len(durations))]
    for i, before in enumerate(deps):
        assert all(s.start_s[i] >= finish[j] for j in before)
    for w in range(W):  # no worker runs two tasks at once
        spans = sorted((s.start_s[i], finish[i]) for i in range(len(durations)) if s.worker[i] == w)
        assert all(a[1] <= b[0] + eps for a, b in zip(spans, spans[1:]))


# ---------------------------------------------------------------------------
# bad input: one ValueError naming the parameter
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("args, name", [
    (([1, -1], [(), ()], 2), "durations"),
    (([1, math.nan], [(), ()], 2), "durations"),
    (([1, 2], [()], 2), "deps"),
    (([1, 2], [(), (1,)], 2), "deps"),
    (([1, 2], [(), (3,)], 2), "deps"),
    (([1, 2], [(), (-1,)], 2), "deps"),
    (([1, 2], [(), ()], 0), "workers"),
    (([1, 2], [(), ()], 2, -0.1), "overhead_s"),
])
def test_bad_input_names_the_parameter(args, name):
    with pytest.raises(ValueError, match=rf"^{name}: "):
        simulate(*args)


def test_bad_graph_sizes_name_the_parameter():
    with pytest.raises(ValueError, match="^n_learn: "):
        reproduction_graph(1.0, 0, 1.0, 2)
    with pytest.raises(ValueError, match="^validate_s: "):
        reproduction_graph(1.0, 2, -1.0, 2)
    with pytest.raises(ValueError, match="^n_tasks: "):
        schedule.measure_task_overhead(0)


# ---------------------------------------------------------------------------
# the Dask scheduler's overhead, measured
# ---------------------------------------------------------------------------

def test_task_overhead_is_measured_quietly(capfd):
    # with the dashboard's default port 8787 taken (by this socket, or already by another cluster), where a
    # default cluster warns that its HTTP server moved; any warning of this process fails the test
    with socket.socket() as taken, warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            taken.bind(("", 8787))
            taken.listen()
        except OSError:
            pass
        ms = schedule.measure_task_overhead(n_tasks=10)
    assert math.isfinite(ms) and 0 < ms < 1000
    out, err = capfd.readouterr()
    assert err == "" and out == ""


# ---------------------------------------------------------------------------
# the figure
# ---------------------------------------------------------------------------

def _cluster(chunk_fit):
    def by_workers(learn_s, validate_s, n_validate):
        return {str(W): s for W, s in schedule.project(learn_s, 100, validate_s, n_validate, 0.0).items()}
    return {"chunk_flows": 16_384, "workers": by_workers(10.0, 80.0, 14),
            "chunk_for_0.8": {"chunk_flows": chunk_fit, "workers": by_workers(10.0, 10.0, 98)}}


def test_scaling_rows_and_figure():
    from lagpair.plots.scaling import scaling_figure, scaling_rows

    cluster = _cluster(2_048)
    rows = scaling_rows(cluster)
    assert [r[:2] for r in rows] == [(16_384, 10), (16_384, 100), (16_384, 1000),
                                     (2_048, 10), (2_048, 100), (2_048, 1000)]
    assert rows[1][2] == 90 and rows[1][5] == pytest.approx((10 + 14 * 0.8) / 90)
    fig = scaling_figure(cluster)
    ax_t, ax_e = fig.axes
    assert list(ax_e.lines[0].get_ydata()) == [r[5] for r in rows[:3]]
    assert list(ax_t.lines[0].get_ydata()) == [r[2] / 60 for r in rows[:3]]
    assert len(scaling_rows(_cluster(16_384))) == 3  # one chunk: shown once
    with pytest.raises(ValueError, match="^schedule: "):
        scaling_rows({"workers": {}})


# ---------------------------------------------------------------------------
# without the cluster extra
# ---------------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[2]
#: Put on PYTHONPATH as sitecustomize: every process of the run (the loky workers too) finds no dask.
NO_DASK = """
import sys


class NoDask:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in ("dask", "distributed"):
            raise ModuleNotFoundError(f"No module named {name!r} (the test hides the cluster extra)", name=name)
        return None


sys.meta_path.insert(0, NoDask())
"""


def _without_dask(tmp_path, *args):
    hook = tmp_path / "hook"
    hook.mkdir(exist_ok=True)
    (hook / "sitecustomize.py").write_text(NO_DASK)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(hook), str(ROOT)])}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=900, env=env,
                          cwd=tmp_path)


@pytest.mark.subprocess
def test_a_local_study_runs_without_dask(tmp_path):
    hidden = _without_dask(tmp_path, "-c", "import distributed")
    assert hidden.returncode == 1 and "the test hides the cluster extra" in hidden.stderr
    # two runs on two local processes, then the validation: the whole protocol, with joblib's workers
    done = _without_dask(tmp_path, "-m", "lagpair", "study", "--out", str(tmp_path / "s.npz"), "--episodes", "20",
                         "--seeds", "2", "--validate", "64", "--betas", "0", "1", "--jobs", "2")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["out"] == str(tmp_path / "s.npz") and (tmp_path / "s.npz").is_file()
    refused = _without_dask(tmp_path, "-m", "lagpair", "study", "--out", str(tmp_path / "t.npz"), "--scheduler",
                            "tcp://127.0.0.1:8786", "--episodes", "20", "--seeds", "1", "--validate", "64")
    assert refused.returncode == 2
    assert refused.stderr == ("lagpair: error: --scheduler: needs the cluster extra, the packages dask and "
                              "distributed (pip install 'lagpair[cluster]'), got 'tcp://127.0.0.1:8786'\n")
    assert not (tmp_path / "t.tasks").exists()


@pytest.mark.subprocess
def test_the_overhead_measurement_names_the_extra_without_dask(tmp_path):
    code = ("from lagpair.study import cluster\n"
            "print(cluster.dask_available())\n"
            "try:\n"
            "    cluster.measure_task_overhead(10)\n"
            "except ValueError as err:\n"
            "    print(err)\n")
    done = _without_dask(tmp_path, "-c", code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        "False", "measure_task_overhead: needs the cluster extra, the packages dask and distributed "
                 "(pip install 'lagpair[cluster]')"]
    assert schedule.dask_available()  # this test run has it


# ---------------------------------------------------------------------------
# a study on a local Dask cluster equals the serial run
# ---------------------------------------------------------------------------

@pytest.mark.cluster
def test_a_study_on_dask_matches_the_serial_run():
    import numpy as np

    from lagpair.study.config import StudyConfig
    from lagpair.study.protocol import run_study

    small = StudyConfig.book(betas=(0.0,), episodes=40, seeds=2, validate=20, jobs=1)
    out = schedule.dask_matches_serial(small, n_workers=2)
    assert out["identical"] and out["scheduler"].startswith("tcp://127.0.0.1:")
    # a third, independent serial run: every array the same, bit for bit
    again = run_study(small)
    for name in again.ARRAYS:
        assert np.array_equal(getattr(again, name), getattr(out["on_dask"], name)), name
    assert out["serial_s"] > 0 and out["dask_s"] > 0


def test_dask_matches_serial_refuses_no_workers():
    with pytest.raises(ValueError, match="^n_workers: "):
        schedule.dask_matches_serial(None, n_workers=0)
