"""The benchmark runs and reports every figure (speed itself is measured by `lagpair bench`, not tested)."""
import json
import math

import numpy as np
import pytest

from lagpair.study import baseline_kernels, bench
from lagpair.model.params import ControlParams
from lagpair.control.policies import all_heuristics, naive, passive
from lagpair.study.config import BETAS
from lagpair.study.config import TAU_GRID
from lagpair.study.validation import TASK_FLOWS

@pytest.fixture(scope="module")
def quick():
    return bench.run_benchmarks(quick=True)


def _positive(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0


@pytest.mark.budget
def test_quick_run_has_every_key(quick):
    for key in bench.KEYS:
        assert key in quick, key
        assert _positive(quick[key]), (key, quick[key])
    for key in ("cpu_count", "tau", "betas", "sizes", "numba_version", "numpy_version", "baseline_commit", "notes"):
        assert key in quick, key
    assert quick["tau"] == 0.3
    assert quick["betas"] == list(BETAS)
    assert quick["cpu_count"] >= 1
    assert all(isinstance(n, int) and n >= 1 for n in quick["sizes"].values())
    assert _positive(quick["paper_protocol"]["learning_min"]) and _positive(quick["paper_protocol"]["validation_min"])
    json.dumps(quick, allow_nan=False)  # JSON-ready


@pytest.mark.budget  # the quick benchmark run: every kernel timed once, with the cluster schedule
def test_quick_run_simulates_the_cluster(quick):
    assert _positive(quick["task_overhead_ms"]) and 0 < quick["cluster_efficiency_100"] <= 1
    cluster = quick["cluster_schedule"]
    assert cluster["task_overhead_ms"] == quick["task_overhead_ms"]
    assert set(cluster["workers"]) == set(cluster["chunk_for_0.8"]["workers"]) == {"10", "100", "1000"}
    assert cluster["workers"]["100"]["efficiency"] == quick["cluster_efficiency_100"]
    for by_workers in (cluster["workers"], cluster["chunk_for_0.8"]["workers"]):
        for s in by_workers.values():
            assert s["makespan_s"] >= max(s["critical_path_s"], s["ideal_s"]) * (1 - 1e-12)
    assert cluster["chunk_for_0.8"]["chunk_flows"] <= cluster["chunk_flows"]
    assert isinstance(cluster["chunk_for_0.8"]["reaches_0.8"], bool)
    assert "t_learn" in cluster["formula"] and "simulate" in cluster["formula"]


@pytest.mark.budget  # the quick benchmark run: every kernel timed once, with the cluster schedule
def test_the_baseline_is_a_module_of_the_package(quick):
    assert bench.baseline_kernels is baseline_kernels
    assert baseline_kernels.__name__ == "lagpair.study.baseline_kernels"
    assert quick["baseline_commit"] == baseline_kernels.BASELINE_COMMIT
    assert len(baseline_kernels.BASELINE_COMMIT) == 40 and int(baseline_kernels.BASELINE_COMMIT, 16) >= 0
    assert _positive(quick["baseline_learning_episode_us"]) and _positive(quick["baseline_validation_flow_us"])


def test_baseline_functions_run():
    base = baseline_kernels
    params = ControlParams(tau=0.3)
    Q, R_lambda, R_E = base.baseline_learn(list(BETAS), params, 3, seed=1, run=2)
    assert Q.shape == (len(BETAS), 16, 15) and R_lambda.shape == R_E.shape == (len(BETAS), 3)
    assert np.isfinite(Q).all() and np.isfinite(R_lambda).all() and (R_E <= 0).all()
    policies = np.vstack([all_heuristics(), naive(), passive()])
    R_lambda, R_E = base.baseline_evaluate(policies, params, 3, seed=1)
    assert R_lambda.shape == R_E.shape == (83, 3)
    assert np.isfinite(R_lambda).all() and (R_E[-1] == 0).all() and (R_E[-2] < 0).all()


@pytest.mark.parametrize("dask", [True, False])
def test_the_result_from_faked_timings(monkeypatch, dask):
    # the assembly of the result, with the timings faked (fast); without the cluster extra the Dask overhead is
    # null (a note says why) and the schedule is simulated without it
    monkeypatch.setattr(bench, "learning_episodes", lambda cfg, params, base=None: {
        "learning": (1e-4, 256), "learning_1beta": (8e-5, 256), "baseline_learning": (5e-4, 256)})
    monkeypatch.setattr(bench, "validation_flows", lambda cfg, params, base=None: {
        "validation": (2e-4, 256), "validation_1policy": (1e-4, 256), "paper_validation": (1e-3, 256),
        "baseline_validation": (8e-4, 256)})
    monkeypatch.setattr(bench, "all_tau_learning", lambda cfg: {"grid_one_pass": (3e-4, 256),
                                                                "grid_per_tau": (6e-4, 256)})
    monkeypatch.setattr(bench, "reference_learning_episode", lambda cfg, params: (4e-3, 5))
    monkeypatch.setattr(bench, "parallel_scaling", lambda cfg, params, episode_s: (1.9, 512, 1.9, 1.0))
    monkeypatch.setattr(bench, "measure_task_overhead", lambda n_tasks=200: 2.0)
    monkeypatch.setattr(bench, "dask_available", lambda: dask)
    result = bench.run_benchmarks(quick=True)
    assert result["speedup_vs_baseline_learning"] == pytest.approx(5.0)
    assert result["speedup_vs_baseline_validation"] == pytest.approx(4.0)
    assert result["all_tau_learning_speedup"] == pytest.approx(2.0)
    assert result["baseline_commit"] == baseline_kernels.BASELINE_COMMIT
    assert result["speedup_vs_numpy_learning"] == pytest.approx(40.0)
    overhead_s = 2e-3 if dask else 0.0
    assert result["task_overhead_ms"] == (2.0 if dask else None)
    assert any("cluster extra" in note for note in result["notes"]) is not dask
    # the formula of the docstring, here on cpu_count processes at efficiency 0.95
    n = result["cpu_count"]
    eta = 0.95 if n >= 2 else 1.0
    expected = (math.ceil(100 / n) * 50_000 * 1e-4 + 100_000 / n * 1e-3) / eta / 60
    assert result["paper_protocol_min"] == pytest.approx(expected)
    # the cluster schedule: the formula of cluster_schedule's docstring, then on 100 workers one round of the
    # 100 learning tasks and one of the 14 validation tasks (100,000 selection + 100,000 test flows / 16,384,
    # the last of each set shorter: the work is that of 200,000 flows)
    r = sum(ControlParams(tau=tau).n_decisions for tau in TAU_GRID) / ControlParams(tau=0.3).n_decisions
    t_f = 8e-5 - (1e-4 - 8e-5) / 11
    t_g = 1e-4 - (1e-3 - 2e-4) / (1281 - 83)
    learn_s, validate_s = 50_000 * (t_f + (1e-4 - t_f) * r), TASK_FLOWS * (t_g + (1e-3 - t_g) * r)
    cluster = result["cluster_schedule"]
    assert cluster["learn_task_s"] == pytest.approx(learn_s) and cluster["validate_task_s"] == pytest.approx(validate_s)
    assert cluster["task_overhead_ms"] == result["task_overhead_ms"]
    assert cluster["validate_tasks"] == 2 * math.ceil(100_000 / TASK_FLOWS)
    ideal = (100 * learn_s + 200_000 / TASK_FLOWS * validate_s) / 100
    assert result["cluster_efficiency_100"] == pytest.approx(ideal / (learn_s + validate_s + 2 * overhead_s))
    json.dumps(result, allow_nan=False)


@pytest.mark.budget  # the quick benchmark run: every kernel timed once, with the cluster schedule
def test_main_prints_one_json_object(monkeypatch, capsys, quick):
    result = dict(quick)
    monkeypatch.setattr(bench, "run_benchmarks", lambda quick=False, progress=False: result)
    assert bench.main(["--json", "--quick"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(bench.KEYS) <= set(out)
    assert bench.main(["--quick"]) == 0
    assert "learning episode" in capsys.readouterr().out
