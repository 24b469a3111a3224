r"""The results at a glance: every claim of the paper, and every finding the book adds, as rows computed from
the committed paper-scale files.

:func:`paper_claims` and :func:`book_findings` are the two tables of the book's page "Results at a glance"
(:class:`~lagpair.analyses.tables.Table` s); :func:`paper_rows` and :func:`book_rows` their rows, one
:class:`Row` per claim, each made by one function of :data:`PAPER_CLAIMS` or :data:`BOOK_FINDINGS` from the
files of a folder (:func:`load`: ``book/data/paper``, written by ``python -m lagpair reproduce --scale paper``).
Every value is one of the analyses' own (:mod:`~lagpair.analyses.estimates`, :mod:`~lagpair.analyses.claims`,
:mod:`~lagpair.analyses.headlines`, :mod:`~lagpair.analyses.decision_time`,
:mod:`~lagpair.analyses.search_record`, :mod:`~lagpair.analyses.knowledge`), judged on the test flows, and
"ours" is an :class:`~lagpair.analyses.estimates.Estimate` whose 95% interval holds the flow noise and, where
the files hold it, the protocol's spread (the bootstrap over the learning runs, or the replications).

The paper's value of a row is a :class:`PaperValue`, an interval read from the paper's digits, and the
agreement word follows ``conventions.PAPER_PRECISION``, the one rule (:func:`agreement`, :func:`sign_word`):
a quoted value, an exact one, a count or a bound **agrees** when our 95% interval overlaps the paper's
interval and **differs** otherwise, by the distance from our value to the interval's nearer end in our
standard errors; a claim that an effect is there is read from the sign of the whole interval ("not
resolved" when it holds zero); a claim about every member of a family (every beta, every heuristic) reads
the family's simultaneous intervals and agrees when every member does (:func:`family_agreement`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from lagpair._runtime.checks import fail
from lagpair.conventions import DT, quoted_interval
from lagpair.analyses.estimates import (Estimate, best_run_draws, critical_value, estimate, gain_family,
                                        number_pair, replication_estimate, replications)

__all__ = ["AGREES", "DIFFERS", "NOT_RESOLVED", "CHAPTERS", "SETTLING_FILE", "PaperValue", "quoted", "exact",
           "at_least", "agreement", "sign_word", "family_agreement", "Row", "Files", "load",
           "PAPER_CLAIMS", "BOOK_FINDINGS", "paper_rows", "book_rows", "paper_claims", "book_findings"]

AGREES, DIFFERS, NOT_RESOLVED = "agrees", "differs", "not resolved"

#: The pages a row can point to, in the book's order, and their names in the tables.
CHAPTERS = {"02_lagrangian_chaos": "chapter 2", "05_tau_to_zero": "chapter 5", "07_morl_results": "chapter 7",
            "08_policy_search": "chapter 8", "09_decision_time": "chapter 9", "10_knowledge": "chapter 10",
            "A1_open_choices": "appendix A1"}

#: The settling runs of chapter 10, in the data folder (:func:`lagpair.analyses.knowledge.load_settling`).
SETTLING_FILE = Path("settling") / "settling_tau1.npz"


# ---------------------------------------------------------------------------
# the paper's values and the agreement rule (conventions.PAPER_PRECISION)
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PaperValue:
    """The paper's value of a claim as an interval: ``text`` as the table shows it, [``low``, ``high``] what
    it stands for (``conventions.PAPER_PRECISION``; an end may be infinite, a bound)."""

    text: str
    low: float
    high: float

    def __post_init__(self):
        if not (isinstance(self.text, str) and self.text.strip()):
            fail("text", "must be a non-empty string", self.text)
        for name in ("low", "high"):
            if not isinstance(getattr(self, name), (int, float)) or math.isnan(getattr(self, name)):
                fail(name, "must be a real number (an infinite end for a bound)", getattr(self, name))
        if self.low > self.high:
            fail("high", f"must be >= low = {self.low}", self.high)


def quoted(number: str, text: str | None = None, shift: float = 0.0) -> PaperValue:
    """The paper's value quoted as ``number`` ("1.4", "12", "81"): half a unit of its last digit either side
    (:func:`lagpair.conventions.quoted_interval`), moved by ``shift`` (an exact constant the claim adds, e.g.
    -2f in lambda - 2f); ``text`` as shown (default ``number``)."""
    low, high = quoted_interval(number)
    return PaperValue(number if text is None else text, low + float(shift), high + float(shift))


def exact(value: float, text: str) -> PaperValue:
    """A value the paper derives from the model's own constants (f, lambda_norm), exact: [value, value]."""
    return PaperValue(text, float(value), float(value))


def at_least(value: float, text: str) -> PaperValue:
    """A bound, the half-line [value, inf): "learned policies match or beat the heuristics" is >= 0."""
    return PaperValue(text, float(value), math.inf)


def _check_estimate(ours, name: str = "ours") -> Estimate:
    if not isinstance(ours, Estimate):
        fail(name, "must be an Estimate (lagpair.analyses.estimates)", type(ours).__name__)
    return ours


