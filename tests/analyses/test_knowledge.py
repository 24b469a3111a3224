"""lagpair.analyses.knowledge: the replay of every observation model on common test flows, the moments it keeps,
the committed file, and the claim's verdict."""
import dataclasses

import numpy as np
import pytest

from lagpair.analyses import knowledge
from lagpair.study.config import StudyConfig
from lagpair.analyses.forecast import forecast_episodes, gap_fraction
from lagpair.model.params import ControlParams
from lagpair.study.protocol import run_studies
from lagpair.control.stats import mean_stderr

TAUS = (0.3, 1.0)
OBS = ("paper", "fine", "change")


@pytest.fixture(scope="module")
def studies():
    out = {}
    for o in OBS:
        got = run_studies([StudyConfig.book(tau=t, observation=o, betas=(0.0, 0.3), seeds=2, episodes=600,
                                            validate=512, jobs=1) for t in TAUS])
        out[o] = {t: got[t] for t in TAUS}
    return out


@pytest.fixture(scope="module")
def flows(studies):
    """The per-flow values of the replay (what compare keeps as moments)."""
    return knowledge.replay(studies)


@pytest.fixture(scope="module")
def kn(studies):
    return knowledge.compare(studies)


def test_replay_is_the_studies_own_test_figures(studies, kn):
    # on all the test flows, each observation's best policy and the best heuristic are, to round-off, the
    # figures its study holds: the replay plays the same flows
    for o in OBS:
        for t in TAUS:
            st = studies[o][t]
            for b, beta in enumerate(st.betas):
                k = st.best_run[b]
                mean, se = kn.mean(o, t, beta)
                # equal to round-off: the study folds its moments chunk by chunk, the replay sums the flows at once
                assert mean == pytest.approx(st.test.R_tot[k, b], abs=1e-13)
                assert se == pytest.approx(st.test.R_tot_stderr[k, b], rel=1e-10)
    for t in TAUS:
        st = studies["paper"][t]
        for b, beta in enumerate(st.betas):
            h = st.best_heuristic(b)
            assert kn.heuristic_row[TAUS.index(t), b] == h
            assert kn.mean("heuristic", t, beta)[0] == pytest.approx(st.test.heuristic_R_tot(beta)[0][h], abs=1e-13)


def test_forecast_row_and_paired_differences(kn, flows):
    p = ControlParams(tau=1.0)
    ref = forecast_episodes(p, 0.3, n_flows=kn.n_flows, seed=kn.seed, stream="test")
    R = flows["R_tot"]
    np.testing.assert_array_equal(R[1, 1, kn.rows.index("forecast")], ref.R_tot(0.3)[0])
    assert kn.mean("forecast", 1.0, 0.3) == pytest.approx(mean_stderr(ref.R_tot(0.3)[0]), rel=1e-10)
    assert g_equal(kn.gain("fine", "paper", 1.0, 0.3), mean_stderr(R[1, 1, 1] - R[1, 1, 0]))
    g = kn.fraction("fine", 1.0, 0.3)
    assert g.heuristic == kn.heuristic_row[1, 1]
    # the forecast sees the coming interval: above the best heuristic on average at these taus
    for t in TAUS:
        for beta in kn.betas:
            gain, se = kn.gain("forecast", "heuristic", t, beta)
            assert gain > 3 * se
    assert kn.n_states == {"paper": 16, "fine": 64, "change": 64}
    assert 0.5 < kn.lyapunov_time < 1.0  # lambda of passive about 1.4


def g_equal(got, want, rel=1e-9):
    """Two (mean, stderr) equal to round-off: the mean to 1e-13, the stderr to ``rel`` (a quadratic form of the
    covariance against the sample sd of the per-flow combination)."""
    return got[0] == pytest.approx(want[0], abs=1e-13) and got[1] == pytest.approx(want[1], rel=rel)


