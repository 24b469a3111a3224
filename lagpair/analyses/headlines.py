"""The headline measures of chapters 7-9, each with one name, and their uncertainty: of the flows and of the
whole protocol.

Three measures of "how much learning gains", used the same way in the introduction and chapters 7 and 9:

* **the gain over naive at beta = 0** (:func:`gain_over_naive`): <R_tot> of the best learned policy minus
  naive's at beta = 0, relative to |naive| (the paper's "about 12%", Sec. 4.1);
* **the gain over the best heuristic at beta** (:func:`gain_over_best_heuristic`): the best learned policy
  minus the best of the 81 heuristics at that beta, in units of <R_tot> (the best of each chosen on the
  selection flows, both reported on the test flows);
* **the hypervolume gain** (:func:`lagpair.analyses.decision_time.hypervolumes`): the area that the best learned
  policies add to the heuristics' front.

Each is a paired difference on the study's test flows, whose standard error is the flow-sampling error of the
*chosen* policies.  The protocol's own spread -- how much the chosen policy changes when the whole protocol is
run again with other learning, selection and test flows -- is measured from replications with other study
seeds (:func:`protocol_spread`, data of ``lagpair reproduce --extension replications``); the shifts under the
choices the paper leaves open from ``--extension open_choices`` (:func:`open_choice_shifts`), reported beside an
answer's interval as a band and never pooled into a threshold (:mod:`lagpair.analyses.estimates`).
"""
from __future__ import annotations

import numpy as np

from lagpair.control.pareto import dominates
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW
from lagpair._runtime.checks import check_beta, check_count, check_finite, check_in_range, check_seed, fail
from lagpair.analyses.verdicts import Z, check_studies, check_study, check_study_dict, check_z, verdict

__all__ = ["HEADLINE_BETA", "gain_over_naive", "gain_over_best_heuristic", "dominated_count", "headlines",
           "protocol_spread", "spread_table", "open_choice_shifts", "shifts_table",
           "reversed_verdicts", "selection_bias", "study_beta_index", "selection_bias_glue", "spread_glue"]

#: The beta at which chapter 7 quotes the gain over the best heuristic (the middle of the swimming range at
#: tau = 0.3, below beta_c = 0.5).
HEADLINE_BETA = 0.3


def study_beta_index(study, beta: float) -> int:
    """The index of ``beta`` among the study's betas (ValueError naming ``beta`` if it is not one of them)."""
    beta = check_beta("beta", beta)
    hits = np.flatnonzero(np.isclose(study.betas, beta))
    if not hits.size:
        fail("beta", f"must be one of the study's betas {study.betas.tolist()}", beta)
    return int(hits[0])


def gain_over_naive(study, z: float = Z) -> dict:
    """The gain over naive at beta = 0 on the test flows: {"verdict" (absolute, a Verdict against 0),
    "relative" and "relative_stderr" (to |<R_tot>| of naive)}."""
    study, z = check_study(study), check_z(z)
    b = study_beta_index(study, 0.0)
    d = study.best_minus(b, NAIVE_ROW)
    base = abs(d["R_tot"] / d["relative"]) if d["relative"] else abs(study.baseline("naive", b)["R_tot"])
    v = verdict("gain over naive at beta = 0", d["R_tot"], d["R_tot_stderr"], z=z,
                labels=("better", "worse"), scale=f"{study.test.n:,} test flows", n=study.test.n)
    return {"verdict": v, "relative": d["R_tot"] / base, "relative_stderr": d["R_tot_stderr"] / base}


def gain_over_best_heuristic(study, beta: float, z: float = Z, threshold: float = 0.0):
    """The gain over the best heuristic at ``beta`` on the test flows, as a Verdict against ``threshold``."""
    study, z, threshold = check_study(study), check_z(z), check_finite("threshold", threshold)
    b = study_beta_index(study, beta)
    d = study.best_minus(b, study.best_heuristic(b))
    return verdict(f"gain over the best heuristic at beta = {float(beta):g}", d["R_tot"], d["R_tot_stderr"],
                   threshold, z, labels=("better", "worse"), scale=f"{study.test.n:,} test flows", n=study.test.n)


def dominated_count(study) -> int:
    """How many of the 81 heuristics a best learned policy dominates (point estimates on the test flows)."""
    study = check_study(study)
    best = study.test.mean[study.best_run, np.arange(study.betas.size)]
    return int(sum(any(dominates(p, h) for p in best) for h in study.test.heuristic_mean))