def agreement(ours: Estimate, paper: PaperValue) -> tuple:
    """(word, distance): "agrees" when the 95% interval of ``ours`` overlaps the paper's interval, with
    distance 0, "differs" otherwise, with the distance from our value to the paper's nearer end in our
    standard errors (None when ours has no spread: an exact count or a spread the files do not hold)."""
    ours = _check_estimate(ours)
    if not isinstance(paper, PaperValue):
        fail("paper", "must be a PaperValue (quoted, exact, at_least)", type(paper).__name__)
    if ours.high >= paper.low and ours.low <= paper.high:
        return AGREES, 0.0
    gap = paper.low - ours.value if ours.value < paper.low else ours.value - paper.high
    return DIFFERS, (float(gap / ours.stderr) if ours.stderr > 0 else None)


def sign_word(ours: Estimate) -> str:
    """A claim that an effect is there: "agrees" when the whole interval of ``ours`` is above zero,
    "differs" when below, "not resolved" when it holds zero."""
    return {1: AGREES, -1: DIFFERS, 0: NOT_RESOLVED}[_check_estimate(ours).sign]


def family_agreement(estimates, paper: PaperValue) -> tuple:
    """A claim about every member of a family (``estimates`` with their simultaneous intervals): (word,
    distance, index of the member farthest from the paper's interval, how many agree); "agrees" when every
    member does."""
    estimates = list(estimates)
    if not estimates:
        fail("estimates", "must hold at least one Estimate", estimates)
    found = [agreement(_check_estimate(e, f"estimates[{i}]"), paper) for i, e in enumerate(estimates)]
    n_agree = sum(word == AGREES for word, _ in found)

    def far(i):
        word, d = found[i]
        return (word == DIFFERS, math.inf if d is None else d)

    worst = max(range(len(found)), key=far)
    word = AGREES if n_agree == len(found) else DIFFERS
    return word, (found[worst][1] if word == DIFFERS else 0.0), worst, n_agree


# ---------------------------------------------------------------------------
# a row
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Row:
    """One claim of the paper or one finding of the book.

    where: where in the paper ("Sec. 4.1", "abstract"; "" for a finding of the book); claim: the claim in
    words; paper: the paper's value (None for a finding); ours: our answer as an Estimate (None where it is a
    list of verdicts or a spread); text: ours in words, with its interval; word: "agrees", "differs", "not
    resolved" ("" for a finding); distance: for "differs", ours from the paper's interval in our standard
    errors (None without a spread); chapter: the page that shows it (a key of :data:`CHAPTERS`)."""

    where: str
    claim: str
    paper: PaperValue | None
    ours: Estimate | None
    text: str
    word: str
    distance: float | None
    chapter: str

    def __post_init__(self):
        if self.chapter not in CHAPTERS:
            fail("chapter", f"must be one of {list(CHAPTERS)}", self.chapter)
        if self.word not in (AGREES, DIFFERS, NOT_RESOLVED, ""):
            fail("word", f"must be one of {[AGREES, DIFFERS, NOT_RESOLVED, '']}", self.word)

    def agreement_text(self) -> str:
        """The agreement word with the distance: "agrees", "differs (6.8 se)", "differs (no spread)"."""
        if self.word != DIFFERS:
            return self.word
        return f"{DIFFERS} ({'no spread' if self.distance is None else f'{self.distance:.1f} se'})"

    def link(self) -> str:
        """The page as a MyST link."""
        return f"{{doc}}`{CHAPTERS[self.chapter]} <{self.chapter}>`"


def _claim(where, claim, paper, ours, text, chapter, word=None, distance=None) -> Row:
    """A paper's row, its word by :func:`agreement` unless given."""
    if word is None:
        word, distance = agreement(ours, paper)
    return Row(where, claim, paper, ours, text, word, distance, chapter)


def _finding(claim, text, chapter, ours=None) -> Row:
    return Row("", claim, None, ours, text, "", None, chapter)


# ---------------------------------------------------------------------------
# the files
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Files:
    """What the rows read, loaded once from a folder of paper-scale files (:func:`load`): grid {tau: Study}
    of the decision times, study its tau = 0.3 (the paper's), heuristics (HeuristicMoments), replicas (the
    study and its replications with other seeds), open_choices {variant: Study}, lower_edge {tau: Study}
    below the grid, replay (GridReplay), search (SearchRecord), knowledge (Knowledge), settle and
    settle_meta (:func:`lagpair.analyses.knowledge.load_settling`)."""

    folder: Path
    grid: dict
    study: object
    heuristics: object
    replicas: list
    open_choices: dict
    lower_edge: dict
    replay: object
    search: object
    knowledge: object
    settle: dict
    settle_meta: dict

    @cached_property
    def headlines(self) -> dict:
        """The headlines over the replications (:func:`lagpair.analyses.estimates.replications` at
        ``headlines.HEADLINE_BETA``), computed once."""
        from lagpair.analyses.headlines import HEADLINE_BETA

        return replications(self.replicas, HEADLINE_BETA)