def test_compare_keeps_the_moments_of_the_replay(kn, flows):
    """compare() on the tiny studies: every figure from the moments equals numpy on the replay's per-flow values
    (the replay plays the same flows twice, bit for bit)."""
    R = flows["R_tot"]
    direct = knowledge.Knowledge.from_flows(**flows)
    np.testing.assert_array_equal(direct.means, kn.means)
    np.testing.assert_array_equal(direct.covariance, kn.covariance)
    np.testing.assert_array_equal(direct.run_draws, kn.run_draws)
    assert kn.n_flows == R.shape[-1] and kn.rows == flows["rows"]
    for i, t in enumerate(TAUS):
        for b, beta in enumerate(kn.betas):
            for r, row in enumerate(kn.rows):
                assert g_equal(kn.mean(row, t, beta), mean_stderr(R[i, b, r]))
                for q, over in enumerate(kn.rows):
                    if q != r:
                        assert g_equal(kn.gain(row, over, t, beta), mean_stderr(R[i, b, r] - R[i, b, q]))
                h, f = kn.rows.index("heuristic"), kn.rows.index("forecast")
                got, want = kn.fraction(row, t, beta), gap_fraction(R[i, b, r], R[i, b, h], R[i, b, f])
                assert got.fraction[0] == pytest.approx(want.fraction[0], rel=1e-10, abs=1e-13)
                assert got.stderr[0] == pytest.approx(want.stderr[0], rel=1e-8, abs=1e-13)
                assert got.reach == pytest.approx(want.reach, abs=1e-13)
                assert got.gain_stderr[0] == pytest.approx(want.gain_stderr[0], rel=1e-9, abs=1e-13)


def test_moments_give_the_per_flow_figures_across_taus():
    """From correlated made-up per-flow values: the growth of a gain across taus, the claim's two estimates and
    a combination of any weights are numpy's on the per-flow combination; a combination across betas is
    refused (the covariance is over the flows of one beta)."""
    rng = np.random.Generator(np.random.PCG64(11))
    rows = ("paper", "fine") + knowledge.REFERENCE_ROWS
    T, B, V = 3, 2, 3000
    common = rng.normal(-1.0, 0.3, size=(1, B, 1, V))  # the flows, shared by every row and tau
    R = common + 0.05 * rng.standard_normal((T, B, len(rows), V))
    R[:, :, 1] += np.array([0.0, 0.01, 0.03])[:, None, None]  # "fine" gains more at the large taus
    R[:, :, rows.index("forecast")] += 0.2
    taus = np.array([0.3, 1.0, 2.0])
    kn = knowledge.Knowledge.from_flows(taus, np.array([0.0, 0.3]), rows, R, np.zeros((T, B), dtype=int),
                                        {"paper": 16, "fine": 64}, {"paper": 1, "fine": 1},
                                        {"paper": 0.0, "fine": 0.0}, 0.7, 0)
    assert kn.covariance.shape == (B, T * len(rows), T * len(rows))
    np.testing.assert_allclose(kn.covariance[1], np.cov(R[:, 1].reshape(-1, V)), rtol=1e-12, atol=1e-15)
    for b, beta in enumerate(kn.betas):
        d = R[:, b, 1] - R[:, b, 0]  # (T, V): fine - paper per flow at each tau
        growth = d[1:].mean(axis=0) - d[0]
        assert g_equal(kn.knowledge_growth("fine", beta), mean_stderr(growth))
        result = kn.claim()
        assert g_equal((result["large"]["fine"][b].value, result["large"]["fine"][b].flow_stderr),
                       mean_stderr(d[1:].mean(axis=0)))
        assert g_equal((result["growth"]["fine"][b].value, result["growth"]["fine"][b].flow_stderr),
                       mean_stderr(growth))
        w = [(0.5, "fine", 2.0, beta), (-2.0, "naive", 0.3, beta), (1.5, "forecast", 1.0, beta)]
        per_flow = 0.5 * R[2, b, 1] - 2.0 * R[0, b, rows.index("naive")] + 1.5 * R[1, b, rows.index("forecast")]
        assert g_equal(kn.combine(w), mean_stderr(per_flow))
    with pytest.raises(ValueError, match="^combination: must hold rows at one beta"):
        kn.combine([(1.0, "fine", 1.0, 0.0), (-1.0, "paper", 1.0, 0.3)])
    with pytest.raises(ValueError, match="^combination"):
        kn.combine([])


