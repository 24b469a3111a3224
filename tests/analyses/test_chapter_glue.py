"""The values chapters 7, 8 and 9 glue into their prose, each checked against an independent computation from the
committed paper-scale files (book/data/paper) or from hand-made inputs.

The functions only gather and format what the analyses measure, so the checks are exact up to round-off: every
number is recomputed here from the study's moments, the record's held-out moments or the estimates themselves.
"""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from lagpair.analyses import claims, decision_time as dtime, estimates as es, headlines as hl, search
from lagpair.analyses import search_record as sr
from lagpair.analyses.tables import Prose, Table, listed
from lagpair.control.policies import PASSIVE_ROW
from lagpair.study.config import TAU_GRID
from lagpair.study.reproduce import load_extension, study_path
from lagpair.study.result import Study

PAPER = Path(__file__).resolve().parents[2] / "book" / "data" / "paper"


@pytest.fixture(scope="module")
def paper():
    return Study.load(study_path(PAPER, 0.3))


@pytest.fixture(scope="module")
def record():
    return sr.load(PAPER / "search" / "search_tau0.3.npz")


def _float(x):
    return type(x) is float


# ---------------------------------------------------------------------------
# tables: the phrases
# ---------------------------------------------------------------------------

def test_listed_and_prose():
    assert listed([0.0, 0.45, 1.0]) == "0, 0.45, 1" and isinstance(listed([1]), Prose)
    assert listed([]) == "none" and listed([], none="no state") == "no state"
    assert Prose("a *b*")._repr_markdown_() == "a *b*"
    with pytest.raises(ValueError, match="^values:"):
        listed(0.3)
    with pytest.raises(ValueError, match="^none:"):
        listed([], none=1)


# ---------------------------------------------------------------------------
# chapter 7
# ---------------------------------------------------------------------------

def test_verdict_clause_joins_the_nonempty_verdicts():
    empty = {key: [] for key, _ in claims.VERDICT_WORDS}
    assert claims.verdict_clause(empty) == "has no verdict"
    one = {**empty, "better": [0.0, 0.1]}
    assert claims.verdict_clause(one) == "beats the best heuristic beyond three paired standard errors at β = 0, 0.1"
    two = {**one, "identical": [1.0], "worse": [0.8]}
    assert claims.verdict_clause(two) == ("beats the best heuristic beyond three paired standard errors at β = 0, "
                                          "0.1; is identical to it (the same table: passive) at 1, and is worse "
                                          "than it at 0.8")
    with pytest.raises(ValueError, match="^values:"):
        claims.verdict_clause({"better": []})


def test_summary_glue_is_summary_values_as_page_values(paper):
    values = claims.summary_values(paper)
    glued = claims.summary_glue(paper)
    assert set(glued) == set(values) | {"verdicts"}
    for key, v in values.items():
        if isinstance(v, list):
            assert glued[key] == (", ".join(f"{b:g}" for b in v) or "none")
        else:
            assert glued[key] == v and type(glued[key]) in (float, int)
    # the gain over the best heuristic at beta = 0.3, from the study's co-moments
    b = int(np.flatnonzero(paper.betas == 0.3)[0])
    d = paper.best_minus(b, paper.best_heuristic(b))
    assert glued["b03"] == d["R_tot"] and glued["b03_se"] == d["R_tot_stderr"]
    assert glued["verdicts"] == claims.verdict_clause(values)


def test_top_tables_glue_over_the_swimming_betas(paper):
    top = claims.top_tables(paper)
    swim = [float(b) for b, pol in zip(paper.betas, paper.best_policies) if np.any(pol != 0)]
    g = claims.top_tables_glue(top, swim)
    distinct = [len(np.unique(paper.policies[:, b], axis=0)) for b in range(paper.betas.size)
                if float(paper.betas[b]) in swim]
    assert (g["distinct_min"], g["distinct_max"]) == (min(distinct), max(distinct))
    states = [s for b, s in zip(top["betas"], top["states_differing"]) if b in swim and s]
    assert g["states"] == float(np.median(states)) and _float(g["states"])
    with pytest.raises(ValueError, match="^betas:"):
        claims.top_tables_glue(top, [7.0])
    with pytest.raises(ValueError, match="^top:"):
        claims.top_tables_glue({}, swim)