def load(data) -> Files:
    """The paper-scale files of the folder ``data`` (a path; the book's ``book/data/paper``; a :class:`Files`
    is returned as it is); ValueError naming ``data`` if it is not such a folder or lacks one of the files."""
    from lagpair.analyses import decision_time, knowledge, search_record
    from lagpair.study import reproduce
    from lagpair.conventions import TAU
    from lagpair.study.config import TAU_GRID

    if isinstance(data, Files):
        return data
    if not isinstance(data, (str, Path)):
        fail("data", "must be a folder of paper-scale files (a string or a pathlib.Path)", type(data).__name__)
    folder = Path(data)
    if not folder.is_dir():
        fail("data", "must be an existing folder of paper-scale files (python -m lagpair reproduce)", str(data))
    needed = [reproduce.study_path(folder, t) for t in TAU_GRID] + [
        folder / name for name in ("heuristics.npz", decision_time.REPLAY_FILE, "knowledge.npz",
                                   Path("search") / "search_tau0.3.npz", SETTLING_FILE)]
    missing = [str(Path(p).relative_to(folder)) for p in needed if not Path(p).is_file()]
    if missing:
        fail("data", f"must hold the paper-scale files (python -m lagpair reproduce --scale paper); it lacks "
                     f"{', '.join(missing[:3])}" + (f" and {len(missing) - 3} more" if len(missing) > 3 else ""),
             str(data))
    grid = decision_time.load_grid(folder, TAU_GRID)
    study = grid[float(TAU)]
    reps = reproduce.load_extension(folder, "replications")
    low = reproduce.load_extension(folder, "lower_edge").get("runs20", {})
    settle, meta = knowledge.load_settling(folder / SETTLING_FILE)
    return Files(folder, grid, study, reproduce.HeuristicMoments.load(folder / "heuristics.npz"),
                 [study] + [v[float(TAU)] for v in reps.values()],
                 {k: v[float(TAU)] for k, v in reproduce.load_extension(folder, "open_choices").items()},
                 {t: s for t, s in low.items() if t < min(grid)},
                 decision_time.GridReplay.load(folder / decision_time.REPLAY_FILE),
                 search_record.load(folder / "search" / "search_tau0.3.npz"),
                 knowledge.Knowledge.load(folder / "knowledge.npz"), settle, meta)


# ---------------------------------------------------------------------------
# formatting
# ---------------------------------------------------------------------------

def _span(e: Estimate, unit: str = "") -> str:
    a, b = number_pair(e.low, e.high)
    return f"{a}{unit} to {b}{unit}"


def _cell(e: Estimate, unit: str = "") -> str:
    """The value and its 95% interval: "1.424 (1.420 to 1.428)"; a value without spread as it is."""
    if e.stderr == 0:
        return f"{e.value:g}{unit}"
    v = number_pair(e.value, e.value + (e.high - e.low))[0]
    return f"{v}{unit} ({_span(e, unit)})"


def _listing(values) -> str:
    values = [f"{v:g}" for v in values]
    return ", ".join(values[:-1]) + " and " + values[-1] if len(values) > 1 else "".join(values)


# ---------------------------------------------------------------------------
# the paper's claims, one function each
# ---------------------------------------------------------------------------

def _passive_gain(study, b: int, family: int = 1) -> Estimate:
    """The best learned policy minus passive in <R_tot> at beta index ``b`` (test flows), with the bootstrap
    spread over the learning runs (:func:`lagpair.analyses.estimates.best_run_draws`)."""
    from lagpair.control.policies import PASSIVE_ROW

    d = study.best_minus(b, PASSIVE_ROW)
    beta = float(study.betas[b])
    test = study.test.R_tot[:, b] - study.test.heuristic_R_tot(beta)[0][PASSIVE_ROW]
    sd = float(best_run_draws(study.selection.R_tot[:, b], test).std(ddof=1))
    return estimate(d["R_tot"], d["R_tot_stderr"], sd, family=family, over="over passive", against="to passive")


def lyapunov_exponent(files: Files) -> Row:
    """Sec. 4: the uncontrolled exponent, -<R_lambda> of passive over T_max (Eq. totalRlambda)."""
    st = files.study
    p = st.baseline("passive", 0)
    ours = estimate(-p["R_lambda"], p["R_lambda_stderr"])
    return _claim("Sec. 4", "the flow's Lyapunov exponent", quoted("1.4", "λ ≈ 1.4"), ours,
                  f"{_cell(ours)}: −⟨R_λ⟩ of passive over T_max, {st.test.n:,} test flows", "02_lagrangian_chaos")


def _resolved_dominated(mean, stderr, family: int) -> int:
    """How many points another dominates beyond the intervals of both objectives (simultaneous over
    ``family``), the two errors combined as if independent: the heuristics file holds no co-moments across
    heuristics (the paired errors are smaller, so fewer dominations are resolved than paired errors would
    resolve)."""
    c = critical_value(family=family)
    n = 0
    for h in range(mean.shape[0]):
        lower = mean - mean[h] - c * np.sqrt(stderr ** 2 + stderr[h] ** 2)
        n += bool(np.any(np.all(lower > 0, axis=1)))
    return n


