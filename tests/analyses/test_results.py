"""lagpair.analyses.results: the agreement rule (conventions.PAPER_PRECISION) on constructed cases, every row's
"ours" against the analysis it comes from on the committed paper-scale files, and bad input."""
import math

import numpy as np
import pytest
from scipy import stats

from lagpair.analyses import knowledge
from lagpair.analyses import results as res
from lagpair.analyses.estimates import estimate, lyapunov_range, replication_estimate, tau_gains
from lagpair.conventions import DT, quoted_interval
from lagpair.control.pareto import nondominated
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW
from lagpair.study.reproduce import PAPER_DATA


# ---------------------------------------------------------------------------
# the rule
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("text, interval", [("1.4", (1.35, 1.45)), ("12", (11.5, 12.5)), ("-0.5", (-0.55, -0.45)),
                                            ("81", (80.5, 81.5)), ("0", (-0.5, 0.5)), ("0.025", (0.0245, 0.0255))])
def test_a_quoted_value_is_half_a_unit_of_its_last_digit(text, interval):
    assert quoted_interval(text) == pytest.approx(interval, abs=1e-15)
    assert res.quoted(text).low == pytest.approx(interval[0], abs=1e-15)


def test_a_shift_moves_the_quoted_interval():
    v = res.quoted("1.4", "lambda - 2f", shift=-1.4)
    assert (v.low, v.high) == pytest.approx((-0.05, 0.05), abs=1e-12) and v.text == "lambda - 2f"


def _interval(low, high):
    """An Estimate whose 95% interval is [low, high]."""
    c = stats.norm.ppf(0.975)
    return estimate((low + high) / 2, (high - low) / (2 * c))


def test_an_interval_inside_the_paper_s_agrees():
    ours = _interval(1.40, 1.42)
    assert ours.low == pytest.approx(1.40) and ours.high == pytest.approx(1.42)
    assert res.agreement(ours, res.quoted("1.4")) == (res.AGREES, 0.0)


def test_an_interval_overlapping_the_paper_s_agrees():
    assert res.agreement(_interval(1.44, 1.50), res.quoted("1.4")) == (res.AGREES, 0.0)
    assert res.agreement(_interval(1.30, 1.36), res.quoted("1.4")) == (res.AGREES, 0.0)
    # the paper's interval inside ours
    assert res.agreement(_interval(1.0, 2.0), res.quoted("1.4"))[0] == res.AGREES


def test_an_interval_outside_the_paper_s_differs_by_its_distance_in_standard_errors():
    ours = _interval(1.46, 1.50)
    word, distance = res.agreement(ours, res.quoted("1.4"))
    assert word == res.DIFFERS and distance == pytest.approx((1.48 - 1.45) / ours.stderr)
    word, distance = res.agreement(_interval(1.20, 1.30), res.quoted("1.4"))
    assert word == res.DIFFERS and distance == pytest.approx(0.1 / _interval(1.20, 1.30).stderr)
    # an exact value and a bound
    assert res.agreement(_interval(-0.496, -0.492), res.exact(-0.5, "-0.5"))[0] == res.DIFFERS
    assert res.agreement(_interval(-0.502, -0.498), res.exact(-0.5, "-0.5"))[0] == res.AGREES
    assert res.agreement(_interval(-0.3, -0.1), res.at_least(0.0, ">= 0"))[0] == res.DIFFERS
    assert res.agreement(_interval(-0.1, 0.0), res.at_least(0.0, ">= 0"))[0] == res.AGREES


def test_a_count_without_spread_differs_with_no_distance():
    ours = replication_estimate(np.array([26.0, 26.0]))
    assert ours.stderr == 0 and res.agreement(ours, res.quoted("0")) == (res.DIFFERS, None)
    assert res.agreement(replication_estimate(np.array([4.0, 4.0])), res.quoted("4")) == (res.AGREES, 0.0)


def test_a_claim_of_an_effect_reads_the_sign_of_the_whole_interval():
    assert res.sign_word(_interval(0.01, 0.02)) == res.AGREES
    assert res.sign_word(_interval(-0.02, -0.01)) == res.DIFFERS
    assert res.sign_word(_interval(-0.01, 0.02)) == res.NOT_RESOLVED


def test_a_family_agrees_when_every_member_does():
    paper = res.quoted("1.4")
    inside = [_interval(1.38, 1.42), _interval(1.44, 1.46)]
    assert res.family_agreement(inside, paper) == (res.AGREES, 0.0, 0, 2)
    far, near = _interval(1.60, 1.62), _interval(1.46, 1.48)
    word, distance, worst, n = res.family_agreement(inside + [near, far], paper)
    assert (word, worst, n) == (res.DIFFERS, 3, 2)
    assert distance == pytest.approx(res.agreement(far, paper)[1])