def test_tau0_line_glue_from_the_heights(paper):
    eff = np.ones((16, 2)) * [1.0, 0.01]
    eff[[0, 5]] = [[1.2, 0.01], [1.02, 0.01]]  # beyond three stderr in state 0 only
    g = claims.tau0_line_glue(paper, eff)
    h = claims.heights_above_tau0_line(paper)
    z = np.where(h[:, 1] > 0, h[:, 0] / np.where(h[:, 1] > 0, h[:, 1], 1), 0)
    above = [float(b) for b, (x, se) in zip(paper.betas, h) if se > 0 and x > 3 * se]
    below = [float(b) for b, (x, se) in zip(paper.betas, h) if se > 0 and x < -3 * se]
    assert g["above"] == listed(above) and g["below"] == listed(below)
    k = int(np.argmax(z))
    assert g["above_max"] == pytest.approx(h[k, 0], rel=1e-12) and g["above_max_beta"] == float(paper.betas[k])
    assert g["above_max_z"] == pytest.approx(z[k], rel=1e-12)
    best = paper.test.mean[paper.best_run, np.arange(paper.betas.size), 0]
    assert g["above_frac"] == pytest.approx(100 * h[k, 0] / (best.max() - best.min()), rel=1e-12)
    assert g["eff_states"] == "0" and g["eff_max"] == 1.2
    b6 = int(np.flatnonzero(paper.betas == 0.6)[0])
    assert g["swim_06"] == (listed(np.flatnonzero(paper.best_policies[b6]).tolist(), none="no state"))
    with pytest.raises(ValueError, match="^efficiency:"):
        claims.tau0_line_glue(paper, np.ones(16))


def test_counter_rotation_glue_reads_the_mechanism(paper):
    from lagpair.analyses import mechanism

    mech = mechanism.mechanism_summary(paper, betas=(0.0,), n_flows=512)
    g = claims.counter_rotation_glue(mech, {"b0": 0.0})
    p = mech.row(0.0)
    states = mech.alignment.counter_rotating_states(p)
    assert g["b0_states"] == listed(states)
    assert (g["b0_da"], g["b0_da_se"]) == mech.alignment.counterfactual(p, states, "alignment")
    assert (g["b0_dg"], g["b0_dg_se"]) == mech.alignment.counterfactual(p, states, "growth")
    # the share of counter-rotating states over the runs, from the policies themselves
    from lagpair.extensions.observations import counter_rotation

    b0 = int(np.flatnonzero(paper.betas == 0.0)[0])
    ctr = np.array([counter_rotation(pol) != 0 for pol in paper.policies[:, b0]])
    assert g["share_con"] == pytest.approx(ctr[:, :8].mean(), rel=1e-12)
    assert g["share_exp"] == pytest.approx(ctr[:, 8:].mean(), rel=1e-12)
    with pytest.raises(ValueError, match="^mech:"):
        claims.counter_rotation_glue({}, {"b0": 0.0})
    with pytest.raises(ValueError, match="^betas:"):
        claims.counter_rotation_glue(mech, {})


def test_grid_text(paper):
    text = claims.grid_text(paper)
    assert text.splitlines() == ["beta grid (12 values):", f"  {tuple(float(b) for b in paper.betas)}",
                                 f"beta_c = f / lambda_norm = {paper.config.f / paper.config.lam_norm:g}"]


@pytest.fixture(scope="module")
def small():
    from lagpair.study.config import StudyConfig
    from lagpair.study.protocol import run_study

    return run_study(StudyConfig(tau=0.3, betas=(0.0, 0.3, 1.0), episodes=300, seeds=2, validate=600, jobs=1))