def front_at_dt(files: Files) -> Row:
    """Sec. 4.2, abstract: at tau = dt every heuristic is Pareto optimal (none dominates another): how many
    of the 81 are dominated, on the means of each of the heuristics file's two independent sets of flows
    (selection and test), their spread the t interval of :func:`lagpair.analyses.estimates.replication_estimate`."""
    from lagpair.control.pareto import nondominated

    heur = files.heuristics
    flows = ("test", "selection")
    means = {f: heur.moments(DT, f).mean for f in flows}
    n = means["test"].shape[0]
    dominated = {f: set(range(n)) - set(np.asarray(nondominated(means[f])).tolist()) for f in flows}
    ours = replication_estimate(np.array([len(dominated[f]) for f in flows], dtype=float))
    m, se = heur.moments(DT).mean_stderr()
    resolved = _resolved_dominated(m, se, n)
    return _claim("abstract, Sec. 4.2", "at τ = dt every heuristic is Pareto optimal: none dominates another",
                  quoted("0", "0 of 81 dominated"), ours,
                  f"{len(dominated['test'])} of {n} dominated on the test flows' means, "
                  f"{len(dominated['selection'])} on the selection flows' (two independent sets of {heur.n:,} "
                  f"flows), {len(dominated['test'] & dominated['selection'])} on both; {resolved} beyond the 95% "
                  f"intervals of both objectives (simultaneous over the {n}, errors combined unpaired)",
                  "05_tau_to_zero")


def slope_at_dt(files: Files) -> Row:
    """Sec. 4.2: at tau = dt the front is the line of Eq. (linearity_Rlambda_Re), slope -f/lambda_norm."""
    from scipy import stats

    m, _ = files.heuristics.moments(DT).mean_stderr()
    fit = stats.linregress(m[:, 1], m[:, 0])
    ours = estimate(float(fit.slope), float(fit.stderr), held="the scatter of the 81 means about the line")
    cfg = files.study.config
    return _claim("Sec. 4.2", "at τ = dt the front is a line of slope −f/λ_norm",
                  exact(-cfg.f / cfg.lam_norm, f"{-cfg.f / cfg.lam_norm:g} (exact)"), ours,
                  f"{_cell(ours)}: least squares through the 81 heuristics' means", "05_tau_to_zero")


def total_at_beta_c(files: Files) -> Row:
    """Sec. 4.2: at beta_c = f / lambda every policy earns <R_tot> ~ -lambda (Eq. totreward at beta_c)."""
    from lagpair.chaos.theory import beta_c

    cfg = files.study.config
    bc = beta_c(cfg.f, cfg.lam_norm)
    R, se = files.heuristics.moments(DT).weighted(np.array([1.0, bc]))
    family = [estimate(float(r), float(s), family=R.size) for r, s in zip(R, se)]
    paper = quoted("-1.4", "≈ −1.4 for every policy")
    word, distance, worst, n = family_agreement(family, paper)
    lo, hi = min(family, key=lambda e: e.low), max(family, key=lambda e: e.high)
    return _claim("Sec. 4.2", f"at β_c = f/λ = {bc:g} every policy earns ⟨R_tot⟩ ≈ −λ", paper, family[worst],
                  f"{n} of {R.size} heuristics at τ = dt agree: their intervals from {lo.low:+.3f} to "
                  f"{hi.high:+.3f} (95%, simultaneous over the {R.size})",
                  "05_tau_to_zero", word, distance)


def naive_at_dt(files: Files) -> Row:
    """Sec. 4.2: naive control at tau -> 0 almost stops the growth, lambda_naive ~ lambda - 2f."""
    from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW

    m, se = files.heuristics.moments(DT).mean_stderr()
    f = files.study.config.f
    ours = estimate(-m[NAIVE_ROW, 0], se[NAIVE_ROW, 0])
    ours_lam = -m[PASSIVE_ROW, 0]
    return _claim("Sec. 4.2", "naive control at τ → 0 almost stops the growth: λ_naive ≈ λ − 2f",
                  quoted("1.4", f"λ − 2f ≈ 0 (λ ≈ 1.4, f = {f:g})", shift=-2 * f), ours,
                  f"{_cell(ours)} at τ = dt; λ − 2f with our λ: {ours_lam - 2 * f:+.3f}", "05_tau_to_zero")


def gain_over_naive(files: Files) -> Row:
    """Sec. 4.1: at beta = 0 the best learned policy beats naive by 12% (the gain over naive, relative)."""
    from lagpair.analyses import headlines

    r = files.headlines["gain_over_naive"]
    ours = replication_estimate(100 * np.array(r["values"]))
    one = 100 * headlines.gain_over_naive(files.study)["relative"]
    return _claim("Sec. 4.1", "at β = 0 the best learned policy beats naive", quoted("12", "by 12%"), ours,
                  f"by {_cell(ours, '%')}: the mean over {len(r['values'])} replications of the whole protocol "
                  f"(sd {100 * r['sd']:.2f}%; the committed study {one:.1f}%)", "07_morl_results")


def match_or_beat(files: Files) -> Row:
    """Sec. 4.1, Fig. 6: learned policies match or beat every heuristic, at every beta."""
    st = files.study
    fam = gain_family(st)
    paper = at_least(0.0, "at every β (gain ≥ 0)")
    word, distance, worst, _ = family_agreement(fam, paper)
    signs = [e.sign if e.stderr > 0 or e.value != 0 else None for e in fam]
    b = int(np.argmin(np.abs(st.betas - 0.3)))
    return _claim("Sec. 4.1, Fig. 6", "learned policies match or beat every heuristic", paper, fam[worst],
                  f"gain over the best heuristic above zero at {signs.count(1)} of {len(fam)} β, below at "
                  f"{signs.count(-1)}, identical (both passive) at {signs.count(None)}; at β = "
                  f"{st.betas[b]:g}: {_cell(fam[b])} (95% intervals simultaneous over the β)",
                  "07_morl_results", word, distance)