def headlines(study, beta: float = HEADLINE_BETA) -> dict:
    """The headline numbers of one study: "gain_over_naive" (relative) with "gain_over_naive_stderr", "gain"
    (over the best heuristic at ``beta``) with "gain_stderr", and "dominated" (of 81)."""
    g0 = gain_over_naive(study)
    gb = gain_over_best_heuristic(study, beta)
    return {"gain_over_naive": g0["relative"], "gain_over_naive_stderr": g0["relative_stderr"],
            "gain": gb.effect, "gain_stderr": gb.stderr, "dominated": dominated_count(study), "beta": float(beta)}


def protocol_spread(studies, beta: float = HEADLINE_BETA, level: float = 0.95) -> dict:
    """The headlines across independent replications of the whole protocol (studies with other seeds, at
    least 2, however many): per headline the values, their mean, the sample standard deviation (the protocol's
    spread, to set beside one study's flow stderr), the mean's stderr s / sqrt(n) and its t interval on n - 1
    degrees of freedom ("low", "high": mean -+ t_{1 - a/2, n - 1} s / sqrt(n), the interval of
    :func:`lagpair.analyses.estimates.replication_estimate`), and "flow_stderr" the typical flow stderr."""
    from scipy import stats

    level = check_in_range("level", level, 0.5, 1.0, high_open=True)
    studies = check_studies(studies)
    if len(studies) < 2:
        fail("studies", "must be at least 2 replications (studies with other seeds)", len(studies))
    if len({s.seed for s in studies}) != len(studies):
        fail("studies", "must have distinct seeds (independent replications)", [s.seed for s in studies])
    rows = [headlines(s, beta) for s in studies]
    out = {"seeds": [s.seed for s in studies], "beta": float(beta)}
    for key in ("gain_over_naive", "gain", "dominated"):
        vals = np.array([r[key] for r in rows], dtype=float)
        mean, sd = float(vals.mean()), float(vals.std(ddof=1))
        se = float(sd / np.sqrt(vals.size))
        half = float(stats.t.ppf(1 - (1 - level) / 2, vals.size - 1)) * se
        out[key] = {"values": vals.tolist(), "mean": mean, "sd": sd,
                    "mean_stderr": se, "low": mean - half, "high": mean + half,
                    "flow_stderr": (float(np.mean([r[key + "_stderr"] for r in rows]))
                                    if key + "_stderr" in rows[0] else None)}
    return out


_NAMES = {"gain_over_naive": "gain over naive at beta = 0", "gain": "gain over the best heuristic at beta = {beta:g}",
          "dominated": "heuristics dominated (of 81)"}


def _check_result(value, name: str, keys, of: str) -> dict:
    """``value`` a dict holding ``keys`` (the result of the function ``of``)."""
    if not isinstance(value, dict) or any(k not in value for k in keys):
        fail(name, f"must be a result of {of}", type(value).__name__)
    return value


_SHIFT_KEYS = ("gain_over_naive", "gain_over_naive_shift", "gain_over_naive_shift_stderr", "gain", "gain_shift",
               "gain_shift_stderr", "dominated", "dominated_shift")


def _fmt(key, x):
    return f"{100 * x:.2f}%" if key == "gain_over_naive" else (f"{x:.0f}" if key == "dominated" else f"{x:+.4f}")


def spread_table(spread: dict):
    """:func:`protocol_spread` as a :class:`~lagpair.analyses.tables.Table`: one column per headline, one row per
    replication (seed), then the mean, its 95% interval, the protocol's standard deviation and one study's flow
    stderr (a table as narrow as the page however many replications there are)."""
    from lagpair.analyses.tables import Table

    _check_result(spread, "spread", ("seeds", "beta", "gain_over_naive", "gain", "dominated"), "protocol_spread")
    keys = ("gain_over_naive", "gain", "dominated")
    results = [_check_result(spread[key], "spread", ("values", "mean", "sd", "low", "high", "flow_stderr"),
                             "protocol_spread") for key in keys]
    rows = [[f"seed {seed}"] + [_fmt(key, r["values"][k]) for key, r in zip(keys, results)]
            for k, seed in enumerate(spread["seeds"])]
    rows.append(["mean"] + [_fmt(key, r["mean"]) for key, r in zip(keys, results)])
    rows.append(["95% interval"] + [f"{_fmt(key, r['low'])} to {_fmt(key, r['high'])}"
                                    for key, r in zip(keys, results)])
    rows.append(["protocol sd"] + [_fmt(key, r["sd"]).lstrip("+") for key, r in zip(keys, results)])
    rows.append(["flow stderr"] + ["-" if r["flow_stderr"] is None else _fmt(key, r["flow_stderr"]).lstrip("+")
                                   for key, r in zip(keys, results)])
    n = len(spread["seeds"])
    header = ["replication"] + [_NAMES[key].format(beta=spread["beta"]) for key in keys]
    return Table(header, rows, f"test flows of each replication; the mean's t interval on {n - 1} degrees of "
                               f"freedom; protocol sd: the standard deviation over the replications")