def test_a_knowledge_is_saved_and_read_back(kn, tmp_path):
    path = tmp_path / "knowledge.npz"
    kn.save(path, command="knowledge.compare(studies)")
    got = knowledge.Knowledge.load(path)
    for f in ("taus", "betas", "means", "covariance", "heuristic_row", "run_draws"):
        np.testing.assert_array_equal(getattr(got, f), getattr(kn, f))
    for f in ("rows", "n_states", "episodes", "lyapunov_time", "seed", "n_flows"):
        assert getattr(got, f) == getattr(kn, f), f
    assert got.learning_s.keys() == kn.learning_s.keys()
    assert got.gain("fine", "paper", 1.0, 0.3) == kn.gain("fine", "paper", 1.0, 0.3)
    assert got.estimate("fine", "heuristic", 0.3, 0.0) == kn.estimate("fine", "heuristic", 0.3, 0.0)
    assert got.provenance["command"] == "knowledge.compare(studies)"
    assert got.provenance["date"] and got.provenance["seconds"] >= 0 and "commit" in got.provenance
    with pytest.raises(ValueError, match="^path"):
        knowledge.Knowledge.load(tmp_path / "nothing.npz")
    np.savez(tmp_path / "other.npz", meta=np.array('{"format": 99}'))
    with pytest.raises(ValueError, match="^path: must be a file of format"):
        knowledge.Knowledge.load(tmp_path / "other.npz")


def test_tables_and_estimates(kn):
    text = str(knowledge.gains_table(kn, 0.0))
    assert "fine" in text and "forecast" in text and text.count("±") == 3 * len(TAUS)
    marked = str(knowledge.gains_table(kn, 0.0, intervals=True, lower_bounds={"fine": [1.0]}))
    assert marked.count("(lower bound)") == 1 and " to " in marked
    pays = kn.learning_gains("fine")
    assert len(pays["answers"]) == len(TAUS) and set(pays["answers"]) <= {"gains", "loses", "not resolved"}
    cells = kn.knowledge_gains("fine")
    g, s = kn.gain("fine", "paper", TAUS[0], 0.0)
    assert cells[0][0].value == g and cells[0][0].flow_stderr == s and cells[0][0].family == len(TAUS) * 2
    result = kn.claim()
    assert set(result["status"]) == {(o, b) for o in ("fine", "change") for b in (0.0, 0.3)}
    assert result["large_taus"] == [1.0]
    assert "the claim" in str(knowledge.claim_table(result))
    # a learner that has not settled at the large taus gives a lower bound and no conclusion
    none = kn.claim(settled={"fine": [0.3], "change": []})
    assert set(none["status"].values()) == {"lower bound"} and none["answer"].startswith("no conclusion")


def _synthetic(gain_small, gain_large, noise=0.01, n=4000):
    """A Knowledge whose "fine" gains over "paper" are gain_small at tau 0.3 and gain_large at tau 1."""
    rng = np.random.Generator(np.random.PCG64(5))
    rows = ("paper", "fine") + knowledge.REFERENCE_ROWS
    R = rng.normal(-1.0, 0.3, size=(2, 1, len(rows), n))
    base = R[:, :, 0].copy()
    R[0, 0, 1] = base[0, 0] + gain_small + noise * rng.standard_normal(n)
    R[1, 0, 1] = base[1, 0] + gain_large + noise * rng.standard_normal(n)
    return knowledge.Knowledge.from_flows(np.array([0.3, 1.0]), np.array([0.0]), rows, R,
                                          np.zeros((2, 1), dtype=int), {"paper": 16, "fine": 64},
                                          {"paper": 1, "fine": 1}, {"paper": 0.0, "fine": 0.0}, 0.7, 0)


