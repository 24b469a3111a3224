"""Smoke tests of the figures that read a Study and of the flow figures with standard errors (no pixels compared)."""
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from lagpair.study.config import StudyConfig  # noqa: E402
from lagpair.plots import flow as pf  # noqa: E402
from lagpair.plots import learning as pl  # noqa: E402
from lagpair.study.protocol import run_study  # noqa: E402


@pytest.fixture(scope="module")
def small_study():
    return run_study(StudyConfig(betas=(0.0, 0.3, 0.6), episodes=100, seeds=2, validate=128, jobs=1, f=0.5))


def test_study_figures(small_study):
    figs = [pl.front_figure(small_study), pl.front_figure(small_study, lam=1.4), pl.R_tot_vs_beta_figure(small_study),
            pl.policies_figure(small_study), pl.beta_panel_figure(small_study, 1),
            pl.study_curve_figure(small_study, 0), pl.schedules_figure()]
    # the tau -> 0 line of Fig. 5 uses the study's own f and lam_norm (f = 0.5 here, not the module's 0.7)
    line = [ln for ln in figs[1].axes[0].lines if ln.get_linestyle() == "--" and ln.get_color() == "k"][0]
    x, y = line.get_data()
    np.testing.assert_allclose(y, -1.4 - (0.5 / small_study.config.lam_norm) * x, rtol=1e-12)
    for fig in figs:
        plt.close(fig)


def test_learning_explorer(small_study, monkeypatch):
    from lagpair.plots.widgets import learning as wl

    drawn = []  # (study, beta index) of every panel the explorer draws
    monkeypatch.setattr(wl, "beta_panel_figure", lambda st, i: drawn.append((st, i)) or pl.beta_panel_figure(st, i))
    box = wl.learning_explorer(small_study)
    (tau_w, beta_w), out = box.children[0].children, box.children[1]
    # one study: its tau, fixed; a beta slider over its betas; the first beta's panel drawn at once
    assert tau_w.options == (small_study.tau,) and tau_w.disabled
    assert [label for label, _ in beta_w.options] == ["0", "0.3", "0.6"]
    assert drawn == [(small_study, 0)]
    assert len(out.outputs) == 1 and out.outputs[0]["data"]["text/plain"].endswith("with 3 Axes>")
    beta_w.value = 2
    box.redraw.now()
    assert drawn[-1] == (small_study, 2) and len(out.outputs) == 1  # the panel replaced, not appended
    with pytest.raises(ValueError, match="studies"):
        wl.learning_explorer({})
    plt.close("all")


def test_flow_figures_with_stderr():
    from lagpair.chaos import lyapunov

    stats = pf.flow_statistics(samples=20, seed=0, points=2, max_lag=0.3)
    assert all(r["stderr"] > 0 for r in stats["rows"][:4]) and stats["corr_stderr"].shape == stats["corr"].shape
    hist = lyapunov.separation_histories([1e-6], samples=8, time=1.0, seed=0)
    gamma_T = lyapunov.ftle_samples(16, seed=0, horizons=(1.0, 5.5))
    figs = [pf.statistics_figure(stats), pf.separation_figure(hist, lam=1.4),
            pf.ftle_figure(gamma_T[:, -1], lam=1.4, horizons=(1.0, 5.5), gamma_T=gamma_T)]
    for fig in figs:
        plt.close(fig)