def shifts_table(shifts: dict, beta: float = HEADLINE_BETA):
    """:func:`open_choice_shifts` as a :class:`~lagpair.analyses.tables.Table`: per variant each headline and its
    shift (+- stderr)."""
    from lagpair.analyses.tables import Table

    beta = check_beta("beta", beta)
    if not isinstance(shifts, dict):
        fail("shifts", "must be a result of open_choice_shifts", type(shifts).__name__)
    for r in shifts.values():
        _check_result(r, "shifts", _SHIFT_KEYS, "open_choice_shifts")
    rows = [[name, f"{100 * r['gain_over_naive']:.2f}%",
             f"{100 * r['gain_over_naive_shift']:+.2f}% ± {100 * r['gain_over_naive_shift_stderr']:.2f}%",
             f"{r['gain']:+.4f}", f"{r['gain_shift']:+.4f} ± {r['gain_shift_stderr']:.4f}", str(r["dominated"]),
             f"{r['dominated_shift']:+d}"] for name, r in shifts.items()]
    return Table(["learned with", "gain over naive at beta = 0", "shift", f"gain over the best heuristic at "
                  f"beta = {beta:g}", "shift", "dominated", "shift"], rows,
                 "tau = 0.3, paper scale, test flows; a shift's stderr combines the two studies' flow stderrs")


def open_choice_shifts(baseline, variants: dict, beta: float = HEADLINE_BETA) -> dict:
    """How the headlines move when tau = 0.3 is learned again under another value of a choice the paper
    leaves open: {variant: {"gain_over_naive", "gain", "dominated", and each shift from ``baseline`` with its
    stderr (the two studies' flow stderrs combined: the variants' flows are the baseline's, but their
    co-moments across studies are not stored, so the combination is an upper bound)}}, plus
    "gain_shifts" (variant, beta) -> shift of the gain over the best heuristic at every beta."""
    base = headlines(check_study(baseline, "baseline"), beta)
    out = {}
    for name, st in check_study_dict(variants, "variants", "variant").items():
        h = headlines(st, beta)
        row = dict(h)
        for key in ("gain_over_naive", "gain"):
            row[key + "_shift"] = h[key] - base[key]
            row[key + "_shift_stderr"] = float(np.hypot(h[key + "_stderr"], base[key + "_stderr"]))
        row["dominated_shift"] = h["dominated"] - base["dominated"]
        out[name] = row
    return out


def reversed_verdicts(baseline, variants: dict, z: float = Z) -> list:
    """The verdicts of chapter 7 that a variant reverses: for the gain over naive at beta = 0 and the gain over
    the best heuristic at every beta, each variant's answer against ``baseline``'s (both
    :class:`~lagpair.analyses.verdicts.Verdict` against 0 at ``z``).  Returns [(variant, question, baseline answer,
    variant answer)] for every answer that differs (an empty list: no choice changes a verdict)."""
    def answers(st):
        out = {"gain over naive at beta = 0": gain_over_naive(st, z)["verdict"].answer}
        for b in st.betas:
            out[f"gain over the best heuristic at beta = {float(b):g}"] = gain_over_best_heuristic(st, b, z).answer
        return out

    z = check_z(z)
    base = answers(check_study(baseline, "baseline"))
    changed = []
    for name, st in check_study_dict(variants, "variants", "variant").items():
        for q, a in answers(st).items():
            if q in base and a != base[q]:
                changed.append((name, q, base[q], a))
    return changed


