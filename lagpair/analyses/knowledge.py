r"""What the agents need to know: the abstract's "large decision times require enhanced knowledge of the flow".

The paper's agents see the paper's 16 states (:mod:`lagpair.model.states`): the direction-projected gradient at the
decision instant, four levels of each of sigma_par and sigma_perp, no clock, no memory.  A decision held for
tau ~ 1/lambda or longer must anticipate how the flow changes over the interval.  This module tests whether
seeing more pays, with the observation models of :data:`lagpair.conventions.OBSERVATIONS` (each learned by the
same protocol, ``lagpair reproduce --extension observations``) and the forecast reference of
:mod:`lagpair.analyses.forecast` (the pair that knows the coming interval's maps) as the reference above them.

:func:`compare` replays, on common test flows (stream "test" of the studies' seed, flows that chose nothing),
the best learned policy of every (observation, tau, beta) -- chosen on the selection flows by its own study --
the best heuristic of each (tau, beta) (chosen on the selection flows of the paper-state study), naive,
passive and the forecast, all on **one** set of flows for every tau (one flow pass for the learned tables, one
for the heuristics and the forecast, the same realizations).  Every difference is therefore paired, between
observation models, against the heuristics and the forecast, and across taus.  It returns a
:class:`Knowledge`, whose methods give

* :meth:`Knowledge.gain` -- the paired <R_tot> difference of two rows (an observation's best policy, "paper",
  "heuristic", "naive", "passive", "forecast") at (tau, beta);
* :meth:`Knowledge.fraction` -- the fraction of the way from the best heuristic (0) to the forecast (1)
  (:func:`lagpair.analyses.forecast.gap_fraction`, delta method);
* :meth:`Knowledge.knowledge_pays` -- the book's one rule (:func:`lagpair.analyses.headlines.pays_threshold`) applied to
  an observation's gain over the paper's 16 states: a :class:`~lagpair.analyses.verdicts.Verdict` per (tau, beta);
* :meth:`Knowledge.learning_pays` -- the same rule for an observation's gain over the best heuristic: the taus
  at which learning pays with that knowledge (how the range moves with what the agents see);
* :meth:`Knowledge.claim` -- the verdict on the abstract's claim: does a richer observation gain more over the
  16 states at the decision times beyond the Lyapunov time than at the smallest tau compared?  The effect is
  a difference of paired differences across taus, itself paired flow by flow.

:func:`settling` learns one run per observation model with checkpoints and validates every checkpoint's
greedy table, the way chapter 6 judges when a table has settled.

A row is a *learner*: an observation model learned as a table, or the same model learned with coarse coding
(``conventions.CODING``; the set "coarse"), named by :func:`learner_label` ("vorticity, coarse");
:meth:`Knowledge.coding_pays` applies the rule to coarse coding's gain over the table of its observation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair.conventions import CODING, CODINGS, OBSERVATIONS, check_coding
from lagpair.analyses.decision_time import tau_answer
from lagpair.extensions import evaluate, evaluate_taus
from lagpair.analyses.forecast import forecast_taus, gap_fraction
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, all_heuristics
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import (check_beta, check_choice, check_count, check_finite, check_finite_array,
                                     check_int, check_positive, fail)
from lagpair.analyses.verdicts import MAX_DIGITS, NOT_RESOLVED, Z, check_study_dict, check_z, verdict

__all__ = ["BASELINE", "REFERENCE_ROWS", "Knowledge", "compare", "gains_table", "fractions_table", "pays_table",
           "models_table", "claim_table", "coding_table", "settling", "settled_at", "learner_label", "learner_of",
           "load_learners"]

#: The observation model every other is compared with: the paper's 16 states.
BASELINE = "paper"
#: The rows of a :class:`Knowledge` that are not learned policies.
REFERENCE_ROWS = ("heuristic", "naive", "passive", "forecast")
#: The suffix of a learner row whose Q was held by coarse coding (``conventions.CODING``).
_CODED = ", coarse"


def learner_label(observation: str, coding: str = CODING) -> str:
    """The row name of a learner: its observation model, with ", coarse" under coarse coding ("vorticity, coarse")."""
    return observation + (_CODED if check_coding(coding, observation) == "coarse" else "")


def load_learners(folder) -> dict:
    """{learner: {tau: Study}} of chapter 10: the tables of extension set "observations" and the coarse learners
    of set "coarse" (:func:`learner_label`), as written by ``reproduce --extension`` into ``folder``."""
    from lagpair.study.reproduce import load_extension

    coarse = {learner_label(o, "coarse"): by_tau for o, by_tau in load_extension(folder, "coarse").items()}
    return {**load_extension(folder, "observations"), **coarse}


def learner_of(label: str) -> tuple:
    """(observation, coding) of a row name of :func:`learner_label`; ValueError naming ``label`` otherwise."""
    if not isinstance(label, str):
        fail("label", f"must be an observation model of {OBSERVATIONS}, with {_CODED!r} for coarse coding", label)
    observation, coding = (label[: -len(_CODED)], "coarse") if label.endswith(_CODED) else (label, "table")
    if observation not in OBSERVATIONS:
        fail("label", f"must be an observation model of {OBSERVATIONS}, with {_CODED!r} for coarse coding", label)
    return observation, check_coding(coding, observation)


@dataclass(frozen=True)
class Knowledge:
    """Per-flow R_tot of every row at every (tau, beta), on common test flows (:func:`compare`).

    taus (T,), betas (B,); rows: the observation models (their best learned policies) then
    :data:`REFERENCE_ROWS`; R_tot (T, B, rows, V) the per-flow R_tot at the beta of its column (Eq. totreward);
    heuristic_row (T, B): the row (0..80) of the best heuristic, chosen on the paper study's selection flows;
    n_states, episodes, learning_s: per observation model, the table size, the episodes of each run and the
    learning wall time of its studies (every tau learns on one flow pass: one time for all); lyapunov_time: 1 / lambda, lambda = -<R_lambda> of
    passive on these flows (mean over taus); seed, n_flows: the flows (stream "test").
    """

    taus: np.ndarray
    betas: np.ndarray
    rows: tuple
    R_tot: np.ndarray
    heuristic_row: np.ndarray
    n_states: dict
    episodes: dict
    learning_s: dict
    lyapunov_time: float
    seed: int
    n_flows: int

    @property
    def observations(self) -> tuple:
        return tuple(r for r in self.rows if r not in REFERENCE_ROWS)

    def _t(self, tau) -> int:
        hits = np.flatnonzero(np.isclose(self.taus, check_positive("tau", tau)))
        if not hits.size:
            fail("tau", f"must be one of {self.taus.tolist()}", tau)
        return int(hits[0])

    def _b(self, beta) -> int:
        hits = np.flatnonzero(np.isclose(self.betas, check_beta("beta", beta)))
        if not hits.size:
            fail("beta", f"must be one of {self.betas.tolist()}", beta)
        return int(hits[0])

    def _r(self, row) -> int:
        return self.rows.index(check_choice("row", row, self.rows))

    def values(self, row: str, tau: float, beta: float) -> np.ndarray:
        """Per-flow R_tot (V,) of ``row`` at (tau, beta)."""
        return self.R_tot[self._t(tau), self._b(beta), self._r(row)]

    def mean(self, row: str, tau: float, beta: float) -> tuple:
        """(<R_tot>, stderr) of ``row`` at (tau, beta)."""
        return tuple(float(x) for x in mean_stderr(self.values(row, tau, beta)))

    def gain(self, row: str, over: str, tau: float, beta: float) -> tuple:
        """(paired <R_tot> difference ``row`` - ``over``, its stderr) at (tau, beta)."""
        return tuple(float(x) for x in mean_stderr(self.values(row, tau, beta) - self.values(over, tau, beta)))

    def fraction(self, row: str, tau: float, beta: float):
        """Where ``row`` sits between the best heuristic (0) and the forecast (1): a
        :class:`~lagpair.analyses.forecast.Gap` (fraction, stderr, gain, reach ...) of one policy."""
        t, b = self._t(tau), self._b(beta)
        return gap_fraction(self.values(row, tau, beta), self.values("heuristic", tau, beta),
                            self.values("forecast", tau, beta), int(self.heuristic_row[t, b]))

    def _scale(self) -> str:
        return f"{self.n_flows:,} test flows"

    def knowledge_pays(self, observation: str, threshold: float, z: float = Z) -> list:
        """The rule on ``observation``'s gain over the paper's 16 states: T lists of B Verdicts."""
        self._r(observation)
        threshold, z = check_finite("threshold", threshold), check_z(z)
        return [[verdict(f"{observation} over the 16 states at tau = {t:g}, beta = {b:g}",
                         *self.gain(observation, BASELINE, t, b), threshold, z, labels=("pays", "does not pay"),
                         scale=self._scale(), n=self.n_flows) for b in self.betas] for t in self.taus]

    def coding_pays(self, threshold: float, z: float = Z) -> dict:
        """The rule on each coarse learner's gain over the table of its observation (``conventions.CODING``):
        {(observation, tau, beta): Verdict} for every coarse learner whose table is a row too."""
        threshold, z = check_finite("threshold", threshold), check_z(z)
        out = {}
        for row in self.observations:
            observation, coding = learner_of(row)
            if coding != "coarse" or observation not in self.observations:
                continue
            for t in self.taus:
                for b in self.betas:
                    out[(observation, float(t), float(b))] = verdict(
                        f"{row} over the {observation} table at tau = {t:g}, beta = {b:g}",
                        *self.gain(row, observation, t, b), threshold, z, labels=("pays", "does not pay"),
                        scale=self._scale(), n=self.n_flows)
        return out

    def learning_pays(self, observation: str, threshold: float, z: float = Z) -> dict:
        """The rule on ``observation``'s gain over the best heuristic: {"verdicts" (T lists of B), "answers"
        (T,) "pays" when some beta pays, "does not pay" when none can, else not resolved; "pays" (the taus)}."""
        self._r(observation)
        threshold, z = check_finite("threshold", threshold), check_z(z)
        verdicts = [[verdict(f"{observation} over the best heuristic at tau = {t:g}, beta = {b:g}",
                             *self.gain(observation, "heuristic", t, b), threshold, z,
                             labels=("pays", "does not pay"), scale=self._scale(), n=self.n_flows)
                     for b in self.betas] for t in self.taus]
        answers = [tau_answer(row) for row in verdicts]
        return {"verdicts": verdicts, "answers": answers,
                "pays": [float(t) for t, a in zip(self.taus, answers) if a == "pays"]}

    def large_taus(self) -> np.ndarray:
        """The taus at or beyond the Lyapunov time 1/lambda (the decisions held long enough to need a forecast)."""
        return self.taus[self.taus >= self.lyapunov_time]

    def _large(self) -> np.ndarray:
        large = self.large_taus()
        if not large.size or large.min() <= self.taus.min():
            fail("taus", "must hold a tau below the Lyapunov time and one at or beyond it",
                 f"{self.taus.tolist()}, 1/lambda = {self.lyapunov_time:.3f}")
        return large

    def knowledge_growth(self, observation: str, beta: float) -> tuple:
        """(effect, stderr): ``observation``'s gain over the 16 states averaged over :meth:`large_taus` minus
        its gain at the smallest tau, paired flow by flow (the taus share their flows)."""
        self._r(observation)
        self._b(beta)
        large = self._large()

        def d(t):
            return self.values(observation, t, beta) - self.values(BASELINE, t, beta)

        per_flow = np.mean([d(t) for t in large], axis=0) - d(self.taus.min())
        return tuple(float(x) for x in mean_stderr(per_flow))

    def claim(self, threshold: float, z: float = Z) -> dict:
        """The verdict on "large decision times require enhanced knowledge of the flow", computed.

        Per richer observation and beta, two verdicts by the rule (threshold, z): "pays at large tau" (its
        gain over the 16 states at the mean of the taus >= 1/lambda, :meth:`knowledge_pays` of that mean)
        and "grows" (:meth:`knowledge_growth`: that gain minus the gain at the smallest tau).  An
        (observation, beta) supports the claim when both say yes, contradicts it when either says no.  The
        claim "holds" when some (observation, beta) supports it, "does not hold" when every one contradicts it,
        else "not resolved at this scale".  Returns {"answer", "large" and "growth" ({observation: B
        Verdicts}), "supporting", "large_taus", "threshold", "z"}."""
        threshold, z = check_finite("threshold", threshold), check_z(z)
        rich = [o for o in self.observations if o != BASELINE]
        large = self._large()
        at_large, growth, status = {}, {}, {}
        for o in rich:
            at_large[o], growth[o] = [], []
            for b in self.betas:
                d = np.mean([self.values(o, t, b) - self.values(BASELINE, t, b) for t in large], axis=0)
                at_large[o].append(verdict(f"{o} over the 16 states at tau >= {self.lyapunov_time:.2f}, "
                                           f"beta = {b:g}", *mean_stderr(d), threshold, z,
                                           labels=("pays", "does not pay"), scale=self._scale(), n=self.n_flows))
                growth[o].append(verdict(f"{o}: that gain minus its gain at tau = {self.taus.min():g}, "
                                         f"beta = {b:g}", *self.knowledge_growth(o, b), threshold, z,
                                         labels=("grows", "does not grow"), scale=self._scale(), n=self.n_flows))
                pair = (at_large[o][-1].answer, growth[o][-1].answer)
                status[(o, float(b))] = ("supports" if pair == ("pays", "grows") else
                                         "contradicts" if "does not pay" in pair or "does not grow" in pair
                                         else NOT_RESOLVED)
        values = set(status.values())
        answer = ("holds" if "supports" in values else "does not hold" if values == {"contradicts"}
                  else NOT_RESOLVED)
        return {"answer": answer, "large": at_large, "growth": growth, "status": status,
                "supporting": [k for k, v in status.items() if v == "supports"],
                "large_taus": large.tolist(), "threshold": float(threshold), "z": z}


def _check_studies(studies) -> tuple:
    if not isinstance(studies, dict) or BASELINE not in studies:
        fail("studies", f"must be a dict {{learner: {{tau: Study}}}} holding {BASELINE!r}",
             type(studies).__name__ if not isinstance(studies, dict) else sorted(studies))
    for label in studies:
        if not isinstance(label, str) or label.removesuffix(_CODED) not in OBSERVATIONS:
            fail("studies", f"must be keyed by learners (an observation model of {OBSERVATIONS}, with "
                            f"{_CODED!r} for coarse coding)", label)
        by_tau = check_study_dict(studies[label], f"studies[{label!r}]", "tau")
        if not by_tau:
            fail(f"studies[{label!r}]", "must hold at least one tau", by_tau)
        for tau in by_tau:
            check_positive(f"studies[{label!r}]", tau)  # a key is a decision time: a number
    # the tables in the order of OBSERVATIONS, then the coarse learners
    obs = sorted(studies, key=lambda k: (CODINGS.index(learner_of(k)[1]), OBSERVATIONS.index(learner_of(k)[0])))
    ref = studies[BASELINE]
    taus = sorted(ref)
    base = ref[taus[0]]
    for o in obs:
        if sorted(studies[o]) != taus:
            fail("studies", f"must hold the same taus for every observation ({taus})", f"{o}: {sorted(studies[o])}")
        for t in taus:
            st = studies[o][t]
            if learner_label(st.params.observation, st.config.coding) != o:
                fail("studies", f"must hold under {o!r} studies of that learner",
                     learner_label(st.params.observation, st.config.coding))
            if not np.array_equal(st.betas, base.betas) or st.seed != base.seed:
                fail("studies", "must share the betas and the seed (the same test flows)",
                     f"{o}, tau = {t:g}: betas {st.betas.tolist()}, seed {st.seed}")
    return obs, taus, base


def compare(studies, n_flows: int | None = None, progress: bool = False) -> Knowledge:
    """Replay the studies of every observation model on common test flows: a :class:`Knowledge`.

    ``studies``: {learner: {tau: Study}}, a learner an observation model (:func:`lagpair.study.reproduce.load_extension`
    of "observations") or one learned with coarse coding (:func:`learner_label`, "vorticity, coarse": the set
    "coarse"), the same taus, betas and seed for every learner, "paper" among them; the rows are the tables in
    the order of ``conventions.OBSERVATIONS``, then the coarse learners.  ``n_flows`` (default the
    studies' number of test flows): flows 0..n_flows-1 of stream "test" of their seed.  With all of them,
    every row equals its study's own test figures to round-off.
    """
    obs, taus, base = _check_studies(studies)
    n_flows = base.test.n if n_flows is None else check_count("n_flows", n_flows, 2)
    betas = base.betas
    B = betas.size
    # one pass for every learned table of every (observation, tau)
    params_list = [studies[o][t].params for t in taus for o in obs]
    learned = evaluate_taus([studies[o][t].best_policies for t in taus for o in obs], params_list, n_flows,
                            base.seed, "test", progress=progress)
    # one pass for the heuristics (the best of each beta, naive, passive) and the forecast of every tau
    H = all_heuristics()
    rows = np.array([[studies[BASELINE][t].best_heuristic(b) for b in range(B)] for t in taus])
    fixed = [NAIVE_ROW, PASSIVE_ROW]
    heur_list = [H[np.concatenate([r, fixed])] for r in rows]
    paper = [studies[BASELINE][t].params for t in taus]
    fc = forecast_taus(paper, betas, n_flows, base.seed, "test", policies_list=heur_list, progress=progress)
    names = tuple(obs) + REFERENCE_ROWS
    R = np.empty((len(taus), B, len(names), n_flows))
    for i in range(len(taus)):
        for b, beta in enumerate(betas):
            for j in range(len(obs)):
                R[i, b, j] = learned[i * len(obs) + j].R_tot(beta)[b]
            h = fc[i].policies.R_tot(beta)
            R[i, b, len(obs)] = h[b]
            R[i, b, len(obs) + 1] = h[B]
            R[i, b, len(obs) + 2] = h[B + 1]
            R[i, b, len(obs) + 3] = fc[i].R_tot(beta)
    lam = float(np.mean([-fc[i].policies.mean("R_lambda")[0][B + 1] for i in range(len(taus))]))
    return Knowledge(np.array(taus, dtype=float), betas.copy(), names, R, rows,
                     {o: int(studies[o][taus[0]].params.n_states) for o in obs},
                     {o: int(studies[o][taus[0]].episodes) for o in obs},
                     {o: float(studies[o][taus[0]].timings.get("learning_s", np.nan)) for o in obs},
                     1.0 / lam, int(base.seed), int(n_flows))


def _check_knowledge(kn) -> Knowledge:
    if not isinstance(kn, Knowledge):
        fail("kn", "must be a Knowledge (knowledge.compare)", type(kn).__name__)
    return kn


def _learners(kn: Knowledge, coding) -> list:
    """The learner rows of ``kn`` under ``coding`` (one of ``conventions.CODINGS``), or all (None)."""
    _check_knowledge(kn)
    return [o for o in kn.observations if coding is None or learner_of(o)[1] == check_choice("coding", coding, CODINGS)]


def gains_table(kn: Knowledge, beta: float, over: str = BASELINE, threshold: float | None = None,
                z: float = Z, digits: int = 4, coding: str | None = None):
    """Per tau (rows) and learner (columns), the paired gain over ``over`` at ``beta`` (a
    :class:`~lagpair.analyses.tables.Table`), with the forecast's in the last column; with ``threshold``, each
    learner's cell also gives the answer of the rule ("pays", "does not pay", "not resolved"); ``coding``:
    only the learners of that coding (default all)."""
    from lagpair.analyses.tables import Table

    kn._r(over)
    kn._b(beta)
    digits, z = check_int("digits", digits, 0, MAX_DIGITS), check_z(z)
    threshold = None if threshold is None else check_finite("threshold", threshold)
    cols = [o for o in _learners(kn, coding) if o != over] + ["forecast"]
    rows = []
    for t in kn.taus:
        row = [f"{t:g}"]
        for c in cols:
            g, s = kn.gain(c, over, t, beta)
            cell = f"{g:+.{digits}f} ± {s:.{digits}f}"
            if threshold is not None and c != "forecast":
                v = verdict("", g, s, threshold, z, labels=("pays", "does not pay"))
                cell += f" {'not resolved' if v.answer == NOT_RESOLVED else v.answer}"
            row.append(cell)
        rows.append(row)
    rule = "" if threshold is None else f"; the rule: threshold {threshold:.4f}, z = {z:g}"
    return Table(["tau"] + cols, rows, f"<R_tot> minus {over}'s at beta = {float(beta):g}, paired over "
                                       f"{kn.n_flows:,} test flows{rule}")


def coding_table(kn: Knowledge, beta: float, threshold: float | None = None, z: float = Z, digits: int = 4):
    """Per tau (rows) and richer observation (columns), the coarse learner's <R_tot> minus the table's at
    ``beta``, paired on the test flows (with ``threshold``, the rule's answer of :meth:`Knowledge.coding_pays`:
    does coarse coding pay)."""
    from lagpair.analyses.tables import Table

    _check_knowledge(kn)._b(beta)
    digits = check_int("digits", digits, 0, MAX_DIGITS)
    found = kn.coding_pays(0.0 if threshold is None else threshold, z)
    observations = list(dict.fromkeys(o for o, _, _ in found))
    rows = []
    for t in kn.taus:
        row = [f"{t:g}"]
        for o in observations:
            v = found[(o, float(t), float(beta))]
            cell = f"{v.effect:+.{digits}f} ± {v.stderr:.{digits}f}"
            if threshold is not None:
                cell += f" {'not resolved' if v.answer == NOT_RESOLVED else v.answer}"
            row.append(cell)
        rows.append(row)
    rule = "" if threshold is None else f"; the rule: threshold {threshold:.4f}, z = {z:g}"
    return Table(["tau"] + observations, rows,
                 f"coarse coding minus the table of the same observation at beta = {float(beta):g}, paired over "
                 f"{kn.n_flows:,} test flows{rule}")


def fractions_table(kn: Knowledge, beta: float, digits: int = 3, coding: str | None = None):
    """Per tau, the forecast's gain over the best heuristic (the room) and the fraction of the way to it of every
    learner's best table (``coding``: only the learners of that coding), naive and passive
    (:meth:`Knowledge.fraction`), as a Table."""
    from lagpair.analyses.tables import Table

    _check_knowledge(kn)._b(beta)
    digits = check_int("digits", digits, 0, MAX_DIGITS)
    cols = _learners(kn, coding) + ["naive", "passive"]
    rows = []
    for t in kn.taus:
        g, s = kn.gain("forecast", "heuristic", t, beta)
        fr = [kn.fraction(c, t, beta) for c in cols]
        rows.append([f"{t:g}", f"{g:+.4f} ± {s:.4f}"] + [f"{f.fraction[0]:+.{digits}f} ± {f.stderr[0]:.{digits}f}"
                                                        for f in fr])
    return Table(["tau", "forecast - best heuristic"] + cols, rows,
                 f"fraction of the way from the best heuristic (0) to the forecast (1) at beta = {float(beta):g}, "
                 f"{kn.n_flows:,} test flows (delta-method stderr)")


def pays_table(kn: Knowledge, threshold: float, z: float = Z):
    """Per observation model (rows) and tau (columns), the answer of the rule on learning's gain over the best
    heuristic (:meth:`Knowledge.learning_pays`): where learning pays with that knowledge."""
    from lagpair.analyses.tables import Table

    _check_knowledge(kn)
    rows = [[o] + ["not resolved" if a == NOT_RESOLVED else a for a in kn.learning_pays(o, threshold, z)["answers"]]
            for o in kn.observations]
    return Table(["observation"] + [f"tau = {t:g}" for t in kn.taus], rows,
                 f"learning pays at tau when it does at some beta ({', '.join(f'{b:g}' for b in kn.betas)}); "
                 f"threshold {threshold:.4f}, z = {z:g}")


def models_table(kn: Knowledge, settle: dict | None = None):
    """The observation models as a Table: states, what they add, episodes and runs per (tau, beta), the learning
    wall time of all their taus, and (with ``settle``, :func:`settling`) the episodes after which the greedy
    table of each beta had settled ("-": not before the last checkpoint)."""
    from lagpair.conventions import OBSERVATION_KNOWS
    from lagpair.analyses.tables import Table

    _check_knowledge(kn)
    if settle is not None and not isinstance(settle, dict):
        fail("settle", "must be a result of settling (a dict) or None", type(settle).__name__)
    head = ["observation", "states", "sees", "episodes per run", "learning (s)"]
    if settle is not None:
        head.append("settled after (per beta)")
    rows = []
    for o in kn.observations:
        observation, coding = learner_of(o)
        sees = OBSERVATION_KNOWS[observation] + ("; coarse coding (conventions.CODING)" if coding == "coarse" else "")
        row = [o, f"{kn.n_states[o]}", sees, f"{kn.episodes[o]:,}", f"{kn.learning_s[o]:.0f}"]
        if settle is not None:
            row.append(", ".join("-" if e is None else f"{e:,}" for e in settle[o]["settled"]) if o in settle
                       else "")
        rows.append(row)
    return Table(head, rows, "learning time: the wall time of every tau of the model (one flow pass), on the "
                             "machine of the data's provenance")


def claim_table(result: dict, digits: int = 4):
    """:meth:`Knowledge.claim`'s verdicts (one row per observation and beta) as a Table."""
    from lagpair.analyses.verdicts import table

    if not isinstance(result, dict) or any(k not in result for k in ("growth", "large", "threshold", "z", "answer")):
        fail("result", "must be a result of Knowledge.claim", type(result).__name__)
    rows = [v for o in result["growth"] for pair in zip(result["large"][o], result["growth"][o]) for v in pair]
    return table(rows, digits,
                 caption=f"the rule: threshold {result['threshold']:.4f}, z = {result['z']:g}; "
                         f"answer: {result['answer']}")


def settled_at(differences, stderrs, checkpoints, z: float = Z):
    """The first checkpoint from which every later greedy table is within ``z`` paired stderr of the last one
    (``differences``, ``stderrs``: each checkpoint's <R_tot> minus the last's, paired on the same flows;
    chapter 6's reading of a learning run), or None if no earlier checkpoint is."""
    d = check_finite_array("differences", differences, ndim=1)
    s = check_finite_array("stderrs", stderrs, ndim=1)
    marks = check_finite_array("checkpoints", checkpoints, ndim=1)
    if s.shape != d.shape or marks.shape != d.shape:
        fail("stderrs", "must hold one value per checkpoint, as differences and checkpoints do",
             f"shapes {d.shape}, {s.shape}, {marks.shape}")
    if (s < 0).any():
        fail("stderrs", "must be >= 0", s.tolist())
    z = check_z(z)
    checkpoints = [check_int("checkpoints", c, 0) for c in np.asarray(checkpoints).tolist()]
    close = np.abs(d) <= z * s
    for i in range(d.size - 1):
        if close[i:-1].all():
            return int(checkpoints[i])
    return None


def settling(observations, params, betas, episodes: int, checkpoints, n_flows: int = 5_000, seed: int = 0) -> dict:
    """One learning run per learner with greedy tables stored at ``checkpoints``, each validated on
    flows 0..n_flows-1 of stream "validation" (chapter 6's protocol for one run).

    ``observations``: learners (:func:`learner_label`: an observation model, or one with ", coarse");
    ``params``: the ControlParams (its observation replaced by each learner's).  Returns
    {observation: {"checkpoints" (C,), "R_tot", "stderr" (C, B) of the greedy tables, "minus_last",
    "minus_last_stderr" (C, B) each table minus the last one (paired), "settled" (B,) of :func:`settled_at`,
    "changed" (C, B) the states whose greedy action differs from the last table's, "n_states"}}.
    """
    from dataclasses import replace

    from lagpair.extensions import learn
    from lagpair.model.params import check_params

    if isinstance(observations, (str, bytes, dict)) or not hasattr(observations, "__iter__"):
        fail("observations", "must be a list of learners (learner_label)", observations)
    observations = list(observations)
    for o in observations:
        learner_of(o)
    params = check_params(params)
    betas = [check_beta("beta", b) for b in np.atleast_1d(np.asarray(betas, dtype=object))]
    episodes = check_count("episodes", episodes)
    if isinstance(checkpoints, (str, bytes)) or not hasattr(checkpoints, "__iter__"):
        fail("checkpoints", "must be a list of episode counts", checkpoints)
    marks = tuple(check_int("checkpoints", c, 1, episodes) for c in checkpoints)
    if not marks:
        fail("checkpoints", "must hold at least one episode count", list(marks))
    n_flows = check_count("n_flows", n_flows, 2)
    out = {}
    for o in observations:
        observation, coding = learner_of(o)
        p = replace(params, observation=observation)
        run = learn(betas, p, episodes=episodes, seed=seed, checkpoints=marks, coding=coding)
        snap = run.extra["checkpoint_policies"]  # (C, B, S)
        C, B, S = snap.shape
        ev = evaluate(snap.reshape(-1, S), p, n_flows=n_flows, seed=seed, stream="validation")
        R, se, d, sd = (np.empty((C, B)) for _ in range(4))
        for b, beta in enumerate(betas):
            m, s = ev.mean("R_tot", beta)
            R[:, b], se[:, b] = m.reshape(C, B)[:, b], s.reshape(C, B)[:, b]
            for c in range(C):
                d[c, b], sd[c, b] = ev.paired_difference(c * B + b, (C - 1) * B + b, beta)
        marks_done = np.asarray(run.extra["checkpoints"])
        out[o] = {"checkpoints": marks_done, "R_tot": R, "stderr": se, "minus_last": d, "minus_last_stderr": sd,
                  "settled": [settled_at(d[:, b], sd[:, b], marks_done) for b in range(B)],
                  "changed": (snap != snap[-1]).sum(axis=2), "n_states": S}
    return out