@pytest.mark.parametrize("small, large, answer", [
    (0.0, 0.1, "holds"),             # gains at large tau and grows
    (0.1, 0.1, "not resolved"),      # gains, but its growth from small tau is within its interval
    (0.1, 0.05, "does not hold"),    # gains, but less than at small tau
    (-0.2, -0.05, "does not hold"),  # grows, but loses at large tau
    (0.0, 0.0001, "not resolved"),   # within the flows' resolution: cannot tell
])
def test_claim_logic(small, large, answer):
    kn = _synthetic(small, large)
    assert kn.claim()["answer"] == answer
    assert kn.claim(settled={"fine": [0.3]})["answer"].startswith("no conclusion")


def test_bad_input():
    with pytest.raises(ValueError, match="studies"):
        knowledge.compare({"fine": {}})
    with pytest.raises(ValueError, match="studies"):
        knowledge.compare([])
    kn = _synthetic(0.0, 0.0)
    with pytest.raises(ValueError, match="tau"):
        kn.mean("fine", 0.5, 0.0)
    with pytest.raises(ValueError, match="beta"):
        kn.mean("fine", 0.3, 0.2)
    with pytest.raises(ValueError, match="row"):
        kn.mean("vorticity", 0.3, 0.0)
    with pytest.raises(ValueError, match="^covariance: must have shape"):
        dataclasses.replace(kn, covariance=kn.covariance[:, :-1])
    with pytest.raises(ValueError, match="^R_tot"):
        knowledge.Knowledge.from_flows(kn.taus, kn.betas, kn.rows, np.zeros((2, 1, len(kn.rows), 1)),
                                       kn.heuristic_row, {}, {}, {}, 0.7, 0)


def test_settled_at():
    marks = [10, 20, 30, 40]
    assert knowledge.settled_at([0.5, 0.01, -0.01, 0.0], [0.01, 0.01, 0.01, 0.0], marks) == 20
    assert knowledge.settled_at([0.5, 0.3, 0.2, 0.0], [0.01, 0.01, 0.01, 0.0], marks) is None
    assert knowledge.settled_at([0.0, 0.0, 0.0, 0.0], [0.01, 0.01, 0.01, 0.0], marks) == 10
    # 95% intervals simultaneous over the 3 checkpoints compared: 2.39 stderr, not 3
    assert knowledge.settled_at([0.025, 0.0, 0.0, 0.0], [0.01, 0.01, 0.01, 0.0], marks) == 20
    assert knowledge.settled_at([0.023, 0.0, 0.0, 0.0], [0.01, 0.01, 0.01, 0.0], marks) == 10
    assert knowledge.settled_at([0.025, 0.0, 0.0, 0.0], [0.01, 0.01, 0.01, 0.0], marks, level=0.999) == 10


def test_settling_runs_chapter_6s_protocol():
    out = knowledge.settling(["paper", "fine"], ControlParams(tau=1.0), [0.0], episodes=400,
                             checkpoints=(100, 200, 400), n_flows=256)
    for o, S in (("paper", 16), ("fine", 64)):
        r = out[o]
        assert r["n_states"] == S and r["R_tot"].shape == (3, 1)
        assert r["minus_last"][-1, 0] == 0.0 and r["changed"][-1, 0] == 0
        np.testing.assert_allclose(r["minus_last"][:, 0], r["R_tot"][:, 0] - r["R_tot"][-1, 0], atol=1e-12)