def dominance(files: Files) -> Row:
    """Abstract, Fig. 5: the learned policies dominate the 81 heuristics (how many they dominate)."""
    from lagpair.analyses.headlines import dominated_count

    r = files.headlines["dominated"]
    ours = replication_estimate(np.array(r["values"]))
    return _claim("abstract, Fig. 5", "the learned policies dominate the heuristics", quoted("81", "all 81"), ours,
                  f"{_cell(ours)} of 81: the mean over {len(r['values'])} replications ({min(r['values']):.0f} to "
                  f"{max(r['values']):.0f}; the committed study {dominated_count(files.study)})", "07_morl_results")


def passive_at_large_beta(files: Files) -> Row:
    """Sec. 4.1: for large beta (>= beta_c) the best policy is passive: at how many of the betas >= beta_c the
    best table is passive, over the replications of the whole protocol
    (:func:`lagpair.analyses.estimates.replication_estimate`), with the gain over passive of every best table
    that swims (flow noise and the bootstrap over the runs, simultaneous over those betas)."""
    from lagpair.chaos.theory import beta_c

    st = files.study
    bc = beta_c(st.config.f, st.config.lam_norm)
    large = np.flatnonzero(st.betas >= bc)
    counts = [float(sum(not np.any(s.best_policies[b] != 0) for b in np.flatnonzero(s.betas >= bc)))
              for s in files.replicas]
    ours = replication_estimate(np.array(counts))
    swims = [int(b) for b in large if np.any(st.best_policies[b] != 0)]
    gains = [_passive_gain(st, b, large.size) for b in swims]
    spread = (f"in each of the {len(counts)} replications" if ours.stderr == 0
              else f"over the {len(counts)} replications")
    text = (f"passive at {_cell(ours)} of the {large.size} β ≥ β_c {spread}"
            + "".join(f"; at β = {st.betas[b]:g} the best table swims and gains {_cell(e)} over passive"
                      for b, e in zip(swims, gains))
            + (f" (95% intervals simultaneous over the {large.size} β)" if gains else ""))
    return _claim("Sec. 4.1", f"for large β (≥ β_c = {bc:g}) the best policy is passive",
                  quoted(str(large.size), f"passive at all {large.size} β ≥ β_c"), ours, text, "07_morl_results")


def counter_rotation(files: Files) -> Row:
    """Sec. 4.1: at beta = 0 the policy counter-rotates where the flow contracts and rotates strongly."""
    from lagpair.analyses.claims import CONTRACTING_ROTATING
    from lagpair.analyses.mechanism import counter_rotation_table
    from lagpair.control.learning import counter_rotation as turns

    def count(study):
        best = turns(study.best_policies[int(np.flatnonzero(study.betas == 0.0)[0])])
        return float(np.count_nonzero(best[list(CONTRACTING_ROTATING)]))

    counts = [count(s) for s in files.replicas]
    ours = replication_estimate(np.array(counts))
    st = files.study
    runs = counter_rotation_table(st).summary()[int(np.flatnonzero(st.betas == 0.0)[0])]
    runs = runs["contracting, strongly rotating"]
    n = len(CONTRACTING_ROTATING)
    spread = (f"in each of the {len(counts)} replications" if ours.stderr == 0
              else f"over the {len(counts)} replications")
    return _claim("Sec. 4.1", "at β = 0 the policy counter-rotates where the flow contracts and rotates strongly",
                  quoted(str(n), f"in all {n} such states"), ours,
                  f"the best table in {_cell(ours)} of the {n} (states {', '.join(map(str, CONTRACTING_ROTATING))})"
                  f" {spread}; the {st.seeds} runs of the committed study in {100 * runs['share_runs']:.1f}% ± "
                  f"{100 * runs['share_runs_stderr']:.1f}% of them", "07_morl_results")


def decision_range(files: Files) -> Row:
    """Abstract: a range of tau, between the Lyapunov time and continuous updating, where learning beats the
    heuristics: the gain at every tau of the grid and of the lower edge below it, at the grid's lambda
    (:func:`lagpair.analyses.estimates.tau_gains`, intervals simultaneous over the taus), tested as stated
    (:func:`lagpair.analyses.estimates.lyapunov_range`); chapter 9's reading."""
    from lagpair.analyses.estimates import lyapunov_range, tau_gains

    grid = tau_gains(files.grid)
    both = tau_gains({**files.lower_edge, **files.grid}, lyapunov_exponent=grid["lambda"])
    claim = lyapunov_range(both)
    k = int(np.argmax([e.value for e in grid["estimates"]]))
    inside = [e for e, tl in zip(both["estimates"], both["tau_lambda"]) if tl <= 1.0]
    ours = max(inside, key=lambda e: e.low)
    word = AGREES if claim["holds"] else (DIFFERS if all(e.sign < 0 for e in inside) else NOT_RESOLVED)
    return _claim("abstract", "a range of τ, between the Lyapunov time and continuous updating, where learning "
                  "beats the heuristics", PaperValue("yes (a gain > 0)", 0.0, math.inf), ours,
                  f"{claim['words']} (λ = {grid['lambda']:.3f}, 95% intervals simultaneous over "
                  f"{len(both['taus'])} τ); the largest gain at τ = {grid['taus'][k]:g} (β = "
                  f"{grid['betas'][k]:g}): {grid['estimates'][k].words()}", "09_decision_time", word, None)


