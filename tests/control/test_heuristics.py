"""The study of the 81 heuristics (lagpair.control.heuristics) and the tau = 0.01 line of Sec. 4.2."""
import json

import numpy as np
import pytest

from lagpair.control import policies
from lagpair.conventions import F_SWIM, LAMBDA_NORM
from lagpair.control.evaluation import evaluate
from lagpair.control.heuristics import heuristic_study, heuristics_summary, study_taus
from lagpair.model.params import ControlParams
from lagpair.control.pareto import dominates
from lagpair.control.policies import NAIVE_CODE, PASSIVE_CODE
from lagpair.control.stats import fit_line_flows

FIELDS = {"policy", "R_lambda", "R_E", "R_lambda_stderr", "R_E_stderr"}


@pytest.fixture(scope="module")
def small():
    return heuristics_summary(0.3, 300, 11)


def test_json_shape_and_fields(small):
    text = json.dumps(small)  # JSON-ready: no numpy types, no NaN
    assert "NaN" not in text
    d = json.loads(text)
    assert {"tau", "episodes", "seed", "model", "policies", "pareto", "naive", "passive"} <= set(d)
    assert d["tau"] == 0.3 and d["episodes"] == 300 and d["seed"] == 11 and d["model"] == "linear"
    assert len(d["policies"]) == 81
    for p in d["policies"] + [d["naive"], d["passive"]]:
        assert FIELDS <= set(p)
        assert len(p["policy"]) == 4 and all(isinstance(v, int) and v in (0, 1, 2) for v in p["policy"])
        assert p["R_E"] <= 0 and p["R_lambda_stderr"] > 0
    assert len({tuple(p["policy"]) for p in d["policies"]}) == 81
    assert d["naive"]["policy"] == list(NAIVE_CODE) and d["passive"]["policy"] == list(PASSIVE_CODE)
    assert d["naive"]["R_E"] == pytest.approx(-2 * LAMBDA_NORM) and d["passive"]["R_E"] == 0.0


def test_front_indices_are_exactly_the_nondominated(small):
    pts = np.array([[p["R_lambda"], p["R_E"]] for p in small["policies"]])  # objective vectors
    front = set(small["pareto"])
    assert front and sorted(front) == small["pareto"]
    for i in range(81):
        dominated = any(dominates(pts[j], pts[i]) for j in range(81))
        assert dominated == (i not in front)


def test_baselines_are_the_heuristic_rows_and_match_evaluate(small):
    assert np.array_equal(policies.heuristic(NAIVE_CODE), policies.naive())
    assert np.array_equal(policies.heuristic(PASSIVE_CODE), policies.passive())
    ev = evaluate(np.vstack([policies.naive(), policies.passive()]), ControlParams(tau=0.3), 300, 11)
    assert small["naive"]["R_lambda"] == pytest.approx(ev.summary(0)["R_lambda"], abs=1e-12)
    assert small["passive"]["R_lambda"] == pytest.approx(ev.summary(1)["R_lambda"], abs=1e-12)


def test_reproducible_for_a_seed(small):
    assert heuristics_summary(0.3, 300, 11) == small
    other = heuristics_summary(0.3, 300, 12)
    assert other["naive"]["R_lambda"] != small["naive"]["R_lambda"]


def test_study_object():
    st = heuristic_study(0.3, 256, 0)
    assert st.points.shape == (81, 2) and st.codes.shape == (81, 4)
    betas = np.linspace(0, 2, 41)
    lines = st.lines(betas)
    assert lines.shape == (81, 41)
    mean, se = st.R_tot(0.7)
    np.testing.assert_allclose(mean, lines[:, 14], atol=1e-12)
    best = st.best_codes(betas)
    # the best heuristic of each beta is on the convex part of the front; naive wins at beta = 0, passive at large beta
    assert set(best.tolist()) <= set(st.supported.tolist()) <= set(st.front.tolist())
    assert best[0] == st.naive_index and best[-1] == st.passive_index
    assert st.hypervolume() > 0
    assert set(study_taus((0.3, 1.0), 256, 0)) == {0.3, 1.0}


@pytest.mark.parametrize("kwargs, name", [
    ({"tau": 0.0}, "tau"), ({"tau": 0.015}, "tau"), ({"tau": float("nan")}, "tau"),
    ({"episodes": 1}, "episodes"), ({"episodes": 2.5}, "episodes"),
    ({"seed": -1}, "seed"), ({"model": "exact"}, "model"),
])
def test_bad_arguments(kwargs, name):
    args = {"tau": 0.3, "episodes": 10, "seed": 0, **kwargs}
    with pytest.raises(ValueError, match=name):
        heuristics_summary(**args)


