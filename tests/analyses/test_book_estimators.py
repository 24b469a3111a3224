"""The estimators behind the book's error bars (lagpair.plots.errorbars) and the convention's label on figures."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from lagpair.control.pareto import hypervolume_2d  # noqa: E402
from lagpair.control.pareto import hypervolume_stderr  # noqa: E402
from lagpair.control.stats import ratio_stderr  # noqa: E402
from lagpair.plots import errorbars  # noqa: E402


def test_ratio_stderr_matches_the_spread_of_the_ratio_over_repeated_samples():
    rng = np.random.default_rng(1)
    n, reps = 400, 2000
    x = 0.6 + 0.5 * rng.standard_normal((reps, n))
    y = 2.0 + 0.3 * rng.standard_normal((reps, n)) + 0.4 * (x - 0.6)   # correlated with x
    ratios = x.mean(1) / y.mean(1)
    r, se = ratio_stderr(x[0], y[0])
    assert r == pytest.approx(ratios[0])
    assert se == pytest.approx(ratios.std(ddof=1), rel=0.15)


def test_ratio_stderr_rejects_bad_input():
    with pytest.raises(ValueError, match="denominator"):
        ratio_stderr([1.0, 2.0], [1.0, -1.0])
    with pytest.raises(ValueError, match="same"):
        ratio_stderr([1.0, 2.0, 3.0], [1.0, 2.0])


def test_hypervolume_stderr_is_zero_without_noise_and_the_full_value_is_the_hypervolume_of_the_means():
    R_l = np.repeat([[-0.5], [-1.0], [-1.4]], 64, axis=1)
    R_e = np.repeat([[-2.8], [-1.0], [0.0]], 64, axis=1)
    hv, se, batches = hypervolume_stderr(R_l, R_e, (-1.5, -3.0), n_batches=8)
    assert hv == pytest.approx(hypervolume_2d(np.column_stack([R_l[:, 0], R_e[:, 0]]), (-1.5, -3.0)))
    assert se == 0.0 and batches.shape == (8,) and np.allclose(batches, hv)


def test_hypervolume_stderr_matches_the_exact_error_of_a_single_point():
    # one point: HV = (<R_lambda> - r_l) (R_E - r_E) is linear in the mean, so its stderr is exact
    rng = np.random.default_rng(2)
    n, sd, width = 20_000, 0.5, 2.0
    R_l = -1.0 + sd * rng.standard_normal((1, n))
    R_e = np.full((1, n), -1.0)
    hv, se, _ = hypervolume_stderr(R_l, R_e, (-2.0, -1.0 - width), n_batches=50)
    assert hv == pytest.approx((R_l.mean() + 2.0) * width)
    assert se == pytest.approx(width * sd / np.sqrt(n), rel=0.35)


def test_hypervolume_stderr_needs_enough_flows():
    with pytest.raises(ValueError, match="n_batches"):
        hypervolume_stderr(np.zeros((2, 5)), np.zeros((2, 5)), (-1.0, -1.0), n_batches=4)


def test_label_goes_into_the_legend_or_under_the_title():
    fig, (a, b) = plt.subplots(1, 2)
    a.plot([0, 1], label="x")
    a.legend()
    errorbars.label(a, paired=True)
    b.set_title("t")
    errorbars.label(b)
    assert a.get_legend().get_title().get_text() == errorbars.LEGEND_TITLE + " (paired)"
    assert b.get_title() == f"t\n({errorbars.LEGEND_TITLE})"
    plt.close(fig)


def test_figures_with_error_bars_state_the_convention():
    from lagpair.control import heuristics
    from lagpair.plots import pareto

    studies = heuristics.study_taus((0.1, 0.3), n_flows=64, seed=0)
    ref = (-1.6, -2.9)
    figs = [pareto.fronts_by_tau_figure(studies), pareto.bending_figure(studies),
            pareto.hypervolume_figure(studies, ref)]
    for fig in figs:
        texts = [ax.get_title() for ax in fig.axes]
        texts += [ax.get_legend().get_title().get_text() for ax in fig.axes if ax.get_legend() is not None]
        assert any("\u00b11 s.e." in t for t in texts)
        plt.close(fig)
    table = pareto.hypervolume_table(studies, ref)
    assert all(se > 0 for _, se in table.values())


def test_generalized_exponent_of_gaussian_exponents():
    from lagpair.plots.flow import generalized_exponent

    rng = np.random.default_rng(3)
    m, sd, T = 1.4, 0.25, 5.5
    g = m + sd * rng.standard_normal(200_000)
    L1, se = generalized_exponent(g, T, 1.0)
    assert L1 == pytest.approx(m + sd**2 * T / 2, abs=4 * se) and se > 0
    assert generalized_exponent(g, T, 0.0)[0] == pytest.approx(0.0, abs=1e-12)
    assert generalized_exponent(g, T, 1.0)[0] > g.mean()
    with pytest.raises(ValueError, match="T"):
        generalized_exponent(g, -1.0)
