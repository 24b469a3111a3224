"""The paper's claims about the learned policies (Sec. 4.1), measured on a :class:`~lagpair.study.result.Study`.

Four claims, each with a verdict that counts a difference only beyond ``z``
paired standard errors (common random numbers, :mod:`lagpair.study.validation`), all
judged on the study's **test** flows, which did not choose the best learned
policy nor the best heuristic (chosen on the selection flows):

1. at beta = 0 the best learned policy beats naive (paper: by about 12%);
2. learned policies match or beat every one of the 81 heuristics, at every beta;
3. for beta >= beta_c = f / lam_norm (Sec. 4.2, :func:`lagpair.chaos.theory.beta_c`,
   with f and lam_norm of the study's configuration) the best policy is passive;
4. the policies counter-rotate where the flow contracts and rotates strongly (checked over all 16 states:
   :func:`lagpair.analyses.mechanism.counter_rotation_table`; the mechanism in :func:`lagpair.analyses.mechanism.mechanism_summary`).

Chapter 7 prints :func:`claims_report`.
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.checks import fail
from lagpair.analyses.headlines import dominated_count, gain_over_best_heuristic, gain_over_naive
from lagpair.analyses.mechanism import counter_rotation_line, counter_rotation_table
from lagpair.control.pareto import dominates
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, heuristic_codes
from lagpair.chaos.theory import beta_c as critical_beta
from lagpair.analyses.tables import Prose, Table, listed, wrap_lines
from lagpair.study.reproduce import portable_command
from lagpair.analyses.verdicts import MAX_Z, NOT_RESOLVED, check_study, check_z, verdict

__all__ = ["CONTRACTING_ROTATING", "claims", "claims_report", "results_table", "heights_above_tau0_line", "tau0_line_verdicts", "summary_values",
           "verdict_lists", "top_tables", "VERDICT_WORDS", "verdict_clause", "summary_glue", "top_tables_glue",
           "tau0_line_glue", "counter_rotation_glue", "grid_text",
           "provenance_text", "selection_text", "efficiency_table", "run_text", "scale_comparison"]


#: States with strong contraction or weak contraction and a strong rotation: (level_par, level_perp) =
#: (0, 0), (0, 3), (1, 0), (1, 3), where the paper reports counter-rotation.
CONTRACTING_ROTATING = (0, 3, 4, 7)


def _verdict(diff, se, z):
    """"better", "worse" or "not resolved at this scale" (:mod:`lagpair.analyses.verdicts`), "identical" for one table."""
    if se == 0.0 and diff == 0.0:
        return "identical"
    return verdict("difference", diff, se, z=z, labels=("better", "worse")).answer


def _z_score(diff, se) -> float:
    """diff / se; 0 for one table against itself (0 / 0); an exact nonzero difference (se = 0) has no finite
    z, and is given as +-MAX_Z stderr (the largest z a verdict takes)."""
    if se > 0:
        return float(diff / se)
    return 0.0 if diff == 0 else float(np.sign(diff) * MAX_Z)


def claims(study, z: float = 3.0) -> dict:
    """The paper's claims about the learned policies (Sec. 4.1), measured on ``study``, with verdicts.

    A difference counts when it exceeds ``z`` paired standard errors.
    Keys: "config" (the study's configuration), "beta0_vs_naive" (paper: about 12% better),
    "vs_best_heuristic" (one row per beta; paper: learned policies match or beat every
    heuristic), "dominance" (point estimates of the objective vectors (<R_lambda>, <R_E>)),
    "large_beta" (rows for beta >= beta_c = f/lam_norm; paper: passive), "counter_rotation"
    (rows per beta; paper: counter-rotation where the flow contracts and rotates strongly).
    """
    study, z = check_study(study), check_z(z)
    config = study.config
    out = {"z": z, "config": config.to_dict(), "flows": "test",
           "scale": {"tau": study.tau, "seeds": study.seeds, "episodes": study.episodes, "validate": study.validate,
                     "test": study.test.n}}
    betas = study.betas
    zero = np.flatnonzero(betas == 0.0)
    if zero.size:
        d = study.best_minus(int(zero[0]), NAIVE_ROW)
        out["beta0_vs_naive"] = {**d, "z_score": _z_score(d["R_tot"], d["R_tot_stderr"]),
                                 "verdict": _verdict(d["R_tot"], d["R_tot_stderr"], z), "paper_relative": 0.12}
    rows = []
    for b, beta in enumerate(betas):
        h = study.best_heuristic(b)
        d = study.best_minus(b, h)
        rows.append({"beta": float(beta), "best_heuristic": heuristic_codes()[h].tolist(), **d,
                     "verdict": _verdict(d["R_tot"], d["R_tot_stderr"], z)})
    out["vs_best_heuristic"] = rows
    best = study.test.mean[study.best_run, np.arange(betas.size)]  # objective vectors (R_lambda, R_E)
    heur = study.test.heuristic_mean
    dominated_l = [b for b in range(best.shape[0]) if any(dominates(hq, best[b]) for hq in heur)]
    out["dominance"] = {"heuristics_dominated_by_best_learned": dominated_count(study),
                        "best_learned_dominated_by_a_heuristic": [float(betas[b]) for b in dominated_l]}
    beta_c = critical_beta(config.f, config.lam_norm)
    out["beta_c"] = beta_c
    large = []
    for b in np.flatnonzero(betas >= beta_c):
        pol = study.best_policies[b]
        d = study.best_minus(int(b), PASSIVE_ROW)
        large.append({"beta": float(betas[b]), "is_passive": bool(np.all(pol == 0)),
                      "swimming_states": int(np.count_nonzero(pol)), **d,
                      "verdict": _verdict(d["R_tot"], d["R_tot_stderr"], z)})
    out["large_beta"] = large
    cr_rows = counter_rotation_table(study).summary()  # all 16 states, contracting and expanding
    out["counter_rotation"] = cr_rows
    return out


def claims_report(study, z: float = 3.0) -> str:
    """:func:`claims` as a short text report (the numbers printed by chapter 7), its lines folded at the
    book's text column (:func:`lagpair.analyses.tables.wrap_lines`)."""
    c = claims(study, z)
    s = c["scale"]
    lines = [f"scale: tau = {s['tau']:g}, {s['seeds']} runs x {s['episodes']:,} episodes per beta, "
             f"best chosen on {s['validate']:,} selection flows, judged on {s['test']:,} test flows; "
             f"a difference counts beyond {z:g} paired stderr"]
    if "beta0_vs_naive" in c:
        d = c["beta0_vs_naive"]
        lines.append(f"1. beta = 0, best learned - naive: {d['R_tot']:+.4f} +- {d['R_tot_stderr']:.4f} "
                     f"({100 * d['relative']:+.1f}% of |naive|, {d['z_score']:.1f} stderr; paper ~ +12%): {d['verdict']}")
    lines.append("2. best learned - best heuristic, per beta:")
    for r in c["vs_best_heuristic"]:
        lines.append(f"   beta = {r['beta']:<5g} {r['R_tot']:+.4f} +- {r['R_tot_stderr']:.4f}  "
                     f"(heuristic {tuple(r['best_heuristic'])})  {r['verdict']}")
    dm = c["dominance"]
    lines.append(f"   heuristics dominated by a best learned policy: {dm['heuristics_dominated_by_best_learned']} of 81; "
                 f"best learned policies dominated by a heuristic: {dm['best_learned_dominated_by_a_heuristic'] or 'none'}")
    lines.append(f"3. beta >= beta_c = f/lambda_norm = {c['beta_c']:.3g}: is the best learned policy passive? Per "
                 f"beta: passive or not, the number of states it swims in, best learned - passive")
    for r in c["large_beta"]:
        lines.append(f"   beta = {r['beta']:<5g} {str(r['is_passive']):5s} swims in {r['swimming_states']:2d} "
                     f"states; {r['R_tot']:+.4f} +- {r['R_tot_stderr']:.4f}  {r['verdict']}")
    lines.append("4. counter-rotation over the 16 states, per beta: the best table's counter-rotating states "
                 "[contracting | expanding]; the share of the runs' states that counter-rotate (+- stderr "
                 "over runs), contracting / expanding")
    lines += ["   " + counter_rotation_line(r) for r in c["counter_rotation"]]
    return wrap_lines("\n".join(lines))


def results_table(study) -> Table:
    """Per beta, on the test flows: the best learned <R_tot> (+- stderr), naive, passive, the best heuristic (chosen
    on the selection flows) and the relative improvements best - naive and best - passive (chapter 7's table),
    as a :class:`~lagpair.analyses.tables.Table` whose caption names the study's scale, runs and flows."""
    study = check_study(study)
    rows = []
    for b, beta in enumerate(study.betas):
        best, nv, ps = study.best(b), study.baseline("naive", b), study.baseline("passive", b)
        h = study.best_heuristic(b)
        dn, dp = study.best_minus(b, NAIVE_ROW), study.best_minus(b, PASSIVE_ROW)
        code = "".join(str(a) for a in heuristic_codes()[h])
        rows.append([f"{beta:.2f}", f"{best['R_tot']:+.3f} ± {best['R_tot_stderr']:.3f}", f"{nv['R_tot']:+.3f}",
                     f"{ps['R_tot']:+.3f}", f"{study.heuristic_R_tot(beta)[0][h]:+.3f} ({code})",
                     f"{100 * dn['relative']:+.1f}%", f"{100 * dp['relative']:+.1f}%"])
    header = ["$\\beta$", "best learned $\\langle R_{tot}\\rangle$", "naive", "passive", "best heuristic",
              "best - naive", "best - passive"]
    return Table(header, rows, f"{study.scale} scale: {study.seeds} runs x {study.episodes:,} episodes per beta; "
                               f"chosen on {study.validate:,} selection flows, shown on {study.test.n:,} test "
                               f"flows, seed {study.seed}")


def heights_above_tau0_line(study, flows: str = "test"):
    """Height of each best learned policy above the tau -> 0 line of Eq. (linearity_Rlambda_Re), with its paired
    stderr, on the study's ``flows``: (B, 2) rows (height, stderr).

    The height <R_lambda> + lambda + (f/lambda_norm) <R_E>, with the intercept -lambda taken as the passive
    <R_lambda> on the same flows, is exactly <R_tot>(beta_c) of the policy minus that of passive (R_E = 0),
    so it is a paired difference on common flows, read off the study's co-moments
    (:meth:`lagpair.study.result.Validated.best_minus_heuristics`).
    """
    study = check_study(study)
    bc = critical_beta(study.config.f, study.config.lam_norm)
    v = study.flows(flows)
    rows = []
    for b in range(len(study.betas)):
        mean, se = v.best_minus_heuristics(b, bc)
        rows.append((mean[PASSIVE_ROW], se[PASSIVE_ROW]))
    return np.array(rows)


def tau0_line_verdicts(study, flows: str = "test", z: float = 3.0) -> list:
    """Per beta, "is the best learned policy above the tau -> 0 line?" as a
    :class:`~lagpair.analyses.verdicts.Verdict` of its height (:func:`heights_above_tau0_line`) against 0, labels
    "above" / "below"; a passive best policy is on the line exactly (stderr 0, "not resolved")."""
    z = check_z(z)
    h = heights_above_tau0_line(study, flows)
    return [verdict(f"height above the tau -> 0 line at beta = {b:g}", hb, se, z=z, labels=("above", "below"),
                    scale=f"{study.flows(flows).n:,} {flows} flows", n=study.flows(flows).n)
            for b, (hb, se) in zip(study.betas, h)]


def summary_values(study, z: float = 3.0) -> dict:
    """The numbers chapter 7 quotes from the claims of one study (test flows): the gain over naive at beta = 0
    in percent ("beta0_pct", "beta0_pct_se", "beta0_vs12_z": its distance from the paper's 12% in stderr), the
    gain over the best heuristic at beta = 0.3 ("b03", "b03_se"), the dominated heuristics ("dominated"),
    and the betas of each verdict against the best heuristic and against passive (lists)."""
    study, z = check_study(study), check_z(z)
    g0 = gain_over_naive(study, z)
    rel, rel_se = 100 * g0["relative"], 100 * g0["relative_stderr"]
    b03 = gain_over_best_heuristic(study, 0.3, z)
    out = {"beta0_pct": rel, "beta0_pct_se": rel_se, "beta0_vs12_z": (rel - 12) / rel_se, "b03": b03.effect,
           "b03_se": b03.stderr, "dominated": dominated_count(study)}
    out.update({k.replace(" ", "_"): v for k, v in verdict_lists(study, z).items()})
    return out


def verdict_lists(study, z: float = 3.0) -> dict:
    """The betas where the best learned policy is "better", "worse", "not resolved at this scale" or "identical" compared
    with the best heuristic (chosen on the selection flows), and where it is worse than passive, on the test flows
    (a difference counts beyond ``z`` paired stderr)."""
    c = claims(study, z)
    out = {v: [r["beta"] for r in c["vs_best_heuristic"] if r["verdict"] == v]
           for v in ("better", "worse", NOT_RESOLVED, "identical")}
    out["worse_than_passive"] = []
    for b, beta in enumerate(study.betas):
        d = study.best_minus(b, PASSIVE_ROW)
        if _verdict(d["R_tot"], d["R_tot_stderr"], z) == "worse":
            out["worse_than_passive"].append(float(beta))
    return out


def top_tables(study) -> dict:
    """What the selection of the best run chooses among, per beta: the number of distinct tables the K runs
    ended in, and the number of states in which the chosen table and the runner-up (the best other distinct
    table on the selection flows) differ.  Returns {"betas", "distinct", "states_differing"} (lists; None
    where all runs ended in one table)."""
    study = check_study(study)
    out = {"betas": [float(b) for b in study.betas], "distinct": [], "states_differing": []}
    for b in range(study.betas.size):
        tables, inverse = np.unique(study.policies[:, b], axis=0, return_inverse=True)
        inverse = inverse.ravel()
        value = np.array([study.selection.R_tot[inverse == t, b].max() for t in range(len(tables))])
        order = np.argsort(value)[::-1]
        out["distinct"].append(len(tables))
        out["states_differing"].append(int(np.count_nonzero(tables[order[0]] != tables[order[1]]))
                                       if len(tables) > 1 else None)
    return out


# ---------------------------------------------------------------------------
# the values chapter 7 glues into its prose
# ---------------------------------------------------------------------------

#: The verdicts against the best heuristic (and passive), each as the clause that states it (chapter 7, claim 2).
VERDICT_WORDS = (
    ("better", "beats the best heuristic beyond three paired standard errors at β = {}"),
    ("not_resolved_at_this_scale", "is not resolved from it at {}"),
    ("identical", "is identical to it (the same table: passive) at {}"),
    ("worse", "is worse than it at {}"),
    ("worse_than_passive", "loses to passive at {}"),
)


def verdict_clause(values: dict) -> Prose:
    """The verdicts of :func:`summary_values` (its lists of betas per verdict) as one clause, "beats the best
    heuristic ... at β = 0, 0.1; is not resolved from it at 0.8, and is identical to it ... at 1" (chapter 7),
    "has no verdict" when every list is empty."""
    if not isinstance(values, dict) or any(key not in values for key, _ in VERDICT_WORDS):
        fail("values", "must be a result of summary_values", type(values).__name__)
    parts = [words.format(listed(values[key])) for key, words in VERDICT_WORDS if values[key]]
    if len(parts) > 1:
        parts = ["; ".join(parts[:-1]) + ", and " + parts[-1]]
    return Prose(parts[0] if parts else "has no verdict")


def summary_glue(study, z: float = 3.0) -> dict:
    """:func:`summary_values` as the values a page glues: numbers as Python floats and ints, each list of betas
    as a phrase (:func:`lagpair.analyses.tables.listed`), and "verdicts", the verdicts as one clause
    (:func:`verdict_clause`)."""
    values = summary_values(study, z)
    out = {key: listed(v) if isinstance(v, list) else (v.item() if isinstance(v, np.generic) else v)
           for key, v in values.items()}
    out["verdicts"] = verdict_clause(values)
    return out


def top_tables_glue(top: dict, betas) -> dict:
    """Over the ``betas`` where the best policy swims (the betas of :func:`lagpair.analyses.headlines.selection_bias`),
    what :func:`top_tables` found: the fewest and the most distinct tables the runs ended in ("distinct_min",
    "distinct_max") and the median number of states in which the chosen and the runner-up table differ
    ("states", over the betas with a runner-up)."""
    if not isinstance(top, dict) or any(k not in top for k in ("betas", "distinct", "states_differing")):
        fail("top", "must be a result of top_tables", type(top).__name__)
    swim = [i for i, b in enumerate(top["betas"]) if b in list(betas)]
    if not swim:
        fail("betas", f"must hold at least one beta of {top['betas']}", betas)
    distinct = [top["distinct"][i] for i in swim]
    states = [top["states_differing"][i] for i in swim if top["states_differing"][i]]
    return {"distinct_min": int(min(distinct)), "distinct_max": int(max(distinct)),
            "states": float(np.median(states)) if states else 0.0}


def tau0_line_glue(study, efficiency, z: float = 3.0) -> dict:
    """What chapter 7 says about the tau -> 0 line of Eq. (linearity_Rlambda_Re), on the test flows: the betas
    where the best learned policy lies above the line and below it beyond ``z`` paired stderr ("above",
    "below", phrases), the most significant height ("above_max", its z "above_max_z", its beta
    "above_max_beta") and that height in percent of the range of <R_lambda> the best policies span
    ("above_frac"); from ``efficiency`` ((16, 2) rows (efficiency, stderr) of
    :func:`lagpair.analyses.mechanism.swimming_efficiency`) the states where naive swimming buys more than the
    line's rate beyond ``z`` stderr ("eff_states") and the largest of those efficiencies ("eff_max", 1 if
    none); and the states the best table of beta = 0.6 swims in ("swim_06", "no state" if none)."""
    study = check_study(study)
    eff = np.asarray(efficiency, dtype=float)
    if eff.ndim != 2 or eff.shape[1] != 2 or not np.all(np.isfinite(eff)):
        fail("efficiency", "must be rows (efficiency, stderr) of swimming_efficiency", np.shape(efficiency))
    line = tau0_line_verdicts(study, z=z)
    betas = [float(b) for b in study.betas]
    top = max(line, key=lambda v: v.effect / v.stderr if v.stderr else 0.0)
    span = np.ptp(study.test.mean[study.best_run, np.arange(len(betas)), 0])
    over = [s for s, (e, se) in enumerate(eff) if e - 1 > z * se]
    b6 = int(np.flatnonzero(study.betas == 0.6)[0]) if np.any(study.betas == 0.6) else None
    swim6 = [] if b6 is None else np.flatnonzero(study.best_policies[b6]).tolist()
    return {"above": listed([b for b, v in zip(betas, line) if v.answer == "above"]),
            "above_max": float(top.effect), "above_max_z": float(top.effect / top.stderr),
            "above_max_beta": betas[line.index(top)],
            "below": listed([b for b, v in zip(betas, line) if v.answer == "below"]),
            "above_frac": float(100 * top.effect / span), "eff_states": listed(over),
            "eff_max": float(eff[over, 0].max()) if over else 1.0, "swim_06": listed(swim6, none="no state")}


def counter_rotation_glue(mech, betas: dict) -> dict:
    """What chapter 7 says about claim 4 from ``mech`` (a :class:`~lagpair.analyses.mechanism.Mechanism` of
    :func:`lagpair.analyses.mechanism.mechanism_summary`): for each ``betas`` entry {tag: beta}, the states
    where the best table counter-rotates ("<tag>_states", a phrase), the counterfactual gain in alignment over
    the naive action there with its stderr and the verdict ("<tag>_da", "<tag>_da_se", "<tag>_answer"), and
    the counterfactual change of the log growth of the separation ("<tag>_dg", "<tag>_dg_se"); and the share
    of the runs' contracting and expanding states that counter-rotate at the first beta of the table
    ("share_con", "share_exp")."""
    from lagpair.analyses.mechanism import Mechanism

    if not isinstance(mech, Mechanism):
        fail("mech", "must be a result of mechanism_summary", type(mech).__name__)
    if not isinstance(betas, dict) or not betas:
        fail("betas", "must be a non-empty dict {tag: beta}", betas)
    al, out = mech.alignment, {}
    for tag, beta in betas.items():
        p = mech.row(beta)
        states = al.counter_rotating_states(p)
        v = al.verdict(p)
        g, gs = al.counterfactual(p, states, "growth")
        out.update({f"{tag}_states": listed(states), f"{tag}_da": float(v.effect), f"{tag}_da_se": float(v.stderr),
                    f"{tag}_answer": v.answer, f"{tag}_dg": g, f"{tag}_dg_se": gs})
    share = mech.table.summary()[0]
    out["share_con"] = share["contracting"]["share_runs"]
    out["share_exp"] = share["expanding"]["share_runs"]
    return out


def efficiency_table(efficiency, n_flows: int) -> Table:
    """The efficiency of naive swimming per state (``efficiency``: (16, 2) rows (efficiency, stderr) of
    :func:`lagpair.analyses.mechanism.swimming_efficiency` on ``n_flows`` test flows) as chapter 7's table:
    the reduction of ln|R| over one interval against passive, in units of the tau -> 0 line's 2 f tau."""
    eff = np.asarray(efficiency, dtype=float)
    if eff.ndim != 2 or eff.shape[1] != 2 or not np.all(np.isfinite(eff)):
        fail("efficiency", "must be rows (efficiency, stderr) of swimming_efficiency", np.shape(efficiency))
    if isinstance(n_flows, bool) or not isinstance(n_flows, (int, np.integer)) or n_flows < 2:
        fail("n_flows", "must be an integer >= 2 (the flows the efficiency was measured on)", n_flows)
    return Table(["state", "efficiency of naive swimming (line: 1)"],
                 [[str(s), f"{e:.3f} ± {se:.3f}"] for s, (e, se) in enumerate(eff)],
                 f"ln|R| reduced over one interval against passive, in units of 2 f tau; {n_flows:,} test flows")


def grid_text(study) -> str:
    """The study's grid of betas and beta_c = f / lambda_norm of the tau -> 0 theory (Sec. 4.2), as chapter 7
    prints them."""
    study = check_study(study)
    bc = critical_beta(study.config.f, study.config.lam_norm)
    grid = tuple(float(b) for b in study.betas)
    return f"beta grid ({len(grid)} values):\n  {grid}\nbeta_c = f / lambda_norm = {bc:g}"


def provenance_text(study, name) -> str:
    """Where a committed study comes from, as chapter 7 prints it: its scale and file ``name`` (a path relative
    to the project), runs x episodes per beta and its flows; the command that made it, the package version and
    commit, the machine's cores, the date and the wall time, folded at the book's text column."""
    study = check_study(study)
    p = study.provenance
    if any(k not in p for k in ("command", "lagpair", "commit", "machine", "date", "wall_s")):
        fail("study", "must carry its provenance (command, version, commit, machine, date, wall time)", sorted(p))
    return wrap_lines("\n".join([
        f"{study.scale} scale, {name}: {study.seeds} runs x {study.episodes:,} episodes per beta, "
        f"{study.validate:,} selection and {study.test.n:,} test flows",
        f"made by `{portable_command(p['command'])}` (lagpair {p['lagpair']}, commit {p['commit'][:10]}) on a "
        f"{p['machine']['cores']}-core machine, {p['date']}; tau = {study.tau:g} took {p['wall_s'] / 60:.1f} min"]))


def selection_text(study, bias: dict, top: dict) -> str:
    """The selection of the best run, as chapter 7 prints it: the verdict on the selection bias and its
    expected size under the null (``bias``, :func:`lagpair.analyses.headlines.selection_bias`), the distinct
    tables the runs of each beta ended in and the states in which the chosen and the runner-up table differ
    (``top``, :func:`top_tables`), folded at the book's text column."""
    study = check_study(study)
    if not isinstance(bias, dict) or any(k not in bias for k in ("verdict", "expected")):
        fail("bias", "must be a result of headlines.selection_bias", type(bias).__name__)
    if not isinstance(top, dict) or any(k not in top for k in ("distinct", "states_differing")):
        fail("top", "must be a result of top_tables", type(top).__name__)
    return "\n".join([wrap_lines(f"{study.scale} scale, {bias['verdict'].text()}"),
                      f"  expected from the best-of-runs choice (null): {bias['expected']:+.4f}",
                      wrap_lines(f"{study.scale} scale, distinct tables among the {study.seeds} runs: "
                                 f"{top['distinct']}"),
                      wrap_lines(f"states in which the chosen and the runner-up table differ: "
                                 f"{top['states_differing']}")])


def run_text(study) -> str:
    """What a study's run cost, from its timings: runs x episodes x betas and the learning time, the distinct
    policies and the flows they were validated on and the validation time (chapter 7's book-scale run)."""
    study = check_study(study)
    t = study.timings
    if any(k not in t for k in ("learning_s", "validation_s", "distinct_policies", "total_s")):
        fail("study", "must carry the timings of its run (a study just run, or saved with timings)", sorted(t))
    return wrap_lines(f"{study.scale} scale: {study.seeds} runs x {study.episodes:,} episodes x "
                      f"{len(study.betas)} betas in {t['learning_s']:.0f} s; {t['distinct_policies']} distinct "
                      f"policies + 81 heuristics on {study.validate:,} selection and {study.test.n:,} test flows "
                      f"in {t['validation_s']:.0f} s")


def scale_comparison(study, paper, z: float = 3.0) -> dict:
    """Chapter 7's comparison of a smaller study (the book's scale) with the paper-scale one, as the values it
    glues: the smaller run's wall time ("book_s"), its gain over naive at beta = 0 and over the best heuristic
    at beta = 0.3 with their stderrs and the dominated count ("book_beta0_pct", ..., "book_dominated"), its
    verdicts as one clause ("book_verdicts"), how much wider its stderr at beta = 0.3 is ("book_se_ratio") for
    how many times fewer test flows ("book_flow_ratio"), the betas above the tau -> 0 line ("book_above"),
    whether claims 1 and 2 are resolved at both sizes ("book_claim1", "book_claim2") and whether its test of
    the selection bias can see a bias of the expected size ("bias_book_can")."""
    from lagpair.analyses.headlines import selection_bias

    study, paper = check_study(study), check_study(paper, "paper")
    small, big = summary_values(study, z), summary_values(paper, z)
    if "total_s" not in study.timings:
        fail("study", "must carry the timings of its run (a study just run, or saved with timings)",
             sorted(study.timings))
    out = {"book_s": float(study.timings["total_s"])}
    for key in ("beta0_pct", "beta0_pct_se", "b03", "b03_se", "dominated"):
        v = small[key]
        out[f"book_{key}"] = v.item() if isinstance(v, np.generic) else v
    out["book_verdicts"] = verdict_clause(small)
    out["book_se_ratio"] = float(small["b03_se"] / big["b03_se"])
    line = tau0_line_verdicts(study, z=z)
    out["book_above"] = listed([float(b) for b, v in zip(study.betas, line) if v.answer == "above"])
    out["book_flow_ratio"] = paper.test.n / study.test.n
    out["book_claim1"] = Prose("is resolved at either size" if 0.0 in small["better"]
                               else "is resolved at the paper's scale only")
    short = any(small[k] for k in ("worse", "worse_than_passive", "not_resolved_at_this_scale"))
    out["book_claim2"] = Prose("Claim 2 is not" if short else "Claim 2 holds as well")
    out["bias_book_can"] = "can" if selection_bias(study, z=z)["can_see_expected"] else "cannot"
    return out
