"""lagpair.analyses.decision_time: the improvement map, the gains over tau as estimates, hypervolumes and the bend,
and the stored replay of the grid."""
from pathlib import Path

import numpy as np
import pytest

from lagpair.analyses import decision_time as dtime
from lagpair.study.config import StudyConfig
from lagpair.control.pareto import hypervolume_2d, hypervolume_stderr, nondominated
from lagpair.study.protocol import run_study

PAPER = Path(__file__).resolve().parents[2] / "book" / "data" / "paper"
#: The committed replay against the committed studies: made by one CPU model, they agree bit for bit up to the
#: order of the sums; across CPU models the last bits of sin, cos and exp differ (2.5e-10 measured for a mean,
#: book/data/paper/README.md), so means agree to 1e-8, 10^5 times below their standard errors (1e-3).
MACHINE_ROUNDOFF = 1e-8


@pytest.fixture(scope="module")
def grid():
    return {tau: run_study(StudyConfig(tau=tau, betas=(0.0, 0.3, 1.0), episodes=300, seeds=2, validate=600, jobs=1))
            for tau in (0.3, 1.0)}


def test_improvement_is_the_studies_paired_difference(grid):
    imp = dtime.improvement(grid)
    assert imp["taus"].tolist() == [0.3, 1.0] and imp["diff"].shape == (2, 3)
    for i, tau in enumerate(imp["taus"]):
        st = grid[tau]
        for b in range(3):
            d = st.best_minus(b, st.best_heuristic(b))
            assert imp["diff"][i, b] == d["R_tot"] and imp["stderr"][i, b] == d["R_tot_stderr"]
    g = dtime.gains(grid, draws=200)
    assert g["lyapunov_time"] == pytest.approx(1 / g["lambda"]) and 1.0 < g["lambda"] < 2.0
    assert g["tau_lambda"] == pytest.approx([t * g["lambda"] for t in g["taus"]])
    for i, tau in enumerate(g["taus"]):
        st, e = grid[tau], g["estimates"][i]
        b = int(np.flatnonzero(st.betas == g["betas"][i])[0])
        # the beta is the one that gains most on the selection flows, the answer read on the test flows
        sel = [st.selection.minus_heuristics[j, st.best_heuristic(j)] for j in range(3)]
        assert b == int(np.argmax(sel)) and e.value == imp["diff"][i, b] and e.flow_stderr == imp["stderr"][i, b]
        assert e.family == 2 and e.stderr >= e.flow_stderr
        fam = g["families"][i]
        assert g["losing"][i] == [float(x) for x, f in zip(st.betas, fam) if f.high < 0]
        assert all(f.family == 3 for f in fam)
    assert "tau lambda" in str(dtime.gains_table(g))


def test_bend_of_straight_concave_and_convex_fronts():
    x = np.linspace(-3, 0, 7)
    line = np.stack([-1.4 - 0.3 * x, x], axis=1)  # (R_lambda, R_E)
    assert dtime.bend(line) == pytest.approx(0.0, abs=1e-12)
    bulge = line.copy()
    bulge[1:-1, 0] += 0.05
    dip = line.copy()
    dip[1:-1, 0] -= 0.05
    chord = abs(line[0, 0] - line[-1, 0])
    assert dtime.bend(bulge) == pytest.approx(0.05 / chord) and dtime.bend(dip) == pytest.approx(-0.05 / chord)
    assert dtime.bend(line[::-1]) == pytest.approx(0.0, abs=1e-12)  # the order of the rows does not matter
    with pytest.raises(ValueError, match="^front: must be an array of at least 2 points"):
        dtime.bend(line[:1])


def test_hypervolumes_means_and_batches(grid):
    hv = dtime.hypervolumes(grid, n_batches=4)
    for i, tau in enumerate(hv["taus"]):
        st = grid[tau]
        # the replayed flows are the study's test flows: the same means, to round-off
        assert hv["heuristics"][i] == pytest.approx(hypervolume_2d(st.test.heuristic_mean, dtime.REFERENCE), abs=1e-12)
        pts = np.vstack([st.test.heuristic_mean, st.test.mean[st.best_run, np.arange(st.betas.size)]])
        assert hv["with_learned"][i] == pytest.approx(hypervolume_2d(pts, dtime.REFERENCE), abs=1e-12)
        assert hv["gain"][i] >= 0 and hv["gain_stderr"][i] >= 0 and hv["heuristics_stderr"][i] > 0
    with pytest.raises(ValueError, match="^n_batches"):
        dtime.hypervolumes(grid, n_batches=1)