def test_the_agreement_text_names_the_distance():
    row = res.Row("Sec. 4", "claim", res.quoted("1.4"), _interval(1.5, 1.6), "text", res.DIFFERS, 6.84,
                  "02_lagrangian_chaos")
    assert row.agreement_text() == "differs (6.8 se)"
    assert row.link() == "{doc}`chapter 2 <02_lagrangian_chaos>`"
    assert res.Row("", "c", None, None, "t", res.DIFFERS, None, "07_morl_results").agreement_text() == \
        "differs (no spread)"


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------

def test_bad_input_names_the_parameter(tmp_path):
    with pytest.raises(ValueError, match="^data: must be an existing folder"):
        res.paper_claims(tmp_path / "missing")
    with pytest.raises(ValueError, match="^data: must be a folder of paper-scale files"):
        res.book_findings(3.0)
    with pytest.raises(ValueError, match="^data: must hold the paper-scale files .* it lacks morl_tau0.05.npz"):
        res.load(tmp_path)
    with pytest.raises(ValueError, match="^data: must be a folder of paper-scale files"):
        res.load(["book/data/paper"])
    with pytest.raises(ValueError, match="^text: must be a decimal number"):
        quoted_interval(1.4)
    with pytest.raises(ValueError, match="^text: must be a decimal number"):
        quoted_interval("about 1.4")
    with pytest.raises(ValueError, match="^text: must be a finite decimal number"):
        quoted_interval("nan")
    with pytest.raises(ValueError, match="^ours: must be an Estimate"):
        res.agreement(1.4, res.quoted("1.4"))
    with pytest.raises(ValueError, match="^paper: must be a PaperValue"):
        res.agreement(_interval(1.0, 2.0), (1.35, 1.45))
    with pytest.raises(ValueError, match="^high: must be >= low"):
        res.PaperValue("x", 2.0, 1.0)
    with pytest.raises(ValueError, match="^estimates: must hold at least one Estimate"):
        res.family_agreement([], res.quoted("1.4"))
    with pytest.raises(ValueError, match="^chapter: must be one of"):
        res.Row("", "c", None, None, "t", "", None, "99_nowhere")
    with pytest.raises(ValueError, match="^settle: must be a dict"):
        knowledge.settled_taus(None, [], 1.0)


def test_settled_taus_is_chapter_10_s_reading():
    class Kn:
        taus = np.array([0.3, 0.5, 1.0, 2.0])
        observations = ("paper", "fine", "vorticity")

    settle = {"paper": {"settled": [1000, 2000]}, "fine": {"settled": [1000, None]}}
    assert knowledge.settled_taus(Kn, settle, 1.0) == {"paper": [0.3, 0.5, 1.0], "fine": [], "vorticity": []}


# ---------------------------------------------------------------------------
# every row against its analysis, on the committed files
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def files():
    return res.load(PAPER_DATA)


@pytest.fixture(scope="module")
def rows(files):
    return {f.__name__: f(files) for f in res.PAPER_CLAIMS + res.BOOK_FINDINGS}


@pytest.mark.slow
def test_the_tables_hold_every_row(files, rows):
    paper, book = res.paper_claims(files), res.book_findings(files)
    assert len(paper.rows) == len(res.PAPER_CLAIMS) and len(book.rows) == len(res.BOOK_FINDINGS)
    words = [rows[f.__name__].word for f in res.PAPER_CLAIMS]
    assert set(words) <= {res.AGREES, res.DIFFERS, res.NOT_RESOLVED}
    assert paper.caption.startswith(f"of {len(words)} claims, {words.count(res.AGREES)} agree")
    assert all(rows[f.__name__].word == "" for f in res.BOOK_FINDINGS)
    assert "{doc}`chapter 10 <10_knowledge>`" in paper.markdown()
    # every paper row's word is the rule's on its own estimate (for a family, its member farthest from the
    # paper's interval), or the sign of an effect
    for f in res.PAPER_CLAIMS:
        r = rows[f.__name__]
        assert isinstance(r.ours, res.Estimate)
        if math.isfinite(r.paper.high) or f.__name__ == "match_or_beat":
            assert (r.word, r.distance) == res.agreement(r.ours, r.paper), f.__name__
    assert rows["concavity"].word == res.sign_word(rows["concavity"].ours)


@pytest.mark.slow
def test_the_lyapunov_row_is_passive_s_exponent(files, rows):
    p = files.study.baseline("passive", 0)
    r = rows["lyapunov_exponent"]
    assert (r.ours.value, r.ours.stderr) == (-p["R_lambda"], p["R_lambda_stderr"])
    assert r.word == res.agreement(r.ours, res.quoted("1.4"))[0]


@pytest.mark.slow
def test_the_rows_at_tau_dt_are_the_heuristics_file_s(files, rows):
    heur = files.heuristics
    counts = [81 - len(nondominated(heur.moments(DT, f).mean)) for f in ("test", "selection")]
    assert rows["front_at_dt"].ours.value == pytest.approx(np.mean(counts), abs=0)
    m, se = heur.moments(DT).mean_stderr()
    fit = stats.linregress(m[:, 1], m[:, 0])
    assert (rows["slope_at_dt"].ours.value, rows["slope_at_dt"].ours.stderr) == (fit.slope, fit.stderr)
    assert (rows["naive_at_dt"].ours.value, rows["naive_at_dt"].ours.stderr) == (-m[NAIVE_ROW, 0], se[NAIVE_ROW, 0])
    R, R_se = heur.moments(DT).weighted(np.array([1.0, 0.5]))
    assert rows["total_at_beta_c"].ours.value in R.tolist() and rows["total_at_beta_c"].ours.family == 81


