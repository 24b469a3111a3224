"""Sec. 3's protocol: JSON fields, reproducibility, best = argmax validated R_tot, baselines on the same flows."""
import contextlib
import io
import json

import numpy as np
import pytest

from lagpair.study.config import StudyConfig
from lagpair.control.evaluation import evaluate
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, all_heuristics, naive, passive
from lagpair.study.result import Study
from lagpair.study.protocol import learn_study, morl_study, run_study
from lagpair.study.validation import validate_policies

SMALL = dict(tau=0.3, episodes=600, seeds=3, validate=700, seed=4)


@pytest.fixture
def study(tiny_study):
    return tiny_study(StudyConfig(betas=(0.0, 0.3, 1.0), jobs=1, **SMALL))


def _learn_json(**fields) -> dict:
    """The JSON line of ``python -m lagpair learn`` with ``fields`` as options."""
    from lagpair.__main__ import main

    argv = ["learn", "--json"] + [x for k, v in fields.items() for x in (f"--{k.replace('_', '-')}", str(v))]
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main(argv) == 0
    return json.loads(buffer.getvalue())


@pytest.fixture(scope="module")
def one_beta():
    return _learn_json(beta=0.3, jobs=1, **SMALL)


def test_learn_study_json_fields(one_beta):
    out = json.loads(json.dumps(one_beta, allow_nan=False))
    for key in ("best", "runs", "naive", "passive", "best_minus_naive", "best_minus_passive", "timings"):
        assert key in out
    fields = ("policy", "R_lambda", "R_E", "R_tot", "R_tot_stderr")
    for obj in [out["best"], out["naive"], out["passive"], *out["runs"]]:
        for f in fields:
            assert f in obj
        assert len(obj["policy"]) == 16 and all(isinstance(a, int) and 0 <= a < 15 for a in obj["policy"])
    assert len(out["runs"]) == SMALL["seeds"]
    assert out["naive"]["policy"] == naive().tolist() and out["passive"]["policy"] == passive().tolist()
    assert "run" in out["best"] and 0 <= out["best"]["run"] < SMALL["seeds"]
    for key in ("best_minus_naive", "best_minus_passive"):
        assert out[key]["R_tot_stderr"] > 0


def test_best_is_argmax_of_R_tot_on_the_selection_flows(one_beta):
    totals = [r["selection_R_tot"] for r in one_beta["runs"]]
    k = int(np.argmax(totals))
    assert one_beta["best"]["run"] == k
    assert one_beta["best"]["policy"] == one_beta["runs"][k]["policy"]
    assert one_beta["best"]["R_tot"] == one_beta["runs"][k]["R_tot"]  # reported on the test flows
    bias = one_beta["selection_bias"]["learned"]
    assert bias["selection"] == max(totals) and bias["test"] == one_beta["best"]["R_tot"]


def test_figures_are_those_of_evaluate_on_the_selection_and_test_flows(one_beta):
    # naive, passive and the learned policies on the same flows 0..V-1 of (seed, "test"); chosen on "validation"
    pols = np.array([r["policy"] for r in one_beta["runs"]] + [naive(), passive()])
    beta = 0.3
    sel = evaluate(pols, n_flows=SMALL["validate"], seed=SMALL["seed"], stream="validation")
    ms, ss = sel.mean("R_tot", beta)
    ev = evaluate(pols, n_flows=SMALL["validate"], seed=SMALL["seed"], stream="test")
    m, s = ev.mean("R_tot", beta)
    for k, r in enumerate(one_beta["runs"]):
        assert r["R_tot"] == pytest.approx(m[k], rel=1e-12)
        assert r["R_tot_stderr"] == pytest.approx(s[k], rel=1e-9)
        assert r["selection_R_tot"] == pytest.approx(ms[k], rel=1e-12)
        assert r["selection_R_tot_stderr"] == pytest.approx(ss[k], rel=1e-9)
    K = len(one_beta["runs"])
    assert one_beta["naive"]["R_tot"] == pytest.approx(m[K], rel=1e-12)
    assert one_beta["passive"]["R_tot"] == pytest.approx(m[K + 1], rel=1e-12)
    k = one_beta["best"]["run"]
    d, se = ev.paired_difference(k, K, beta=beta)
    assert one_beta["best_minus_naive"]["R_tot"] == pytest.approx(d, rel=1e-9, abs=1e-12)
    assert one_beta["best_minus_naive"]["R_tot_stderr"] == pytest.approx(se, rel=1e-6)
    d, se = ev.paired_difference(k, K + 1, beta=beta)
    assert one_beta["best_minus_passive"]["R_tot_stderr"] == pytest.approx(se, rel=1e-6)


def test_reproducible_and_independent_of_n_jobs(study):
    again = morl_study(betas=[0.0, 0.3, 1.0], jobs=2, **SMALL)
    for name in Study.ARRAYS:
        assert np.array_equal(getattr(study, name), getattr(again, name)), name
    for flows in ("selection", "test"):
        for name in ("R_tot", "R_tot_stderr", "minus_heuristics", "minus_heuristics_stderr", "heuristic_M2"):
            assert np.array_equal(getattr(study.flows(flows), name), getattr(again.flows(flows), name))