def _batch_bends(replay) -> tuple:
    """(T,) the bend of the heuristic front at each tau of ``replay`` and (T, K) that of each batch of its
    flows (:func:`lagpair.analyses.decision_time.bend`; the batches are the same flows at every tau)."""
    from lagpair.analyses.decision_time import bend, front_of

    full, batches = [], []
    for rows, mean, batch in zip(replay.heuristic_rows, replay.means, replay.batch_means):
        full.append(bend(front_of(mean[:rows.size])))
        batches.append([bend(front_of(b[:rows.size])) for b in batch])
    return np.array(full), np.array(batches)


def concavity(files: Files) -> Row:
    """Sec. 4.2, Fig. 7: the heuristic front becomes concave as tau grows: the bend at the largest tau of the
    grid minus that at its smallest, paired over the batches of the test flows (the book's error of a front
    statistic, :func:`lagpair.control.pareto.hypervolume_stderr_of_means`)."""
    from lagpair.analyses.decision_time import bend, front_of

    rp = files.replay
    full, batches = _batch_bends(rp)
    diff = batches[-1] - batches[0]
    ours = estimate(float(full[-1] - full[0]), float(diff.std(ddof=1) / math.sqrt(diff.size)),
                    held=f"the spread over {diff.size} batches of the test flows", subject="the bend",
                    gain="grows by", loss="falls by", over=f"from τ = {rp.taus[0]:g} to {rp.taus[-1]:g}",
                    against=f"from τ = {rp.taus[0]:g} to {rp.taus[-1]:g}", noun="growth")
    at_dt = bend(front_of(files.heuristics.moments(DT).mean))
    return _claim("Sec. 4.2, Fig. 7", "the front becomes concave as τ grows", PaperValue("yes (bend grows)", 0.0,
                  math.inf), ours, f"bend of the heuristic front {full[0]:+.4f} at τ = {rp.taus[0]:g}, "
                  f"{full[-1]:+.3f} at τ = {rp.taus[-1]:g}: {ours.words()} ({diff.size} batches of the test flows, "
                  f"paired); {at_dt:+.4f} at τ = dt", "09_decision_time", sign_word(ours), None)


def long_decisions(files: Files) -> Row:
    """Sec. 4.2, Sec. 5: for tau >> 1/lambda swimming stops reducing the separation ("for tau = 1 swimming
    or being passive is almost equivalent"): the best learned policy's gain over passive at beta = 0, relative
    to passive's <R_lambda>, at the taus of the grid with tau lambda >= 1."""
    grid = files.grid
    lam = -files.study.baseline("passive", 0)["R_lambda"]
    taus = [t for t in sorted(grid) if t * lam >= 1.0]
    fam = []
    for t in taus:
        e = _passive_gain(grid[t], 0, len(taus))
        base = abs(grid[t].baseline("passive", 0)["R_tot"]) / 100
        fam.append(estimate(e.value / base, e.flow_stderr / base, e.protocol_sd / base, family=len(taus)))
    paper = exact(0.0, "equal to passive at τ = 1 (gain 0)")
    word, distance, worst, _ = family_agreement(fam, paper)
    return _claim("Sec. 4.2, Sec. 5", "for τ ≫ 1/λ swimming stops reducing the separation", paper, fam[worst],
                  "the best learned policy at β = 0 slows the growth, of passive's, by "
                  + ", ".join(f"{_cell(e, '%')} at τ = {t:g}" for t, e in zip(taus, fam))
                  + f" (τλ ≥ 1; 95% intervals simultaneous over the {len(taus)} τ)", "09_decision_time", word,
                  distance)


def knowledge_claim(files: Files) -> Row:
    """Abstract: large decision times require enhanced knowledge of the flow
    (:meth:`lagpair.analyses.knowledge.Knowledge.claim`, where the learners have settled)."""
    from lagpair.analyses import knowledge

    kn = files.knowledge
    result = kn.claim(settled=knowledge.settled_taus(kn, files.settle, files.settle_meta["tau"]))
    status = list(result["status"].values())
    judged = [(k, e) for k, v in result["status"].items() if v != "lower bound"
              for e in [result["growth"][k[0]][list(kn.betas).index(k[1])]]]
    pool = [e for _, e in judged] or [e for es in result["growth"].values() for e in es]
    ours = max(pool, key=lambda e: e.low)
    cells = [(o, t, b, e) for o in kn.observations[1:] for t, row in zip(kn.taus, kn.knowledge_gains(o))
             for b, e in zip(kn.betas, row)]
    o, t, b, best = max(cells, key=lambda c: c[3].value)
    word = {"holds": AGREES, "does not hold": DIFFERS}.get(result["answer"], NOT_RESOLVED)
    return _claim("abstract", "large decision times require enhanced knowledge of the flow",
                  PaperValue("yes (the gain of knowledge grows)", 0.0, math.inf), ours,
                  f"{result['answer']}: of {len(status)} (learner, β) pairs {status.count('supports')} support it, "
                  f"{status.count('contradicts')} contradict it, {status.count('lower bound')} are lower bounds of "
                  f"learners that had not settled; seeing more than the 16 states gains at most {_span(best)} "
                  f"over them ({o}, τ = {t:g}, β = {b:g})", "10_knowledge", word, None)