def test_coarse_learners_are_rows_of_their_own(studies):
    """A coarse-coded study joins the comparison as "<observation>, coarse", after the tables; its replay is its
    own study's test figures; the labels round-trip and a key that names another learner is refused."""
    assert knowledge.learner_label("vorticity", "coarse") == "vorticity, coarse"
    assert knowledge.learner_of("vorticity, coarse") == ("vorticity", "coarse")
    assert knowledge.learner_of("fine") == ("fine", "table")
    for bad in ("paper, coarse", "tiles", "fine, tiles"):
        with pytest.raises(ValueError):
            knowledge.learner_of(bad)
    got = run_studies([StudyConfig.book(tau=t, observation="fine", coding="coarse", betas=(0.0, 0.3), seeds=2,
                                        episodes=600, validate=512, jobs=1) for t in TAUS])
    coarse = {t: got[t] for t in TAUS}
    kc = knowledge.compare({"fine, coarse": coarse, **studies})
    assert kc.observations == ("paper", "fine", "change", "fine, coarse") and kc.n_states["fine, coarse"] == 64
    for t in TAUS:
        st = coarse[t]
        for b, beta in enumerate(st.betas):
            mean, _ = kc.mean("fine, coarse", t, beta)
            assert mean == pytest.approx(st.test.R_tot[st.best_run[b], b], abs=1e-13)
    assert "coarse coding" in knowledge.models_table(kc).rows[3][2]
    assert set(kc.claim()["large"]) == {"fine", "change", "fine, coarse"}
    with pytest.raises(ValueError, match="^studies: must hold under 'fine' studies of that learner"):
        knowledge.compare({**studies, "fine": coarse})


def test_tables_by_coding(kn):
    assert knowledge.gains_table(kn, 0.3, coding="table").header == ["tau", "fine", "change", "forecast"]
    assert knowledge.gains_table(kn, 0.3, coding="coarse").header == ["tau", "forecast"]
    assert knowledge.fractions_table(kn, 0.0, coding="table").header[2:] == ["paper", "fine", "change", "naive",
                                                                           "passive"]
    with pytest.raises(ValueError, match="^coding: must be one of table, coarse"):
        knowledge.gains_table(kn, 0.3, coding="tiles")


def test_coding_table_is_the_paired_difference(studies):
    got = run_studies([StudyConfig.book(tau=t, observation="change", coding="coarse", betas=(0.0, 0.3), seeds=2,
                                        episodes=300, validate=512, jobs=1) for t in TAUS])
    kc = knowledge.compare({**studies, "change, coarse": {t: got[t] for t in TAUS}})
    tab = knowledge.coding_table(kc, 0.3)
    assert tab.header == ["tau", "change"] and len(tab.rows) == len(TAUS)
    g, s = kc.gain("change, coarse", "change", 1.0, 0.3)
    e = kc.coding_gains()[("change", 1.0, 0.3)]
    assert e.value == g and e.flow_stderr == s and tab.rows[1][1] == e.cell()


def test_every_estimate_holds_the_spread_over_the_learning_runs(studies, kn):
    from lagpair.analyses.estimates import DRAWS, best_run_draws

    st = studies["fine"][1.0]
    j = kn.observations.index("fine")
    want = best_run_draws(st.selection.R_tot, st.test.R_tot, DRAWS, seed=j)
    assert np.array_equal(kn.draws("fine", 1.0, 0.3), want[:, 1])
    assert not kn.draws("heuristic", 1.0, 0.3).any()
    e = kn.estimate("fine", "paper", 1.0, 0.3)
    g, s = kn.gain("fine", "paper", 1.0, 0.3)
    sd = np.std(kn.draws("fine", 1.0, 0.3) - kn.draws("paper", 1.0, 0.3), ddof=1)
    assert e.flow_stderr == pytest.approx(s) and e.protocol_sd == pytest.approx(sd)
    assert e.stderr == pytest.approx(np.hypot(s, sd))
    # the heuristic is fixed: a learner against it carries its own runs' spread alone
    h = kn.estimate("fine", "heuristic", 1.0, 0.3)
    assert h.protocol_sd == pytest.approx(np.std(kn.draws("fine", 1.0, 0.3), ddof=1))