def test_study_beta_independent_of_the_grid(study, one_beta):
    b = 1  # beta = 0.3
    assert study.policies[:, b].tolist() == [r["policy"] for r in one_beta["runs"]]
    assert study.best(b)["R_tot"] == pytest.approx(one_beta["best"]["R_tot"], rel=1e-12)


def test_study_best_and_heuristics(study):
    for b in range(study.betas.size):
        k = int(np.argmax(study.selection.R_tot[:, b]))
        assert study.best_run[b] == k
        assert np.array_equal(study.best_policies[b], study.policies[k, b])
    H = all_heuristics()
    assert np.array_equal(H[NAIVE_ROW], naive()) and np.array_equal(H[PASSIVE_ROW], passive())
    for flows, stream in (("selection", "validation"), ("test", "test")):
        ev = evaluate(H, n_flows=SMALL["validate"], seed=SMALL["seed"], stream=stream)
        m, s = ev.mean("R_tot", 0.3)
        hm, hs = study.heuristic_R_tot(0.3, flows=flows)
        np.testing.assert_allclose(hm, m, rtol=1e-12)
        np.testing.assert_allclose(hs, s, rtol=1e-6)
    assert study.best_heuristic(1) == int(np.argmax(study.heuristic_R_tot(0.3, flows="selection")[0]))


def test_moments_paired_differences_match_evaluate():
    pols = np.stack([naive(), passive(), all_heuristics()[40]])
    mom = validate_policies(pols, n_flows=600, seed=9)
    ev = evaluate(np.vstack([pols, all_heuristics()]), n_flows=600, seed=9)
    d, se = mom.minus_heuristics(np.array([0.0, 0.4, 1.2]))
    for p, beta in enumerate((0.0, 0.4, 1.2)):
        for q in (0, 17, 80):
            want = ev.paired_difference(p, 3 + q, beta=beta)
            assert d[p, q] == pytest.approx(want[0], abs=1e-12)
            assert se[p, q] == pytest.approx(want[1], rel=1e-6, abs=1e-12)


def test_save_load_roundtrip(study, tmp_path):
    path = study.save(tmp_path / "s.npz")
    back = Study.load(path)
    assert back.summary() == study.summary()
    assert back.config == study.config and back.curve_bin == study.curve_bin
    np.testing.assert_array_equal(back.curves, study.curves)
    with np.load(path, allow_pickle=False) as data:  # the configuration is stored as JSON, with the versions
        meta = json.loads(str(data["meta"]))
    assert meta["config"] == study.config.to_dict() and "lagpair" in meta and "format" in meta
    with pytest.raises(ValueError, match="does not exist"):
        Study.load(tmp_path / "missing.npz")


@pytest.mark.parametrize("kwargs, name", [
    ({"beta": -0.5}, "beta"),
    ({"episodes": 0}, "episodes"),
    ({"seeds": 0}, "seeds"),
    ({"validate": 1}, "validate"),
    ({"seed": -2}, "seed"),
    ({"tau": 0.305}, "tau"),
])
def test_bad_input(kwargs, name):
    args = dict(beta=0.0, episodes=10, seeds=1, validate=10, seed=0, jobs=1)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        learn_study(**args)


def test_chunked_moments_combine_exactly(monkeypatch):
    from lagpair.study import validation as scoring

    pols = np.stack([all_heuristics()[5], all_heuristics()[70]])
    whole = validate_policies(pols, n_flows=600, seed=3)
    monkeypatch.setattr(scoring, "CHUNK", 256)  # 3 chunks: 256, 256, 88 flows
    parts = validate_policies(pols, n_flows=600, seed=3, n_jobs=1)
    for name in ("mean", "M2", "h_mean", "h_M2", "cross"):
        np.testing.assert_allclose(getattr(parts, name), getattr(whole, name), rtol=1e-10, atol=1e-10)
    ev = evaluate(pols, n_flows=600, seed=3)
    m, s = ev.mean("R_tot", 0.7)
    pm, ps = parts.R_tot(0.7)
    np.testing.assert_allclose(pm, m, rtol=1e-12)
    np.testing.assert_allclose(ps, s, rtol=1e-9)
    # a constant reward has exactly zero spread: naive's R_E
    _, hs = parts.heuristic_means()
    assert hs[NAIVE_ROW, 1] < 1e-14 and hs[PASSIVE_ROW, 1] == 0.0