def test_run_text_and_scale_comparison(small, paper):
    t = small.timings
    assert claims.run_text(small).startswith(f"custom scale: 2 runs x 300 episodes x 3 betas in "
                                             f"{t['learning_s']:.0f} s; {t['distinct_policies']} distinct")
    g = claims.scale_comparison(small, paper)
    s, p = claims.summary_values(small), claims.summary_values(paper)
    assert g["book_s"] == t["total_s"] and g["book_b03"] == s["b03"] and g["book_dominated"] == s["dominated"]
    assert g["book_se_ratio"] == pytest.approx(s["b03_se"] / p["b03_se"], rel=1e-12)
    assert g["book_flow_ratio"] == paper.test.n / 600
    assert g["book_claim1"] == ("is resolved at either size" if 0.0 in s["better"]
                                else "is resolved at the paper's scale only")
    assert g["bias_book_can"] in ("can", "cannot") and type(g["bias_book_can"]) is str
    no_time = dataclasses.replace(small, timings={})
    with pytest.raises(ValueError, match="^study: must carry the timings"):
        claims.run_text(no_time)
    with pytest.raises(ValueError, match="^study: must carry the timings"):
        claims.scale_comparison(no_time, paper)


def test_selection_bias_glue_from_the_moments(paper):
    bias = hl.selection_bias(paper)
    g = hl.selection_bias_glue(paper, bias)
    assert (g["mean"], g["se"], g["expected"]) == (bias["bias"], bias["stderr"], bias["expected"])
    assert g["detectable"] == pytest.approx(3 * bias["stderr"], rel=1e-12)
    assert g["can"] == ("can" if bias["expected"] > 3 * bias["stderr"] else "cannot")
    # the offset: passive's <R_tot> on the selection flows minus on the test flows (R_E = 0 for passive)
    sel, tst = paper.selection.heuristic_mean[PASSIVE_ROW, 0], paper.test.heuristic_mean[PASSIVE_ROW, 0]
    assert g["offset"] == pytest.approx(sel - tst, rel=1e-12, abs=1e-15)
    with pytest.raises(ValueError, match="^bias:"):
        hl.selection_bias_glue(paper, {"bias": 0.0})


def test_spread_glue_from_the_replications(paper):
    reps = load_extension(PAPER, "replications", missing="skip")
    runs = [paper] + [r[0.3] for r in reps.values()]
    spread = hl.protocol_spread(runs)
    g = hl.spread_glue(spread, es.replications(runs, 0.3))
    gains = np.array([hl.headlines(s)["gain_over_naive"] for s in runs])
    assert g["gain_over_naive_mean"] == pytest.approx(100 * gains.mean(), rel=1e-12)
    assert g["gain_over_naive_sd"] == pytest.approx(100 * gains.std(ddof=1), rel=1e-12)
    assert g["gain_over_naive_min"] == pytest.approx(100 * gains.min(), rel=1e-12)
    assert (g["n"], g["dof"]) == (len(runs), len(runs) - 1)
    assert g["vs12"] == ("inside this interval" if g["gain_over_naive_low"] <= 12 <= g["gain_over_naive_high"]
                         else "outside this interval")
    dominated = [hl.dominated_count(s) for s in runs]
    assert (g["dominated_min"], g["dominated_max"]) == (min(dominated), max(dominated))
    with pytest.raises(ValueError, match="^replications:"):
        hl.spread_glue(spread, es.replications(runs[:2], 0.3))


def test_bootstrap_table_and_glue():
    spreads = {0.1: {"predicted": 0.002, "interval": (0.001, 0.003), "bootstrap_sd": 0.0015, "flow_stderr": 0.001},
               0.3: {"predicted": 0.0015, "interval": (0.001, 0.002), "bootstrap_sd": 0.001, "flow_stderr": 0.001}}
    reps = {"n": 10, "beta": 0.3, "gain": {"sd": 0.003, "sd_interval": (0.0025, 0.004)}}
    table = es.bootstrap_table(spreads, reps, 0.3)
    assert isinstance(table, Table) and len(table.rows) == 3
    assert table.rows[0] == ["0.1", "0.0015", "0.0010", "0.0020 (0.0010 to 0.0030)"]
    assert table.rows[-1] == ["0.3, 10 seeds", "-", "-", "0.0030 (0.0025 to 0.0040)"]
    g = es.bootstrap_glue(spreads[0.3], reps)  # (0.001, 0.002) and (0.0025, 0.004) do not overlap
    assert g["boot_agree"].startswith("the two intervals do not overlap")
    assert es.bootstrap_glue(spreads[0.1], reps)["boot_agree"].startswith("the two intervals overlap")
    with pytest.raises(ValueError, match="^replications:"):
        es.bootstrap_glue(spreads[0.3], {"gain": {}})
    with pytest.raises(ValueError, match="^spreads:"):
        es.bootstrap_table({}, reps, 0.3)
    with pytest.raises(ValueError, match="^tau:"):
        es.bootstrap_table(spreads, reps, -1.0)


