"""lagpair.analyses.decision_time: the improvement map, the gains over tau as estimates, hypervolumes and the bend."""

import numpy as np
import pytest

from lagpair.analyses import decision_time as dtime
from lagpair.study.config import StudyConfig
from lagpair.control.pareto import hypervolume_2d
from lagpair.study.protocol import run_study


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