def test_the_spread_over_runs_widens_the_claims_intervals():
    kn = _synthetic(0.0, 0.1)
    T, B, R = 2, 1, len(kn.rows)
    rng = np.random.Generator(np.random.PCG64(2))
    draws = np.zeros((T, B, R, 4000))
    draws[:, :, 1] = 0.05 * rng.standard_normal((4000,))  # one resample for both taus of "fine"
    wide = dataclasses.replace(kn, run_draws=draws)
    narrow, broad = kn.claim(), wide.claim()
    assert narrow["large"]["fine"][0].protocol_sd == 0.0
    assert broad["large"]["fine"][0].protocol_sd == pytest.approx(0.05, rel=0.05)
    # the growth differences the same draws at both taus: their spread cancels
    assert broad["growth"]["fine"][0].protocol_sd == pytest.approx(0.0, abs=1e-12)


def test_settling_is_stored_and_read_back(tmp_path):
    marks = np.array([10, 20, 40])
    d = np.array([[-0.5, -0.01], [-0.001, 0.0], [0.0, 0.0]])
    sd = np.full((3, 2), 0.01)
    settle = {"fine": {"checkpoints": marks, "R_tot": d - 1.0, "stderr": sd, "minus_last": d,
                       "minus_last_stderr": sd, "changed": np.zeros((3, 2), dtype=int), "n_states": 64,
                       "settled": [20, 10]}}
    path = tmp_path / "settling.npz"
    knowledge.save_settling(path, settle, betas=[0.0, 0.3], tau=1.0, n_flows=5_000, seed=0, seconds=12.5)
    got, meta = knowledge.load_settling(path)
    assert list(got) == ["fine"] and got["fine"]["n_states"] == 64
    for k in ("checkpoints", "R_tot", "stderr", "minus_last", "minus_last_stderr", "changed"):
        assert np.array_equal(got["fine"][k], settle["fine"][k])
    assert got["fine"]["settled"] == [20, 10]  # recomputed by settled_at from the stored differences
    assert meta["betas"] == [0.0, 0.3] and meta["tau"] == 1.0 and meta["seconds"] == 12.5
    assert "commit" in meta["provenance"]
    with pytest.raises(ValueError, match="settle"):
        knowledge.save_settling(path, {}, betas=[0.0], tau=1.0, n_flows=5_000, seed=0)
    with pytest.raises(ValueError, match="label"):
        knowledge.save_settling(path, {"nothing": settle["fine"]}, betas=[0.0], tau=1.0, n_flows=5_000, seed=0)


def test_settle_learners_checks_its_input(studies):
    with pytest.raises(ValueError, match="learners"):
        knowledge.settle_learners({})
    with pytest.raises(ValueError, match="fractions"):
        knowledge.settle_learners(studies, fractions=(0.5, 0.75))
    with pytest.raises(ValueError, match="tau"):
        knowledge.settle_learners(studies, tau=-1.0)


def test_the_committed_settling_runs_cover_every_learner():
    from lagpair.study.reproduce import PAPER_DATA

    path = PAPER_DATA / "settling" / "settling_tau1.npz"
    settle, meta = knowledge.load_settling(path)
    learners = knowledge.load_learners(PAPER_DATA)
    assert list(settle) == list(learners)
    assert meta["tau"] == 1.0 and meta["betas"] == learners["paper"][0.3].betas.tolist()
    assert meta["seconds"] > 0 and meta["provenance"]["commit"]
    for o, r in settle.items():
        n = int(learners[o][1.0].episodes)
        want = sorted({max(1, int(n * f)) for f in knowledge.SETTLING_FRACTIONS})
        assert r["checkpoints"].tolist() == want, o
        assert r["n_states"] == learners[o][1.0].params.n_states
        assert np.all(r["minus_last"][-1] == 0.0)  # the last table minus itself