# ---------------------------------------------------------------------------
# chapter 8
# ---------------------------------------------------------------------------

def test_pair_verdicts_are_the_held_out_differences(record):
    pairs = sr.pair_verdicts(record, "the table", 3.0)
    assert set(pairs) == {float(b) for b in record.config["pair_betas"]}
    for b, v in pairs.items():
        d = record.pairs_at()[b]
        effect, se = record.held.difference(d.best_table, d.base, b)
        assert (v.effect, v.stderr) == (effect, se)
    with pytest.raises(ValueError, match="^record:"):
        sr.pair_verdicts({}, "the table")


def test_chapter_8_sentences_and_tables(record):
    learned = record.learned_at()
    results = record.from_learned + record.others
    verdicts = search.chapter_verdicts(record.held, results, learned, "the table", z=3.0)
    pairs = sr.pair_verdicts(record, "the table", 3.0)
    local = [v["local"] for v in verdicts.values()]
    text = sr.finding(record, verdicts, pairs)
    n_opt = sum(v.answer != "no" for v in local)
    assert text.startswith(f"**Q-learning at the paper's scale finds, at {n_opt} of the {len(local)} weights")
    table = sr.verdicts_table(verdicts, pairs)
    asked = len(local) + sum(v["restart"] is not None for v in verdicts.values()) + len(pairs)
    assert len(table.splitlines()) == 2 + asked
    g = sr.verdict_glue(record, verdicts, pairs)
    assert g["se_min"] == min(v.stderr for v in local) and g["det_max"] == max(v.detectable for v in local)
    moves = sum(r.n_moves for r in record.from_learned)
    moved = sum(r.n_moves > 0 for r in record.from_learned)
    assert g["verdict_sentence"].startswith(f"The search moved away from {moved} of the {len(local)} learned "
                                            f"tables ({moves} move")
    cfg = sr.config_glue(record)
    assert cfg == {"n_select": record.config["n_select"], "n_confirm": record.config["n_confirm"],
                   "n_held": record.config["n_held"], "max_confirm": 8, "n_neighbours": 16 * 14}
    with pytest.raises(ValueError, match="^verdicts:"):
        sr.finding(record, {}, pairs)
    with pytest.raises(ValueError, match="^pairs:"):
        sr.verdicts_table(verdicts, {0.3: 1.0})


def test_noise_table_and_glue_are_the_noise_check(record):
    reports = [record.held.report(r) for r in record.from_learned + record.others]
    mine = [r for r in reports if r.label.startswith("learned") and r.n_moves]
    held = np.concatenate([r.move_gain for r in mine])
    decided = np.concatenate([r.selection_move_gain for r in mine])
    g = search.noise_glue(reports)
    assert g["learned_ratio"] == pytest.approx(held.sum() / decided.sum(), rel=1e-12)
    table = search.noise_table(reports)
    assert table.rows[0][:2] == ["learned", str(held.size)] and table.rows[0][4] == f"{g['learned_ratio']:.2f}"
    with pytest.raises(ValueError, match=r"^reports\[0\]:"):
        search.noise_table([1.0])


# ---------------------------------------------------------------------------
# chapter 9
# ---------------------------------------------------------------------------

def _estimate(value, stderr):
    return es.estimate(value, stderr)


def _gains(taus, values, betas=None):
    """A result of gains by hand: one estimate per tau, gaining and losing betas, the abstract's range."""
    est = [_estimate(v, 0.001) for v in values]
    lam = 1.4
    return {"taus": list(taus), "tau_lambda": [t * lam for t in taus], "lambda": lam, "lyapunov_time": 1 / lam,
            "betas": list(betas or [0.0] * len(taus)), "estimates": est, "gaining": [[0.0, 0.3]] * len(taus),
            "losing": [[]] * len(taus), "peak": int(np.argmax(values)),
            "range": {"words": "learning gains somewhere", "gains": [t * lam for t, e in zip(taus, est) if e.sign > 0],
                      "holds": True}}