@pytest.mark.budget
def test_tau_dt_line_slope_and_intercept():
    """At tau = dt the 81 points lie on <R_lambda> = -lambda - (f/lam_norm) <R_E> (Sec. 4.2).

    Budget: 2048 flows at tau = 0.01 (~10-15 s) plus 16384 passive flows (~6-10 s).
    Slope: its jackknife error is < 0.001, so |slope + 0.5| < 0.05 has room for 4 errors
    and the O(dt) bias (about 0.007, chapter 5).
    Intercept: it is the passive (uncontrolled) exponent on the same flows plus a small
    paired offset.  Its plain error at 2048 flows (0.013) is too large for a 4-sigma margin
    against |lambda - 1.4| = 0.025, so it is measured with a control variate: the paired
    offset (intercept - <R_lambda>_passive) on the 2048 flows, plus <R_lambda>_passive on
    16384 flows (the first 2048 included), error ~0.005.
    """
    n_flows, n_passive = 2048, 16384
    st = heuristic_study(0.01, n_flows, 0)
    R_E, R_l = st.evaluation.R_E, st.evaluation.R_lambda
    fit = fit_line_flows(R_E, R_l, n_groups=32)
    slope_ideal = -F_SWIM / LAMBDA_NORM
    assert 4 * fit.slope_err < 0.01
    assert abs(fit.slope - slope_ideal) < 0.05
    # the direct estimate of the intercept
    assert abs(fit.intercept + LAMBDA_NORM) < 0.05
    # the paired offset to the passive exponent on the same flows: small and well measured
    paired = fit_line_flows(R_E, R_l, n_groups=32, baseline=R_l[st.passive_index])
    assert paired.slope == pytest.approx(fit.slope, abs=1e-9)
    assert abs(paired.intercept) < 4 * paired.intercept_err + 0.01
    # the passive exponent on many more flows (passive rewards do not depend on tau: use tau = T_max)
    passive = evaluate(policies.passive(), ControlParams(tau=5.5), n_passive, 0)
    np.testing.assert_allclose(passive.R_lambda[0, :n_flows], R_l[st.passive_index], atol=1e-9)
    lam_mean, lam_se = passive.mean("R_lambda")
    intercept = paired.intercept + lam_mean[0]
    intercept_err = np.hypot(paired.intercept_err, lam_se[0])
    assert 4 * intercept_err < 0.05 - 0.025
    assert abs(intercept + LAMBDA_NORM) < 0.05


def test_figures_and_explorer_smoke():
    """The plotting functions and the widget run on a small study (no pixels are compared)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lagpair.chaos import theory
    from lagpair.plots import pareto as plots
    from lagpair.plots.widgets.heuristics import HeuristicsExplorer

    studies = study_taus((0.3, 1.0), 64, 0)
    st = studies[0.3]
    budget = theory.time_budget(policies.all_heuristics()[::8], ControlParams(tau=0.3), 16, 0)
    memory = theory.direction_memory(n_flows=8, s_max=0.5)
    fit = fit_line_flows(st.evaluation.R_E, st.evaluation.R_lambda, n_groups=8)
    eff = {"naive": (np.array([0.6, 0.1]), np.array([0.01, 0.01]))}
    figs = [
        plots.dominance_figure(),
        plots.heuristics_figure(st),
        plots.R_tot_lines_figure(st, beta=0.3),
        plots.fronts_by_tau_figure(studies),
        plots.explorer_figure(st, 0.3),
        plots.tau_dt_fit_figure(st, fit),
        plots.time_budget_figure(budget, policies.heuristic_codes()[::8], lam=1.4),
        plots.efficiency_figure([0.3, 0.5], eff, lam=1.4, memory=memory),
        plots.bending_figure(studies),
    ]
    assert all(isinstance(f, plt.Figure) for f in figs)
    plt.close("all")
    explorer = HeuristicsExplorer(studies, beta=0.2)
    box = explorer.widget()
    tau_slider, beta_slider = box.children[0].children
    text = box.children[1]
    assert "tau = 0.3" in text.value
    beta_slider.value = 1.4
    assert "best heuristic 0000" in text.value  # passive wins at large beta
    tau_slider.value = 1.0
    assert "tau = 1" in text.value
    assert set(explorer.cache) == {0.3, 1.0}
    plt.close("all")
    with pytest.raises(ValueError, match="beta"):
        plots.explorer_figure(st, float("nan"))