def test_claims_consistent_with_the_study(study):
    from lagpair.analyses.claims import _verdict, claims, claims_report

    c = claims(study)
    assert c["config"] == study.config.to_dict()
    assert c["beta0_vs_naive"]["R_tot"] == pytest.approx(study.best_minus(0, NAIVE_ROW)["R_tot"])
    for b, row in enumerate(c["vs_best_heuristic"]):
        mt, _ = study.heuristic_R_tot(study.betas[b])  # test flows; the heuristic chosen on the selection flows
        h = study.best_heuristic(b)
        assert row["R_tot"] == pytest.approx(study.test.R_tot[study.best_run[b], b] - mt[h], abs=1e-12)
    assert [r["beta"] for r in c["large_beta"]] == [1.0]
    assert c["large_beta"][0]["is_passive"] == bool(np.all(study.best_policies[2] == 0))
    assert _verdict(0.4, 0.1, 3) == "better" and _verdict(-0.4, 0.1, 3) == "worse"
    assert _verdict(0.2, 0.1, 3) == "not resolved at this scale" and _verdict(0.0, 0.0, 3) == "identical"
    report = claims_report(study)
    assert "beta = 0" in report and max(len(line) for line in report.split("\n")) <= 78


def test_results_table_has_a_row_per_beta(study):
    from lagpair.analyses.claims import results_table

    t = results_table(study)
    assert len(t.rows) == study.betas.size and len(t.header) == 7
    best = study.best(0)
    assert t.rows[0][1] == f"{best['R_tot']:+.3f} ± {best['R_tot_stderr']:.3f}"
    assert f"{study.seeds} runs" in t.caption and f"{study.test.n:,} test flows" in t.caption


def test_learn_study_carries_its_config(one_beta):
    cfg = StudyConfig.from_dict(one_beta["config"])
    assert cfg.betas == (0.3,) and cfg.episodes == SMALL["episodes"] and cfg.jobs == 1
    assert one_beta["beta"] == 0.3 and one_beta["seeds"] == SMALL["seeds"]


def test_learn_is_the_study_of_one_beta_bit_for_bit_without_a_task_store_or_git(monkeypatch):
    from lagpair._runtime import codeid
    from lagpair.study import protocol

    config = StudyConfig(betas=(0.3,), jobs=1, **{**SMALL, "episodes": 200, "validate": 600})
    whole = run_study(config)
    for name, where in (("run_tasks", protocol), ("open_store", protocol), ("provenance", protocol),
                        ("git_state", codeid)):
        monkeypatch.setattr(where, name, lambda *a, _name=name, **k: pytest.fail(f"learn called {_name}"))
    direct = learn_study(config)
    assert isinstance(direct, Study) and direct.provenance == {}
    for name in Study.ARRAYS:
        a, b = getattr(whole, name), getattr(direct, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    for flows in ("selection", "test"):
        for name in direct.selection.ARRAYS:
            a, b = getattr(whole.flows(flows), name), getattr(direct.flows(flows), name)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), (flows, name)
    assert direct.summary()["betas"] == whole.summary()["betas"]


def test_learn_runs_on_processes_with_the_same_bits():
    config = StudyConfig(betas=(1.0,), **{**SMALL, "episodes": 100, "validate": 300})
    one, two = learn_study(config.replace(jobs=1)), learn_study(config.replace(jobs=2))
    for name in Study.ARRAYS:
        assert getattr(one, name).tobytes() == getattr(two, name).tobytes(), name
    assert one.test.minus_heuristics.tobytes() == two.test.minus_heuristics.tobytes()


def test_learn_study_needs_one_beta():
    with pytest.raises(ValueError, match="betas"):
        learn_study(StudyConfig(betas=(0.0, 0.3), episodes=10, seeds=1, validate=10, jobs=1))


def test_study_reads_its_physics_from_its_config():
    st = run_study(StudyConfig(betas=(0.0,), episodes=20, seeds=1, validate=64, jobs=1, f=0.35))
    assert st.params.f == 0.35 and st.config.f == 0.35
    # naive swims with both agents all the time: R_E = -2 lam_norm, whatever f
    assert st.test.heuristic_mean[NAIVE_ROW, 1] == pytest.approx(-2 * st.config.lam_norm)
    from lagpair.analyses.claims import claims

    assert claims(st)["beta_c"] == pytest.approx(0.35 / st.config.lam_norm)


def test_selection_bias_is_the_margin_over_passive_on_the_two_sets(study):
    for b in range(study.betas.size):
        sb = study.selection_bias(b)
        sel, tst = study.best_minus(b, PASSIVE_ROW, "selection"), study.best_minus(b, PASSIVE_ROW, "test")
        assert sb["paired"]["bias"] == pytest.approx(sel["R_tot"] - tst["R_tot"], abs=1e-15)
        assert sb["paired"]["bias_stderr"] == pytest.approx(np.hypot(sel["R_tot_stderr"], tst["R_tot_stderr"]))
        # the learned value's raw difference is the paired one plus passive's offset of the two sets of flows
        assert sb["learned"]["bias"] == pytest.approx(sb["paired"]["bias"] + sb["offset"]["bias"], abs=1e-12)


def test_top_tables_counts_the_distinct_tables_and_the_runner_up_difference(study):
    from lagpair.analyses.claims import top_tables

    top = top_tables(study)
    for b in range(study.betas.size):
        tables = np.unique(study.policies[:, b], axis=0)
        assert top["distinct"][b] == len(tables)
        n = top["states_differing"][b]
        assert (n is None) == (len(tables) == 1) and (n is None or 1 <= n <= 16)