def test_estimate_and_gains_glue():
    e = _estimate(0.01, 0.002)
    g = dtime.estimate_glue("x", e)
    assert g == {"x_gain": 0.01, "x_lo": e.low, "x_hi": e.high, "x_words": e.words()}
    assert g["x_lo"] == pytest.approx(0.01 - 1.959963984540054 * 0.002, rel=1e-12)
    r = _gains([0.05, 0.3, 2.0], [0.001, 0.1, -0.01], betas=[0.1, 0.0, 0.2])
    out = dtime.gains_glue(r)
    assert (out["peak_tau"], out["peak_beta"], out["peak_gain"]) == (0.3, 0.0, 0.1)
    assert (out["small_tau"], out["large_tau"], out["large_beta"]) == (0.05, 2.0, 0.2)
    assert out["small_losses"] == "no value of the grid" and out["last_gain_lam"] == pytest.approx(0.3 * 1.4)
    assert all(type(v) in (float, int) or isinstance(v, str) for v in out.values())
    with pytest.raises(ValueError, match="^e:"):
        dtime.estimate_glue("x", 0.1)
    with pytest.raises(ValueError, match="^result:"):
        dtime.gains_glue({"taus": []})


def test_edge_across_hypervolume_bends_and_scale_glue():
    edge = _gains([0.01, 0.02, 0.05], [0.002, 0.003, 0.004], betas=[0.1, 0.1, 0.0])
    grid = _gains([0.05, 0.3, 0.5], [0.005, 0.1, 0.11])
    e = dtime.edge_glue(edge, grid, grid)
    assert e["e05_gain"] == 0.004 and e["g05_gain"] == 0.005 and e["e01_beta"] == 0.1
    assert (e["n_taus"], e["claim_holds"]) == (3, "yes")
    with pytest.raises(ValueError, match="^edge_gains:"):
        dtime.edge_glue(grid, grid, grid)
    T = 3
    diff = np.arange(T * T, dtype=float).reshape(T, T)
    across = {"beta": 0.0, "diff": diff, "diff_stderr": diff / 10, "unpaired_stderr": diff / 5}
    a = dtime.across_glue(across, grid)  # the peak is the last tau: both neighbours are the one below it
    assert (a["across_lo_tau"], a["across_hi_tau"], a["across_lo_d"]) == (0.3, 0.3, diff[2, 1])
    assert dtime.across_text(across, grid).splitlines()[1] == "  +7.0000 +- 0.7000 paired (+- 1.4000 if the " \
                                                                "flows were independent)"
    hv = {"taus": np.array([0.05, 0.3, 0.5]), "gain": np.array([0.01, 0.2, 0.1]),
          "heuristics": np.array([2.0, 2.0, 2.0])}
    h = dtime.hypervolume_glue(hv, grid)
    assert (h["hv_peak_tau"], h["hv_peak"], h["hv_order"]) == (0.3, 10.0, "earlier")
    assert h["hv_b03"] == "0, 0.3" and h["hv_late_betas"] == "0"
    b = {"heuristic_taus": np.array([0.01, 0.3]), "heuristic": np.array([0.001, 0.03]),
         "taus": np.array([0.3]), "learned": np.array([0.05])}
    assert dtime.bends_text(b).splitlines() == ["tau = 0.01: bend of the heuristic front +0.001",
                                                "tau =  0.3: bend of the heuristic front +0.030, with the best "
                                                "learned +0.050"]
    assert dtime.bends_glue(b) == {"bend_dt": 0.001, "bend_end": 0.03, "bend_end_tau": 0.3}
    small = _gains([0.3], [0.08])
    s = dtime.scale_glue(small, grid)
    assert s == {"book0_tau": 0.3, "book0_gain": 0.08, "book0_lo": small["estimates"][0].low,
                 "book0_hi": small["estimates"][0].high, "paper0_gain": 0.1}
    assert dtime.scale_text(small) == "book scale, tau = 0.3: " + small["estimates"][0].words()
    with pytest.raises(ValueError, match="^paper:"):
        dtime.scale_glue(_gains([0.7], [0.1]), grid)
    with pytest.raises(ValueError, match="^b:"):
        dtime.bends_glue({})
    with pytest.raises(ValueError, match="^hv:"):
        dtime.hypervolume_glue({}, grid)