#: The paper's claims, in the order of the chapters that show them.
PAPER_CLAIMS = (lyapunov_exponent, front_at_dt, slope_at_dt, total_at_beta_c, naive_at_dt, gain_over_naive,
                match_or_beat, dominance, passive_at_large_beta, counter_rotation, decision_range, concavity,
                long_decisions, knowledge_claim)


# ---------------------------------------------------------------------------
# what the book adds
# ---------------------------------------------------------------------------

def selection_bias(files: Files) -> Row:
    """Chapter 7: choosing the best of K runs on the selection flows overstates its margin
    (:func:`lagpair.analyses.headlines.selection_bias`)."""
    from lagpair.analyses.headlines import selection_bias as bias_of

    st = files.study
    b = bias_of(st)
    ours = estimate(b["bias"], b["stderr"])
    return _finding(f"choosing the best of {st.seeds} runs overstates its margin over passive",
                    f"by {_cell(ours)} in ⟨R_tot⟩ (expected {b['expected']:+.4f} if the runs differ as "
                    f"measured)", "07_morl_results", ours)


def protocol_spread(files: Files) -> Row:
    """Chapter 7: the protocol's own spread of the gain over the best heuristic, over the replications."""
    from lagpair.analyses.headlines import HEADLINE_BETA, study_beta_index

    st = files.study
    r = files.headlines["gain"]
    b = study_beta_index(st, HEADLINE_BETA)
    flow = st.best_minus(b, st.best_heuristic(b))["R_tot_stderr"]
    lo, hi = number_pair(*r["sd_interval"])
    return _finding(f"the protocol's own spread of the gain over the best heuristic at β = {HEADLINE_BETA:g}",
                    f"sd {r['sd']:.4f} ({lo} to {hi}) over {len(r['values'])} replications, "
                    f"{r['sd'] / flow:.1f} times one study's flow stderr", "07_morl_results")


def above_tau0_line(files: Files) -> Row:
    """Chapter 7: near beta_c the best learned policies lie above the tau -> 0 line of Eq.
    (linearity_Rlambda_Re) (:func:`lagpair.analyses.claims.heights_above_tau0_line`)."""
    from lagpair.analyses.claims import heights_above_tau0_line

    st = files.study
    h = heights_above_tau0_line(st)
    fam = [estimate(float(x), float(s), family=len(h)) for x, s in h]
    up = [b for b, e in zip(st.betas, fam) if e.sign > 0]
    k = int(np.argmax([e.value for e in fam]))
    text = (f"above the line at β = {_listing(up)}, the most at β = {st.betas[k]:g} by {_cell(fam[k])} (95% "
            f"intervals simultaneous over the {len(fam)} β)" if up else "nowhere beyond the intervals")
    return _finding("near β_c the learned policies lie above the τ → 0 line", text, "07_morl_results", fam[k])


def single_changes(files: Files) -> Row:
    """Chapter 8: no single change beats the paper-scale table (it is a local optimum), chapter 8's verdicts on
    the held-out flows (:func:`lagpair.analyses.search.chapter_verdicts`)."""
    from lagpair.analyses.search import chapter_verdicts

    rec = files.search
    local = {b: v["local"] for b, v in chapter_verdicts(rec.held, rec.from_learned + rec.others,
                                                        rec.learned_at()).items()}
    worse = [(b, v) for b, v in local.items() if v.answer == "no"]
    n_yes = sum(v.answer == "yes" for v in local.values())
    return _finding("no single change beats the paper-scale table (it is a local optimum)",
                    f"a local optimum at {len(local) - len(worse)} of {len(local)} β (every change detectably "
                    f"worse at {n_yes})" + "".join(f"; a change is better at β = {b:g} by {v.effect:+.4f} ± "
                                                   f"{v.stderr:.4f}" for b, v in worse), "08_policy_search")


def pair_changes(files: Files) -> Row:
    """Chapter 8: the paper-scale table among two-state changes
    (:func:`lagpair.analyses.search.local_optimum_verdict`)."""
    from lagpair.analyses.search import local_optimum_verdict

    rec = files.search
    found = [(d, local_optimum_verdict(rec.held, d)) for d in rec.pairs]
    return _finding("the paper-scale table is a local optimum among two-state changes",
                    "; ".join(f"β = {d.beta:g}: best change {v.effect:+.4f} ± {v.stderr:.4f}, {v.answer}"
                              for d, v in found), "08_policy_search")


def choice_band(files: Files) -> Row:
    """Chapter 9: the shift of the gain over the best heuristic under the choices the paper leaves open, a band
    beside the interval (:func:`lagpair.analyses.estimates.choice_band`)."""
    from lagpair.analyses.estimates import choice_band as band_of
    from lagpair.analyses.headlines import HEADLINE_BETA, study_beta_index

    st = files.study
    band = band_of(st, files.open_choices, beta=HEADLINE_BETA)["band"]
    b = study_beta_index(st, HEADLINE_BETA)
    g = st.best_minus(b, st.best_heuristic(b))["R_tot"]
    return _finding("the choices the paper leaves open shift the gain over the best heuristic (a band beside "
                    "the interval, not in it)", f"at τ = {st.tau:g}, β = {HEADLINE_BETA:g} by {band[0]:+.4f} to "
                    f"{band[1]:+.4f}, at most {100 * max(map(abs, band)) / abs(g):.0f}% of the gain {g:+.4f}",
                    "09_decision_time")