@pytest.mark.paper
def test_the_committed_knowledge_is_the_studies_own_figures():
    """book/data/paper/knowledge.npz (knowledge.compare of the committed learners) against the committed studies,
    without a replay: every learner row's mean and variance at every (tau, beta) is its study's test figure of
    its best policy, its paired gain over the best heuristic, naive and passive is the study's own paired figure
    (the heuristics lifted to its observation play as their 16-state tables), and the heuristic rows are the
    paper study's."""
    from lagpair.analyses.estimates import DRAWS, best_run_draws
    from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW
    from lagpair.study.reproduce import PAPER_DATA

    kn = knowledge.Knowledge.load(PAPER_DATA / "knowledge.npz")
    learners = knowledge.load_learners(PAPER_DATA)
    assert set(kn.observations) == set(learners)
    assert kn.provenance["command"].startswith("knowledge.compare(knowledge.load_learners(")
    assert kn.provenance["commit"] and kn.provenance["date"]
    assert (PAPER_DATA / "knowledge.npz").stat().st_size < 400_000
    paper = learners["paper"]
    for j, o in enumerate(kn.observations):
        for i, t in enumerate(kn.taus):
            st = learners[o][float(t)]
            assert kn.n_flows == st.test.n and kn.seed == st.seed
            if st.selection.R_tot.shape[0] >= 2:
                want = best_run_draws(st.selection.R_tot, st.test.R_tot, DRAWS, seed=j)
                np.testing.assert_array_equal(kn.run_draws[i, :, j], want.T)
            for b, beta in enumerate(kn.betas):
                k, h = st.best_run[b], paper[float(t)].best_heuristic(b)
                assert kn.heuristic_row[i, b] == h
                mean, se = kn.mean(o, t, beta)
                assert mean == pytest.approx(st.test.R_tot[k, b], abs=1e-12), (o, t, beta)
                assert se == pytest.approx(st.test.R_tot_stderr[k, b], rel=1e-8), (o, t, beta)
                for row, col in (("heuristic", h), ("naive", NAIVE_ROW), ("passive", PASSIVE_ROW)):
                    g = kn.gain(o, row, t, beta)
                    assert g[0] == pytest.approx(st.test.minus_heuristics[b, col], abs=1e-12), (o, row, t, beta)
                    assert g[1] == pytest.approx(st.test.minus_heuristics_stderr[b, col], rel=1e-6), (o, row, t)
    for i, t in enumerate(kn.taus):
        st = paper[float(t)]
        for b, beta in enumerate(kn.betas):
            m, s = st.test.heuristic_R_tot(beta)
            for row, col in (("heuristic", kn.heuristic_row[i, b]), ("naive", NAIVE_ROW), ("passive", PASSIVE_ROW)):
                got = kn.mean(row, t, beta)
                assert got[0] == pytest.approx(m[col], abs=1e-12) and got[1] == pytest.approx(s[col], rel=1e-8)


# -- the ladder of knowledge: "ahead" beside the 16 states, the two forecasts ---------------------------------

@pytest.mark.paper
def test_the_committed_ladder_is_the_studies_own_figures_and_the_replays_rows():
    """book/data/paper/ladder.npz against the committed studies and knowledge.npz, without a replay: the ahead
    and 16-state rows are their studies' test figures of their best policies and their paired gains over the
    best heuristic (the heuristics played under the paper's observation on the same flows); the 16-state and
    forecast rows are knowledge.npz's, bit for bit (the same flows)."""
    from lagpair.study.reproduce import PAPER_DATA

    ladder = knowledge.Knowledge.load(PAPER_DATA / "ladder.npz")
    kn = knowledge.Knowledge.load(PAPER_DATA / "knowledge.npz")
    learners = knowledge.load_ladder(PAPER_DATA)
    assert ladder.observations == ("paper", "ahead") and ladder.rows[-1] == knowledge.TWO_INTERVAL
    assert ladder.provenance["command"].startswith("knowledge.compare(knowledge.load_ladder(")
    assert (PAPER_DATA / "ladder.npz").stat().st_size < 100_000
    np.testing.assert_array_equal(ladder.taus, kn.taus)
    for t in ladder.taus:
        for b, beta in enumerate(ladder.betas):
            for row in ("paper", "heuristic", "naive", "passive", "forecast"):
                assert ladder.mean(row, t, beta) == kn.mean(row, t, beta), (row, t, beta)
            want = kn.gain("forecast", "paper", t, beta)  # the covariance summed in another order: round-off
            assert ladder.gain("forecast", "paper", t, beta) == pytest.approx(want, rel=1e-12, abs=1e-15)
            st = learners["ahead"][float(t)]
            k, h = st.best_run[b], learners["paper"][float(t)].best_heuristic(b)
            mean, se = ladder.mean("ahead", t, beta)
            assert mean == pytest.approx(st.test.R_tot[k, b], abs=1e-12), (t, beta)
            assert se == pytest.approx(st.test.R_tot_stderr[k, b], rel=1e-8), (t, beta)
            g = ladder.gain("ahead", "heuristic", t, beta)
            assert g[0] == pytest.approx(st.test.minus_heuristics[b, h], abs=1e-12), (t, beta)
            assert g[1] == pytest.approx(st.test.minus_heuristics_stderr[b, h], rel=1e-6), (t, beta)