@pytest.fixture(scope="module")
def grid():
    return dtime.load_grid(PAPER, TAU_GRID)


def test_grid_text_runs_compare_and_budget_glue(grid):
    edge = load_extension(PAPER, "lower_edge")["runs20"]
    lines = dtime.grid_text(grid, edge).splitlines()
    assert lines[0] == "decision times " + ", ".join(f"{t:g}" for t in TAU_GRID)
    assert lines[1] == "and 0.01, 0.02, 0.05 at 20 runs per beta"
    same = dtime.runs_compare(edge[0.05], grid[0.05], 0.0)
    assert same.startswith("the best of 20 runs is the very table chosen from 100" if dtime.same_best_table(
        edge[0.05], grid[0.05], 0.0) else "the best of fewer runs is a different table")
    longer = dict(load_extension(PAPER, "observations")["paper"])
    lg = _gains(sorted(longer), [0.01] * len(longer))
    g = dtime.budget_glue(longer, lg, _gains([2.0], [0.0]), tau=2.0)
    assert (g["long_runs"], g["long_episodes"]) == (longer[0.3].seeds, longer[0.3].episodes)
    assert g["long_gains"] == listed(sorted(longer)) and g["long_moved"].startswith("The upper edge found above")
    with pytest.raises(ValueError, match="^tau:"):
        dtime.budget_glue(longer, lg, _gains([2.0], [0.0]), tau=0.7)


def test_choice_band_text_and_glue(grid):
    choices = {k: v[0.3] for k, v in load_extension(PAPER, "open_choices").items()}
    band = es.choice_band(grid[0.3], choices, 0.3)
    st, b = grid[0.3], int(np.flatnonzero(grid[0.3].betas == 0.3)[0])
    gain = st.best_minus(b, st.best_heuristic(b))["R_tot"]
    g = es.choice_band_glue(band)
    assert g["band_gain"] == gain and (g["band_lo"], g["band_hi"]) == band["band"]
    assert g["band_ratio"] == pytest.approx(100 * max(map(abs, band["band"])) / abs(gain), rel=1e-12)
    lines = es.choice_band_text(band).splitlines()
    assert len(lines) == len(choices) and lines[0].startswith(f"learned with {next(iter(choices))}: the gain at "
                                                              f"tau = 0.3, beta = 0.3 moves by")
    with pytest.raises(ValueError, match="^band:"):
        es.choice_band_glue({"band": (0, 0)})


def test_provenance_and_selection_text(paper):
    p = paper.provenance
    lines = claims.provenance_text(paper, "book/data/paper/morl_tau0.3.npz").replace("\n   ", " ").splitlines()
    assert lines[0] == (f"paper scale, book/data/paper/morl_tau0.3.npz: {paper.seeds} runs x {paper.episodes:,} "
                        f"episodes per beta, {paper.validate:,} selection and {paper.test.n:,} test flows")
    assert lines[1].endswith(f"tau = 0.3 took {p['wall_s'] / 60:.1f} min") and p["commit"][:10] in lines[1]
    bias, top = hl.selection_bias(paper), claims.top_tables(paper)
    text = claims.selection_text(paper, bias, top)
    assert f"  expected from the best-of-runs choice (null): {bias['expected']:+.4f}" in text.splitlines()
    assert all(len(line) <= 78 for line in text.splitlines())
    with pytest.raises(ValueError, match="^bias:"):
        claims.selection_text(paper, {}, top)
    with pytest.raises(ValueError, match="^study: must carry its provenance"):
        claims.provenance_text(dataclasses.replace(paper, provenance={}), "x")


def test_efficiency_table():
    eff = np.column_stack([np.linspace(0.5, 1.2, 16), np.full(16, 0.01)])
    table = claims.efficiency_table(eff, 8_192)
    assert len(table.rows) == 16 and table.rows[15] == ["15", "1.200 ± 0.010"]
    assert table.caption.endswith("8,192 test flows")
    with pytest.raises(ValueError, match="^n_flows:"):
        claims.efficiency_table(eff, 1)
    with pytest.raises(ValueError, match="^efficiency:"):
        claims.efficiency_table(eff[:, 0], 8_192)