def test_bad_input():
    with pytest.raises(ValueError, match="^grid: must be a non-empty dict"):
        dtime.improvement({})
    with pytest.raises(ValueError, match="^folder: must hold morl_tau0.3.npz"):
        dtime.load_grid("/nonexistent", (0.3,))


def test_figures(grid):
    import matplotlib

    matplotlib.use("Agg")
    from lagpair.plots import decision_time as plots

    for fig in (plots.improvement_map_figure(grid, lyapunov_time=0.7), plots.improvement_curves_figure(grid),
                plots.hypervolume_figure(grid), plots.fronts_figure(grid), plots.bend_figure(grid)):
        assert fig.axes


def test_gains_across_taus_are_the_studies_gains_paired_across_tau(grid):
    out = dtime.gains_across_taus(grid, 0)
    imp = dtime.improvement(grid)
    assert np.allclose(out["gain"], imp["diff"][:, 0], rtol=0, atol=1e-12)
    assert np.allclose(out["stderr"], imp["stderr"][:, 0], rtol=1e-9)
    assert np.allclose(np.diag(out["diff"]), 0) and np.allclose(out["diff"], -out["diff"].T)
    i, j = 0, 1
    assert out["diff"][i, j] == pytest.approx(out["gain"][i] - out["gain"][j], abs=1e-12)
    with pytest.raises(ValueError, match="^beta_index: must be an integer in"):
        dtime.gains_across_taus(grid, 9)


def test_same_best_table(grid):
    st = grid[0.3]
    assert dtime.same_best_table(st, st, 0.3)
    other = grid[1.0]
    b = 1
    assert dtime.same_best_table(st, other, 0.3) == bool(np.array_equal(st.best_policies[b], other.best_policies[b]))
    with pytest.raises(ValueError, match="beta"):
        dtime.same_best_table(st, other, 0.7)


def _per_flow(grid):
    """The per-flow rewards of every tau's 81 heuristics and best learned policies on all the test flows, in one
    call (the reference the replay's chunked calls and moments must reproduce)."""
    from lagpair.extensions import evaluate_taus
    from lagpair.study.validation import heuristics_for

    taus = sorted(grid)
    pols = [np.vstack([heuristics_for(grid[t].params), grid[t].best_policies]) for t in taus]
    first = grid[taus[0]]
    return evaluate_taus(pols, [grid[t].params for t in taus], n_flows=first.test.n, seed=first.seed,
                         stream="test")