def test_ladder_cells_follow_the_intervals_and_the_settling():
    from lagpair.study.reproduce import PAPER_DATA

    ladder = knowledge.Knowledge.load(PAPER_DATA / "ladder.npz")
    g = knowledge.ladder_gains(ladder)
    every = {o: [float(t) for t in ladder.taus] for o in ("paper", "ahead")}
    cells = knowledge.ladder_cells(ladder, every)
    for key in ("over_paper", "over_heuristic"):
        found = sorted(p for pairs in cells[key].values() for p in pairs)
        assert found == sorted((float(t), float(b)) for t in ladder.taus for b in ladder.betas)  # each once
        for status, pairs in cells[key].items():
            for t, b in pairs:
                e = g[key][list(ladder.taus).index(t)][list(ladder.betas).index(b)]
                want = {1: "gains", -1: "loses", 0: "not resolved"}[e.sign]
                assert status == want, (key, t, b)
    # "ahead" never settled: its gains over a settled 16-state learner stand (lower bounds), the rest concludes
    # nothing; with the 16 states unsettled too, nothing over them concludes
    open_ = knowledge.ladder_cells(ladder, {"paper": every["paper"]})
    for t, b in cells["over_paper"]["loses"] + cells["over_paper"]["not resolved"]:
        assert (t, b) in open_["over_paper"]["no conclusion"]
    assert open_["over_paper"]["gains"] == cells["over_paper"]["gains"]
    none = knowledge.ladder_cells(ladder, {})
    assert len(none["over_paper"]["no conclusion"]) == ladder.taus.size * ladder.betas.size
    assert none["over_heuristic"]["gains"] == cells["over_heuristic"]["gains"]
    assert knowledge.pairs_words([]) == "no $(\\tau, \\beta)$"
    assert knowledge.pairs_words([(1.0, 0.0), (2.0, 0.3)]) == "$(\\tau, \\beta)$ = (1, 0) and (2, 0.3)"
    table = knowledge.ladder_table(ladder, 0.0, lower_bounds={"ahead": [2.0]})
    assert "two-interval forecast - best heuristic" in table.header
    assert table.rows[-1][3].endswith("(lower bound)") and not table.rows[0][3].endswith("(lower bound)")
    with pytest.raises(ValueError, match="^kn"):
        knowledge.ladder_gains("not a Knowledge")


def test_the_committed_ladder_settling_covers_both_learners_at_every_tau():
    from lagpair.study.reproduce import PAPER_DATA

    learners = knowledge.load_ladder(PAPER_DATA)
    for t in (0.3, 0.5, 1.0, 2.0):
        settle, meta = knowledge.load_settling(PAPER_DATA / "settling" / f"ladder_tau{t:g}.npz")
        assert list(settle) == ["paper", "ahead"] and meta["tau"] == t and meta["n_flows"] >= 20_000
        assert meta["betas"] == learners["paper"][0.3].betas.tolist() and meta["provenance"]["commit"]
        for o, r in settle.items():
            n = int(learners[o][t].episodes)
            assert r["checkpoints"].tolist() == sorted({max(1, int(n * f)) for f in knowledge.SETTLING_FRACTIONS})
            assert r["n_states"] == 16 and np.all(r["minus_last"][-1] == 0.0)