def knowledge_ranges(files: Files) -> Row:
    """Chapter 10: the taus at which learning gains over the best heuristic with each knowledge
    (:meth:`lagpair.analyses.knowledge.Knowledge.learning_gains`), and chapter 9's 16-state learner there."""
    from lagpair.analyses.estimates import tau_gains

    kn = files.knowledge
    parts = []
    for o in kn.observations:
        at = kn.learning_gains(o)["gains_at"]
        parts.append(f"{o}: {'τ = ' + _listing(at) if at else 'at none'}")
    ch9 = tau_gains({float(t): files.grid[float(t)] for t in kn.taus})
    ch9_at = [t for t, e in zip(ch9["taus"], ch9["estimates"]) if e.sign > 0]
    return _finding("where learning gains over the best heuristic, with each knowledge",
                    f"of chapter 10's τ = {_listing(kn.taus)}: " + "; ".join(parts)
                    + f"; chapter 9's 16-state learner: τ = {_listing(ch9_at) if ch9_at else 'none'}",
                    "10_knowledge")


def forecast_reference(files: Files) -> Row:
    """Chapter 10: the myopic one-interval reference, which knows the coming flow, against the best learner at
    the largest tau (:meth:`lagpair.analyses.knowledge.Knowledge.estimate`, paired)."""
    kn = files.knowledge
    t, b = float(kn.taus.max()), float(kn.betas.min())
    ref = kn.estimate("forecast", "heuristic", t, b)
    top = max(kn.observations, key=lambda o: kn.estimate(o, "heuristic", t, b).value)
    gap = kn.estimate("forecast", top, t, b)
    return _finding("the myopic one-interval reference, which knows the coming flow",
                    f"at τ = {t:g}, β = {b:g} it gains {_span(ref)} over the best heuristic, "
                    f"{_span(gap)} more than the best learner ({top}): " + (
                        "knowing the coming flow is worth more than any observation tested" if gap.sign > 0
                        else "the two are not resolved apart"), "10_knowledge", gap)


def open_choices(files: Files) -> Row:
    """Appendix A1: the choices the paper leaves open (c, Q0, the last interval) change a verdict of chapter 7
    (:func:`lagpair.analyses.headlines.reversed_verdicts`)."""
    from lagpair.analyses.headlines import reversed_verdicts

    st = files.study
    changed = reversed_verdicts(st, files.open_choices)
    n = len(files.open_choices) * (1 + st.betas.size)
    return _finding("the choices the paper leaves open (c, Q0, the last interval) change a verdict",
                    f"{len(changed)} of {n} verdicts of chapter 7 change"
                    + "".join(f"; {v}: {q}" for v, q, *_ in changed), "A1_open_choices")


#: The book's findings, in the order of the chapters that show them.
BOOK_FINDINGS = (selection_bias, protocol_spread, above_tau0_line, single_changes, pair_changes, choice_band,
                 knowledge_ranges, forecast_reference, open_choices)


# ---------------------------------------------------------------------------
# the tables
# ---------------------------------------------------------------------------

def paper_rows(data) -> list:
    """Every claim of the paper as a :class:`Row`, from the files of ``data`` (a folder or :class:`Files`)."""
    files = load(data)
    return [claim(files) for claim in PAPER_CLAIMS]


def book_rows(data) -> list:
    """Every finding the book adds as a :class:`Row`, from the files of ``data`` (a folder or :class:`Files`)."""
    files = load(data)
    return [finding(files) for finding in BOOK_FINDINGS]


def paper_claims(data):
    """The paper's claims as a :class:`~lagpair.analyses.tables.Table`: where, the claim, the paper's value,
    ours with its 95% interval, the agreement (``conventions.PAPER_PRECISION``) and the page that shows it."""
    from lagpair.analyses.tables import Table

    rows = paper_rows(data)
    words = [r.word for r in rows]

    def count(word, one, many):
        n = words.count(word)
        return f"{n} {one if n == 1 else many}"

    return Table(["where", "claim", "paper", "ours (95% interval)", "agreement", "shown in"],
                 [[r.where, r.claim, r.paper.text, r.text, r.agreement_text(), r.link()] for r in rows],
                 f"of {len(rows)} claims, {count(AGREES, 'agrees', 'agree')}, {count(DIFFERS, 'differs', 'differ')}"
                 f" and {count(NOT_RESOLVED, 'is', 'are')} not resolved; se: our standard error")


def book_findings(data):
    """The findings the book adds as a :class:`~lagpair.analyses.tables.Table`: the finding, ours and the page
    that shows it."""
    from lagpair.analyses.tables import Table

    rows = book_rows(data)
    return Table(["finding", "ours", "shown in"], [[r.claim, r.text, r.link()] for r in rows],
                 f"{len(rows)} findings beyond the paper, each on the test flows of the committed files")
