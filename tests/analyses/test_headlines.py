"""lagpair.analyses.headlines: the three named measures, the protocol's spread, the open-choice shifts, and the selection bias with its null expectation."""
import dataclasses

import numpy as np
import pytest

from lagpair.analyses import headlines as hl
from lagpair.study.config import StudyConfig
from lagpair.control.policies import NAIVE_ROW
from lagpair.study.protocol import run_study


def _config(**changes):
    return StudyConfig(tau=0.3, betas=(0.0, 0.3, 1.0), episodes=300, seeds=3, validate=600, jobs=1, **changes)


@pytest.fixture(scope="module")
def studies():
    return [run_study(_config(seed=s)) for s in (0, 1)]


def test_headlines_are_the_studys_paired_differences(studies):
    st = studies[0]
    h = hl.headlines(st)
    d = st.best_minus(0, NAIVE_ROW)
    assert h["gain_over_naive"] == pytest.approx(d["relative"])
    g = st.best_minus(1, st.best_heuristic(1))
    assert h["gain"] == g["R_tot"] and h["gain_stderr"] == g["R_tot_stderr"]
    assert 0 <= h["dominated"] <= 81
    with pytest.raises(ValueError, match="^beta: must be one of"):
        hl.gain_over_best_heuristic(st, 0.45)


def test_protocol_spread_is_the_spread_of_the_replications(studies):
    sp = hl.protocol_spread(studies)
    gains = [hl.headlines(s)["gain"] for s in studies]
    assert sp["gain"]["values"] == gains
    assert sp["gain"]["sd"] == pytest.approx(np.std(gains, ddof=1))
    assert sp["gain"]["mean_stderr"] == pytest.approx(np.std(gains, ddof=1) / np.sqrt(2))
    # the mean's interval is the t interval on n - 1 = 1 degree of freedom
    half = 12.706204736174705 * np.std(gains, ddof=1) / np.sqrt(2)
    assert (sp["gain"]["low"], sp["gain"]["high"]) == pytest.approx((np.mean(gains) - half, np.mean(gains) + half))
    with pytest.raises(ValueError, match="^studies: must be at least 2"):
        hl.protocol_spread(studies[:1])
    with pytest.raises(ValueError, match="distinct seeds"):
        hl.protocol_spread([studies[0], studies[0]])


def _shifted(study, shift):
    return dataclasses.replace(study, test=dataclasses.replace(study.test,
                                                               minus_heuristics=study.test.minus_heuristics + shift))


def test_open_choice_shifts(studies):
    base = studies[0]
    same = hl.open_choice_shifts(base, {"same": base})["same"]
    assert same["gain_shift"] == 0.0 and same["dominated_shift"] == 0
    shift = 0.05
    moved = hl.open_choice_shifts(base, {"up": _shifted(base, shift)})["up"]
    assert moved["gain_shift"] == pytest.approx(shift)


def test_selection_bias_null_of_one_table_is_zero(studies):
    st = studies[0]
    one = dataclasses.replace(st, policies=np.repeat(st.policies[:1], st.seeds, axis=0))
    one = dataclasses.replace(one, best_run=np.zeros_like(st.best_run))
    if not any(np.any(p != 0) for p in one.best_policies):
        pytest.skip("the first run is passive at every beta")
    sb = hl.selection_bias(one, draws=4000)
    se = max(one.selection.minus_heuristics_stderr[:, 0].max(), 1e-12)
    assert abs(sb["expected"]) < 4 * se / np.sqrt(4000)  # the error of the only table: mean zero
    full = hl.selection_bias(st, draws=4000)
    assert full["expected"] >= -4 * se / np.sqrt(4000)  # a best-of-K choice never favours the worse on average
    v = full["verdict"]  # the best of 3 runs at 600 flows: a bias far inside 3 stderr of zero, not resolved
    assert v.effect == pytest.approx(full["bias"]) and v.threshold == 0.0
    assert abs(v.effect) <= 3 * v.stderr and v.answer == "not resolved at this scale"


def test_spread_table_has_a_row_per_replication_and_a_column_per_headline(studies):
    sp = hl.protocol_spread(studies)
    t = hl.spread_table(sp)
    assert len(t.header) == 4 and t.header[0] == "replication"
    assert [r[0] for r in t.rows] == ["seed 0", "seed 1", "mean", "95% interval", "protocol sd", "flow stderr"]
    assert t.rows[0][2] == f"{sp['gain']['values'][0]:+.4f}"
    assert t.rows[2][3] == f"{sp['dominated']['mean']:.0f}" and t.rows[-1][3] == "-"