@pytest.mark.slow
def test_the_replication_rows_are_the_protocol_spread(files, rows):
    from lagpair.analyses.headlines import dominated_count, protocol_spread

    spread = protocol_spread(files.replicas)
    for name, key, scale in (("gain_over_naive", "gain_over_naive", 100.0), ("dominance", "dominated", 1.0)):
        e, s = rows[name].ours, spread[key]
        assert e.value == pytest.approx(scale * s["mean"], rel=1e-12)
        assert (e.low, e.high) == pytest.approx((scale * s["low"], scale * s["high"]), rel=1e-12)
    assert f"the committed study {dominated_count(files.study)})" in rows["dominance"].text
    assert len(spread["seeds"]) == len(files.replicas) and files.replicas[0] is files.study


@pytest.mark.slow
def test_the_rows_of_chapter_7_are_its_analyses(files, rows):
    from lagpair.analyses.claims import CONTRACTING_ROTATING, claims, heights_above_tau0_line
    from lagpair.analyses.estimates import gain_family
    from lagpair.analyses.headlines import reversed_verdicts, selection_bias

    st = files.study
    fam = gain_family(st)
    r = rows["match_or_beat"]
    assert r.ours in fam and r.word == res.family_agreement(fam, res.at_least(0.0, "x"))[0]
    c = claims(st)
    large = c["large_beta"]
    r = rows["passive_at_large_beta"]
    counts = [sum(row["is_passive"] for row in claims(s)["large_beta"]) for s in files.replicas]
    assert r.ours.value == pytest.approx(np.mean(counts), rel=1e-12) and r.ours.dof == len(counts) - 1
    for row in large:
        if not row["is_passive"]:
            assert f"at β = {row['beta']:g} the best table swims" in r.text
    counts = [len(set(claims(s)["counter_rotation"][0]["contracting"]["best_states"]) & set(CONTRACTING_ROTATING))
              for s in files.replicas]
    assert rows["counter_rotation"].ours.value == pytest.approx(np.mean(counts), rel=1e-12)
    b = selection_bias(st)
    assert (rows["selection_bias"].ours.value, rows["selection_bias"].ours.stderr) == (b["bias"], b["stderr"])
    h = heights_above_tau0_line(st)
    assert rows["above_tau0_line"].ours.value == h[:, 0].max()
    n = len(reversed_verdicts(st, files.open_choices))
    assert rows["open_choices"].text.startswith(f"{n} of ")


@pytest.mark.slow
def test_the_rows_of_chapter_9_are_its_analyses(files, rows):
    from lagpair.analyses.decision_time import bends

    grid = tau_gains(files.grid)
    both = tau_gains({**files.lower_edge, **files.grid}, lyapunov_exponent=grid["lambda"])
    claim = lyapunov_range(both)
    assert claim["words"] in rows["decision_range"].text
    if claim["holds"]:
        assert rows["decision_range"].word == res.AGREES
    else:
        assert rows["decision_range"].word in (res.DIFFERS, res.NOT_RESOLVED)
    # the bends of the replay's heuristic fronts are chapter 9's, from the heuristics file, to the flows' round-off
    ch9 = bends(files.grid, files.heuristics)
    full, _ = res._batch_bends(files.replay)
    at = [int(np.flatnonzero(np.isclose(ch9["heuristic_taus"], t))[0]) for t in files.replay.taus]
    assert full == pytest.approx(ch9["heuristic"][at], rel=1e-6)
    r = rows["long_decisions"]
    for t in (1.0, 2.0):
        d = files.grid[t].best_minus(0, PASSIVE_ROW)
        assert f"{100 * d['relative']:.1f}%" in r.text


@pytest.mark.slow
def test_the_rows_of_chapter_10_are_the_knowledge_file_s(files, rows):
    kn = files.knowledge
    result = kn.claim(settled=knowledge.settled_taus(kn, files.settle, files.settle_meta["tau"]))
    word = {"holds": res.AGREES, "does not hold": res.DIFFERS}.get(result["answer"], res.NOT_RESOLVED)
    assert rows["knowledge_claim"].word == word and rows["knowledge_claim"].text.startswith(result["answer"])
    for o in kn.observations:
        at = kn.learning_gains(o)["gains_at"]
        assert f"{o}: " + ("τ = " if at else "at none") in rows["knowledge_ranges"].text
    t, b = float(kn.taus.max()), float(kn.betas.min())
    top = max(kn.observations, key=lambda o: kn.estimate(o, "heuristic", t, b).value)
    assert rows["forecast_reference"].ours == kn.estimate("forecast", top, t, b)