def test_the_replay_gives_the_per_flow_results(grid, tmp_path, monkeypatch):
    monkeypatch.setattr(dtime, "_REPLAY_CHUNK", 256)  # several calls of whole blocks, and a batch across two
    stats = dtime.replay(grid, n_batches=4)
    evs = _per_flow(grid)
    H, B = 81, 3
    hv = dtime.hypervolumes(stats, n_batches=4)
    for i, (tau, ev) in enumerate(zip(sorted(grid), evs)):
        # the hypervolumes of the per-flow values, with the batch convention of pareto.hypervolume_stderr
        want_h = hypervolume_stderr(ev.R_lambda[:H], ev.R_E[:H], dtime.REFERENCE, 4)
        want_a = hypervolume_stderr(ev.R_lambda, ev.R_E, dtime.REFERENCE, 4)
        assert hv["heuristics"][i] == pytest.approx(want_h[0], abs=1e-12)
        assert hv["heuristics_stderr"][i] == pytest.approx(want_h[1], abs=1e-12)
        assert hv["with_learned"][i] == pytest.approx(want_a[0], abs=1e-12)
        assert hv["with_learned_stderr"][i] == pytest.approx(want_a[1], abs=1e-12)
        assert hv["gain_stderr"][i] == pytest.approx(np.std(want_a[2] - want_h[2], ddof=1) / 2, abs=1e-12)
        # the heuristics dropped are dominated in every batch and over all the flows
        np.testing.assert_allclose(stats.means[i][:, 0], np.r_[ev.R_lambda[stats.heuristic_rows[i]].mean(axis=1),
                                                             ev.R_lambda[H:].mean(axis=1)], rtol=0, atol=1e-13)
        assert stats.heuristic_rows[i].size < H
        for b in range(B):
            st = grid[tau]
            assert stats.best_heuristic[i, b] == st.best_heuristic(b)
    for b in range(B):
        # the per-flow gains of every tau at beta b, paired across the taus
        beta = float(stats.betas[b])
        g = np.stack([ev.R_tot(beta)[H + b] - ev.R_tot(beta)[stats.best_heuristic[i, b]]
                      for i, ev in enumerate(evs)])
        d = g[:, None, :] - g[None, :, :]
        out = dtime.gains_across_taus(stats, b)
        n = g.shape[1]
        np.testing.assert_allclose(out["gain"], g.mean(axis=1), rtol=0, atol=1e-13)
        np.testing.assert_allclose(out["stderr"], g.std(axis=1, ddof=1) / np.sqrt(n), rtol=1e-9)
        np.testing.assert_allclose(out["diff"], d.mean(axis=2), rtol=0, atol=1e-13)
        np.testing.assert_allclose(out["diff_stderr"], d.std(axis=2, ddof=1) / np.sqrt(n), rtol=1e-9,
                                   atol=1e-13)
    # the studies and their replay give the very same dicts, and so does the replay read back from its file
    back = dtime.GridReplay.load(stats.save(tmp_path / "replay.npz"))
    assert back.provenance == stats.provenance and back.n_flows == stats.n_flows
    for a, b in ((dtime.hypervolumes(grid, n_batches=4), hv), (dtime.hypervolumes(back, n_batches=4), hv),
                 (dtime.gains_across_taus(grid, 1), dtime.gains_across_taus(stats, 1)),
                 (dtime.gains_across_taus(back, 1), dtime.gains_across_taus(stats, 1))):
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="^n_batches: must be the replay's own 4 batches"):
        dtime.hypervolumes(stats, n_batches=8)
    with pytest.raises(ValueError, match="^n_flows: must be None or the replay's own"):
        dtime.gains_across_taus(stats, 0, n_flows=100)
    with pytest.raises(ValueError, match="^n_batches: must be an integer in"):
        dtime.replay(grid, n_batches=0)
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match="^grid replay .*meta"):
        dtime.GridReplay.load(tmp_path / "other.npz")


def test_the_committed_replay_holds_the_committed_studies():
    """Cheap: the stored replay's means against the studies' own test moments (no flow is played again), to the
    round-off of another CPU model."""
    from lagpair.study.config import TAU_GRID

    stats = dtime.GridReplay.load(PAPER / dtime.REPLAY_FILE)
    grid = dtime.load_grid(PAPER, TAU_GRID)
    assert stats.taus.tolist() == sorted(grid) and stats.batch_sizes.size == 8
    prov = stats.provenance
    assert prov["command"].startswith("python -m lagpair.analyses.decision_time") and prov["commit"]
    assert prov["date"] and prov["wall_s"] > 0
    for i, tau in enumerate(stats.taus):
        st = grid[float(tau)]
        B = st.betas.size
        assert np.array_equal(stats.betas, st.betas) and stats.n_flows == st.test.n and stats.seed == st.seed
        rows, n = stats.heuristic_rows[i], stats.n_flows
        # means over the batches (weighted by their sizes) and over all the flows: the studies' test means
        learned = st.test.mean[st.best_run, np.arange(B)]
        over_batches = np.einsum("k,kpc->pc", stats.batch_sizes, stats.batch_means[i]) / n
        tol = dict(rtol=0, atol=MACHINE_ROUNDOFF)
        np.testing.assert_allclose(over_batches[rows.size:], learned, **tol)
        np.testing.assert_allclose(stats.means[i][rows.size:], learned, **tol)
        np.testing.assert_allclose(stats.means[i][:rows.size], st.test.heuristic_mean[rows], **tol)
        # every heuristic of the front of the test means is kept
        assert set(nondominated(st.test.heuristic_mean).tolist()) <= set(rows.tolist())
        for b in range(B):
            d = st.best_minus(b, st.best_heuristic(b))
            assert stats.best_heuristic[i, b] == st.best_heuristic(b)
            assert stats.gain_mean[b, i] == pytest.approx(d["R_tot"], abs=MACHINE_ROUNDOFF)
            # the studies' stderr from their co-moments, the replay's from its per-flow gains: round-off
            assert np.sqrt(stats.gain_cov[b, i, i] / n) == pytest.approx(d["R_tot_stderr"], rel=1e-6)
    hv = dtime.hypervolumes(stats)
    assert hv["heuristics"] == pytest.approx([hypervolume_2d(grid[t].test.heuristic_mean, dtime.REFERENCE)
                                              for t in sorted(grid)], abs=MACHINE_ROUNDOFF)