def selection_bias(study, draws: int = 4000, seed: int = 0, z: float = Z) -> dict:
    """The selection bias of the best-of-K choice, one definition: how much larger the chosen policy's margin
    over passive is on the selection flows that chose it than on the independent test flows (the margin, a
    paired difference, removes what the two sets of flows differ by for every policy), averaged over the
    betas where the best policy swims.

    Its expected size if the runs' tables differ as measured (the null of a best-of-K choice among noisy
    estimates): each distinct table of a beta is given its test-flow margin as its true value and an
    independent normal selection error with the stderr of the chosen policy's paired margin; the expected bias
    is the mean error of the table that wins, over ``draws`` draws (independent errors are an upper estimate:
    tables that share flows share part of their errors).  Returns {"bias", "stderr", "expected", "betas",
    "verdict" (bias against 0), "can_see_expected" (whether the expected bias exceeds the detectable size)}.
    """
    study, z = check_study(study), check_z(z)
    draws = check_count("draws", draws, 2)
    rng = np.random.Generator(np.random.PCG64(check_seed("seed", seed)))
    swimming = [b for b in range(study.betas.size) if np.any(study.best_policies[b] != 0)]
    if not swimming:
        fail("study", "must have a beta whose best policy swims (passive everywhere has no selection)", 0)
    bias, var, expected = [], [], []
    for b in swimming:
        p = study.selection_bias(b)["paired"]
        bias.append(p["bias"])
        var.append(p["bias_stderr"] ** 2)
        tables, first = np.unique(study.policies[:, b], axis=0, return_index=True)
        true = study.test.R_tot[first, b]  # each distinct table's <R_tot> on the test flows
        se = study.selection.minus_heuristics_stderr[b, PASSIVE_ROW]
        err = se * rng.standard_normal((draws, true.size))
        win = np.argmax(true + err, axis=1)
        expected.append(float(np.mean(err[np.arange(draws), win])))
    mean = float(np.mean(bias))
    stderr = float(np.sqrt(np.sum(var)) / len(bias))
    v = verdict("selection bias (margin over passive, selection - test)", mean, stderr, z=z,
                scale=f"{study.seeds} runs, {study.validate:,} selection and {study.test.n:,} test flows")
    exp = float(np.mean(expected))
    return {"bias": mean, "stderr": stderr, "expected": exp, "betas": [float(study.betas[b]) for b in swimming],
            "verdict": v, "can_see_expected": bool(exp > v.detectable)}


def selection_bias_glue(study, bias: dict | None = None) -> dict:
    """The selection bias of ``study`` (``bias``, the result of :func:`selection_bias`, computed if None) as the
    values chapter 7 glues: its mean and stderr ("mean", "se"), its expected size under the null ("expected"),
    what the test detects ("detectable", z stderr) and its answer ("answer"), whether it "can" or "cannot" see
    a bias of the expected size ("can"), and by how much passive's <R_tot> differs between the selection and
    the test flows, with its stderr ("offset", "offset_se": the offset the margin over passive removes)."""
    study = check_study(study)
    bias = selection_bias(study) if bias is None else _check_result(
        bias, "bias", ("bias", "stderr", "expected", "verdict", "can_see_expected"), "selection_bias")
    offset = study.selection_bias(0)["offset"]
    v = bias["verdict"]
    return {"mean": float(bias["bias"]), "se": float(bias["stderr"]), "expected": float(bias["expected"]),
            "detectable": float(v.detectable), "answer": v.answer,
            "can": "can" if bias["can_see_expected"] else "cannot",
            "offset": float(offset["bias"]), "offset_se": float(offset["bias_stderr"])}


def spread_glue(spread: dict, replications: dict, paper_relative: float = 0.12) -> dict:
    """The protocol's spread over the replications (``spread`` of :func:`protocol_spread`) as the values
    chapter 7 glues, the gain over naive in percent: per headline ("gain_over_naive", "gain", "dominated")
    its mean, standard deviation and 95% interval ("<key>_mean", "_sd", "_low", "_high"), the lowest and the
    highest replication ("_min", "_max"), the standard deviation in units of one study's flow stderr
    ("_ratio", where there is one) and the chi-square interval of the standard deviation from
    ``replications`` (the result of :func:`lagpair.analyses.estimates.replications` on the same studies:
    "_sd_lo", "_sd_hi"); the number of replications and its degrees of freedom ("n", "dof"); and whether the
    paper's ``paper_relative`` (about 12%) lies inside the interval of the gain over naive ("vs12")."""
    from lagpair.analyses.tables import Prose

    keys = ("gain_over_naive", "gain", "dominated")
    _check_result(spread, "spread", ("seeds",) + keys, "protocol_spread")
    _check_result(replications, "replications", ("n",) + keys, "estimates.replications")
    paper_relative = check_finite("paper_relative", paper_relative)
    if replications["n"] != len(spread["seeds"]):
        fail("replications", f"must be of the {len(spread['seeds'])} studies of spread", replications["n"])
    out = {}
    for key in keys:
        r = spread[key]
        scale = 100 if key == "gain_over_naive" else 1
        for stat in ("mean", "sd", "low", "high"):
            out[f"{key}_{stat}"] = scale * r[stat]
        out[f"{key}_min"], out[f"{key}_max"] = scale * min(r["values"]), scale * max(r["values"])
        if r["flow_stderr"] is not None:
            out[f"{key}_ratio"] = r["sd"] / r["flow_stderr"]
        sd_lo, sd_hi = replications[key]["sd_interval"]
        out[f"{key}_sd_lo"], out[f"{key}_sd_hi"] = scale * sd_lo, scale * sd_hi
    n = len(spread["seeds"])
    out["n"], out["dof"] = n, n - 1
    inside = spread["gain_over_naive"]["low"] <= paper_relative <= spread["gain_over_naive"]["high"]
    out["vs12"] = Prose("inside this interval" if inside else "outside this interval")
    return out
