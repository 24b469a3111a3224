"""lagpair.plots.pareto.efficiency_curves and efficiency_table (chapter 5): the swimming efficiency of chosen
heuristics against the ratio of paired means written out here, with its first-order standard error."""
import numpy as np
import pytest

from lagpair.control.heuristics import heuristic_study
from lagpair.model.params import ControlParams
from lagpair.plots.pareto import efficiency_curves, efficiency_table

CODES = {"naive": (2, 2, 2, 2), "one swimmer": (1, 1, 1, 1)}


@pytest.fixture(scope="module")
def sweep():
    return {tau: heuristic_study(tau, n_flows=256, seed=4) for tau in (0.3, 0.1)}


def _eta(study, code):
    """eta = (<R_lambda>_i - <R_lambda>_passive) / (-(f / lam_norm) <R_E>_i) and its delta-method stderr."""
    i = int(np.flatnonzero((study.codes == code).all(axis=1))[0])
    ev, p = study.evaluation, ControlParams()
    num = ev.R_lambda[i] - ev.R_lambda[study.passive_index]
    den = -(p.f / p.lam_norm) * ev.R_E[i]
    eta = num.mean() / den.mean()
    per_flow = (num - eta * den) / den.mean()
    return eta, per_flow.std(ddof=1) / np.sqrt(per_flow.size)


def test_efficiency_curves_are_the_ratio_of_paired_means(sweep):
    curves = efficiency_curves(sweep, CODES)
    for label, code in CODES.items():
        eta, se = curves[label]
        want = [_eta(sweep[t], code) for t in sorted(sweep)]       # increasing tau
        assert eta == pytest.approx([w[0] for w in want], rel=1e-10)
        assert se == pytest.approx([w[1] for w in want], rel=1e-6)
    # a push held longer delivers less of the tau -> 0 gain: naive at 0.3 below 0.1, beyond their errors
    eta, se = curves["naive"]
    assert eta[0] - eta[1] > 3 * np.hypot(se[0], se[1])


def test_efficiency_table(sweep):
    t = efficiency_table(sweep, CODES, taus=(0.1, 0.3), n_flows=256, of="two heuristics")
    assert t.header == ["$\\tau$", "naive", "one swimmer"]
    eta, se = _eta(sweep[0.3], CODES["one swimmer"])
    assert t.rows[1] == ["0.3", t.rows[1][1], f"{eta:.3f} ± {se:.3f}"]
    assert t.caption == "swimming efficiency of two heuristics (256 flows per $\\tau$, paired ± 1 stderr)"
    with pytest.raises(ValueError, match="^taus: "):
        efficiency_table(sweep, CODES, taus=(0.5,), n_flows=256)
    with pytest.raises(ValueError, match="^codes: "):
        efficiency_curves(sweep, {"bad": (3, 3, 3, 3)})
    with pytest.raises(ValueError, match="^sweep: "):
        efficiency_curves({}, CODES)
