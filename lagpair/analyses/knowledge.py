r"""What the agents need to know: the abstract's "large decision times require enhanced knowledge of the flow".

The paper's agents see the paper's 16 states (:mod:`lagpair.model.states`): the direction-projected gradient at the
decision instant, four levels of each of sigma_par and sigma_perp, no clock, no memory.  A decision held for
tau ~ 1/lambda or longer must anticipate how the flow changes over the interval.  This module tests whether
seeing more pays, with the observation models of :data:`lagpair.conventions.OBSERVATIONS` (each learned by the
same protocol, ``lagpair reproduce --extension observations``) and the forecast reference of
:mod:`lagpair.analyses.forecast` (the pair that knows the coming interval's maps) as the reference above them.

:func:`compare` replays (:func:`replay`), on common test flows (stream "test" of the studies' seed, flows that
chose nothing), the best learned policy of every (observation, tau, beta) -- chosen on the selection flows by
its own study -- the best heuristic of each (tau, beta) (chosen on the selection flows of the paper-state
study), naive, passive and the forecast, all on **one** set of flows for every tau (one flow pass for the
learned tables, one for the heuristics and the forecast, the same realizations).  Every difference is
therefore paired, between observation models, against the heuristics and the forecast, and across taus.  It
returns a :class:`Knowledge`, which keeps of the per-flow R_tot only what every figure of it needs: at each
beta, the means of the rows at every tau and their covariance over the flows (every figure is a linear
combination of rows at one beta, or a ratio of two such, :meth:`Knowledge.combine`).  :meth:`Knowledge.save`
and :meth:`Knowledge.load` store and read it (chapter 10 reads the committed one: the replay takes minutes).
Its methods give

* :meth:`Knowledge.gain` -- the paired <R_tot> difference of two rows (an observation's best policy, "paper",
  "heuristic", "naive", "passive", "forecast") at (tau, beta);
* :meth:`Knowledge.fraction` -- the fraction of the way from the best heuristic (0) to the forecast (1)
  (:func:`lagpair.analyses.forecast.gap_of_moments`, delta method);
* :meth:`Knowledge.knowledge_gains` -- an observation's gain over the paper's 16 states, an
  :class:`~lagpair.analyses.estimates.Estimate` per (tau, beta), intervals simultaneous over the cells;
* :meth:`Knowledge.learning_gains` -- an observation's gain over the best heuristic: the taus at which learning
  gains with that knowledge (how the range moves with what the agents see);
* :meth:`Knowledge.claim` -- the abstract's claim: does a richer observation, where it has settled, gain more
  over the 16 states at the decision times beyond the Lyapunov time than at the smallest tau compared?  The
  effect is a difference of paired differences across taus, itself paired flow by flow; a learner that has
  not settled gives a lower bound and no conclusion.

:func:`settling` learns one run per observation model with checkpoints and validates every checkpoint's
greedy table, the way chapter 6 judges when a table has settled; :func:`settle_learners` does it for every
learner of the studies at their own budgets, :func:`save_settling` and :func:`load_settling` store and read the
result (chapter 10 reads the committed one: one run per learner takes minutes).

A row is a *learner*: an observation model learned as a table, or the same model learned with coarse coding
(``conventions.CODING``; the set "coarse"), named by :func:`learner_label` ("vorticity, coarse");
:meth:`Knowledge.coding_gains` gives coarse coding's gain over the table of its observation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair.conventions import CODING, CODINGS, OBSERVATIONS, check_coding
from lagpair.analyses.estimates import DRAWS, LEVEL, Estimate, best_run_draws, critical_value, estimate
from lagpair.extensions import evaluate, evaluate_taus
from lagpair.analyses.forecast import forecast_taus, gap_of_moments
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, all_heuristics
from lagpair.control.stats import CoMoments
from lagpair._runtime.checks import (check_beta, check_choice, check_count, check_finite, check_finite_array,
                                     check_int, check_positive, fail)
from lagpair.analyses.verdicts import MAX_DIGITS, check_study_dict

__all__ = ["BASELINE", "REFERENCE_ROWS", "KNOWLEDGE_FORMAT", "SETTLING_FRACTIONS", "Knowledge", "replay", "compare",
           "gains_table", "fractions_table", "learning_table", "models_table", "claim_table", "coding_table",
           "settling", "settle_learners", "save_settling", "load_settling", "settled_taus", "settled_at", "learner_label",
           "learner_of", "load_learners", "AHEAD", "LADDER_RUNGS", "load_ladder", "ladder_gains", "ladder_cells",
           "ladder_table", "pairs_words", "ladder_finding", "ladder_reading", "TWO_INTERVAL"]

#: The observation model every other is compared with: the paper's 16 states.
BASELINE = "paper"
#: The rows of a :class:`Knowledge` that are not learned policies.
REFERENCE_ROWS = ("heuristic", "naive", "passive", "forecast")
#: The row of the two-interval forecast (:func:`lagpair.analyses.forecast.two_interval_taus`), in a replay that asks
#: for it (:func:`replay`'s ``two_interval``), after :data:`REFERENCE_ROWS`.
TWO_INTERVAL = "forecast2"
#: The checkpoints of a settling run, as fractions of its learner's episodes (:func:`settle_learners`): from
#: 1/16 of the budget, doubling, then 3/4 and the last table, which every other is compared with.
SETTLING_FRACTIONS = (1 / 16, 1 / 8, 1 / 4, 1 / 2, 3 / 4, 1.0)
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


#: The version of the file :meth:`Knowledge.save` writes.
KNOWLEDGE_FORMAT = 1


@dataclass(frozen=True)
class Knowledge:
    """Every row at every (tau, beta) on common test flows (:func:`compare`), as the flows' moments.

    taus (T,), betas (B,); rows: the observation models (their best learned policies) then
    :data:`REFERENCE_ROWS`; means (T, B, rows): <R_tot> of each row over the flows at the beta of its column
    (Eq. totreward); covariance (B, T * rows, T * rows): at each beta, the sample covariance (ddof = 1) over the
    flows of the per-flow R_tot of the (tau, row) pairs, pair (t, r) at index t * rows + r, so that a linear
    combination sum_i w_i R_i of rows at one beta has the mean sum_i w_i <R_i> and the standard error
    sqrt(w' S w / V) (:meth:`combine`): every paired difference, across rows and across taus, without the
    flows themselves (:meth:`from_flows` computes both from per-flow values);
    heuristic_row (T, B): the row (0..80) of the best heuristic, chosen on the paper study's selection flows;
    n_states, episodes, learning_s: per observation model, the table size, the episodes of each run and the
    learning wall time of its studies (every tau learns on one flow pass: one time for all); lyapunov_time: 1 / lambda, lambda = -<R_lambda> of
    passive on these flows (mean over taus); seed, n_flows: the flows (stream "test"); run_draws (T, B, rows,
    D) or None: for every learner row, D bootstrap draws over its learning runs of its best-of-K test <R_tot>
    (:func:`lagpair.analyses.estimates.best_run_draws` on its study's per-run selection and test figures; one
    resample of the runs for all taus of a learner, since one learning run learns every tau on one flow pass,
    and independent resamples for different learners, whose runs are independent), 0 for the reference rows:
    the run-to-run and selection spread that every :meth:`estimate` adds to the flow noise; provenance: how it
    was made (:func:`lagpair.study.protocol.provenance`, with the replay's wall time "seconds"), or None.
    """

    taus: np.ndarray
    betas: np.ndarray
    rows: tuple
    means: np.ndarray
    covariance: np.ndarray
    heuristic_row: np.ndarray
    n_states: dict
    episodes: dict
    learning_s: dict
    lyapunov_time: float
    seed: int
    n_flows: int
    run_draws: np.ndarray | None = None
    provenance: dict | None = None

    def __post_init__(self):
        T, B, R = np.size(self.taus), np.size(self.betas), len(self.rows)
        shapes = {"means": (T, B, R), "covariance": (B, T * R, T * R), "heuristic_row": (T, B)}
        for name, shape in shapes.items():
            if np.shape(getattr(self, name)) != shape:
                fail(name, f"must have shape {shape} (taus, betas, rows)", f"shape {np.shape(getattr(self, name))}")
        check_finite_array("means", self.means)
        check_finite_array("covariance", self.covariance)
        check_count("n_flows", self.n_flows, 2)
        if self.run_draws is not None and np.shape(self.run_draws)[:3] != (T, B, R):
            fail("run_draws", f"must have shape ({T}, {B}, {R}, D) or be None", f"shape {np.shape(self.run_draws)}")

    @classmethod
    def from_flows(cls, taus, betas, rows, R_tot, heuristic_row, n_states, episodes, learning_s,
                   lyapunov_time, seed, run_draws=None, provenance=None) -> "Knowledge":
        """The Knowledge of per-flow values ``R_tot`` (T, B, rows, V): the means over the V flows and, at each
        beta, the covariance of the T x rows per-flow series (:class:`lagpair.control.stats.CoMoments`); the
        other arguments as the fields of :class:`Knowledge`."""
        R = check_finite_array("R_tot", R_tot, ndim=4)
        T, B, n_rows, V = R.shape
        if V < 2:
            fail("R_tot", "must hold at least 2 flows (a covariance)", f"shape {R.shape}")
        moments = CoMoments.from_data(R.transpose(1, 0, 2, 3).reshape(B, T * n_rows, V))
        means = moments.mean.reshape(B, T, n_rows).transpose(1, 0, 2)
        return cls(np.asarray(taus, dtype=float), np.asarray(betas, dtype=float), tuple(rows),
                   np.ascontiguousarray(means), moments.covariance(), np.asarray(heuristic_row), n_states,
                   episodes, learning_s, float(lyapunov_time), int(seed), int(V), run_draws, provenance)

    @property
    def observations(self) -> tuple:
        return tuple(r for r in self.rows if r not in REFERENCE_ROWS and r != TWO_INTERVAL)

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

    def _weights(self, combination) -> tuple:
        """(b, w): the beta index and the weights (T * rows,) of ``combination``, a list of (weight, row, tau,
        beta) at one beta."""
        if isinstance(combination, (str, bytes)) or not hasattr(combination, "__iter__"):
            fail("combination", "must be a list of (weight, row, tau, beta)", combination)
        w = np.zeros(self.taus.size * len(self.rows))
        b = None
        for term in combination:
            if not isinstance(term, (tuple, list)) or len(term) != 4:
                fail("combination", "must be a list of (weight, row, tau, beta)", term)
            weight, row, tau, beta = term
            if b is not None and self._b(beta) != b:
                fail("combination", "must hold rows at one beta (the covariance is over the flows of one beta)",
                     f"betas {self.betas[b]:g} and {float(beta):g}")
            b = self._b(beta)
            w[self._t(tau) * len(self.rows) + self._r(row)] += check_finite("combination", weight)
        if b is None:
            fail("combination", "must hold at least one (weight, row, tau, beta)", combination)
        return b, w

    def _moments(self, b: int) -> CoMoments:
        """The moments over the flows of the T * rows per-flow series at beta index ``b``."""
        return CoMoments(self.n_flows, self.means[:, b].reshape(-1), self.covariance[b] * (self.n_flows - 1))

    def combine(self, combination) -> tuple:
        """(mean, stderr) over the flows of the per-flow linear combination of rows ``combination``, a list of
        (weight, row, tau, beta) at one beta: sum_i w_i <R_i> and sqrt(w' S w / V), S the covariance of the
        rows over the flows at that beta (paired flow by flow, across rows and across taus)."""
        b, w = self._weights(combination)
        mean, stderr = self._moments(b).weighted(w)
        return float(mean), float(stderr)

    def mean(self, row: str, tau: float, beta: float) -> tuple:
        """(<R_tot>, stderr) of ``row`` at (tau, beta)."""
        return self.combine([(1.0, row, tau, beta)])

    def gain(self, row: str, over: str, tau: float, beta: float) -> tuple:
        """(paired <R_tot> difference ``row`` - ``over``, its stderr) at (tau, beta)."""
        return self.combine([(1.0, row, tau, beta), (-1.0, over, tau, beta)])

    def fraction(self, row: str, tau: float, beta: float):
        """Where ``row`` sits between the best heuristic (0) and the forecast (1): a
        :class:`~lagpair.analyses.forecast.Gap` (fraction, stderr, gain, reach ...) of one policy
        (:func:`lagpair.analyses.forecast.gap_of_moments` on x = row - heuristic and y = forecast - heuristic,
        whose variances are quadratic forms of the covariance)."""
        t, b = self._t(tau), self._b(beta)
        _, wx = self._weights([(1.0, row, tau, beta), (-1.0, "heuristic", tau, beta)])
        _, wy = self._weights([(1.0, "forecast", tau, beta), (-1.0, "heuristic", tau, beta)])
        moments = self._moments(b)
        reach = float(moments.mean @ wy)
        if not reach > 0:
            fail("tau", f"must be one where the forecast is above the best heuristic on average (beta = {beta:g})",
                 tau)

        def variance(a, c):
            return np.array([self.n_flows * moments.weighted(ai * wx + ci * wy)[1] ** 2 for ai, ci in zip(a, c)])

        return gap_of_moments([float(moments.mean @ wx)], reach, variance, self.n_flows,
                              int(self.heuristic_row[t, b]), name="tau")

    def save(self, path, command: str | None = None) -> None:
        """Write this Knowledge to ``path`` (.npz, compressed): its arrays and, as JSON, the rest with the
        provenance (:attr:`provenance`, or :func:`lagpair.study.protocol.provenance` taken now; ``command``: the
        command that recomputes it).  :meth:`load` reads it back, bit for bit.  The run draws are best-of-K
        picks, each series (tau, beta, row) a few distinct values: they are stored as those values and the
        index of each draw among them."""
        import json

        from lagpair.study.protocol import provenance

        prov = dict(self.provenance) if self.provenance is not None else provenance(command)
        if command is not None:
            prov["command"] = str(command)
        nan_none = {o: None if not np.isfinite(v) else float(v) for o, v in self.learning_s.items()}
        meta = {"format": KNOWLEDGE_FORMAT, "rows": list(self.rows), "n_states": dict(self.n_states),
                "episodes": dict(self.episodes), "learning_s": nan_none, "lyapunov_time": float(self.lyapunov_time),
                "seed": int(self.seed), "n_flows": int(self.n_flows), "provenance": prov}
        arrays = {"taus": self.taus, "betas": self.betas, "means": self.means, "covariance": self.covariance,
                  "heuristic_row": self.heuristic_row}
        if self.run_draws is not None:
            arrays["draw_values"], arrays["draw_index"] = _draw_table(np.asarray(self.run_draws, dtype=float))
        np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(cls, path) -> "Knowledge":
        """The Knowledge written by :meth:`save` to ``path``; ValueError naming ``path`` if it is not one."""
        import json

        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in z.files if k != "meta"}
        except (OSError, KeyError, ValueError) as err:
            fail("path", "must be a file written by Knowledge.save", f"{path} ({err})")
        if not isinstance(meta, dict) or meta.get("format") != KNOWLEDGE_FORMAT:
            fail("path", f"must be a file of format {KNOWLEDGE_FORMAT} (Knowledge.save)",
                 meta.get("format") if isinstance(meta, dict) else type(meta).__name__)
        try:
            learning_s = {o: np.nan if v is None else float(v) for o, v in meta["learning_s"].items()}
            fields = (arrays["taus"], arrays["betas"], tuple(meta["rows"]), arrays["means"], arrays["covariance"],
                      arrays["heuristic_row"], meta["n_states"], meta["episodes"], learning_s,
                      meta["lyapunov_time"], meta["seed"], meta["n_flows"])
        except KeyError as err:
            fail("path", "must be a file written by Knowledge.save", f"{path} lacks {err}")
        draws = None
        if "draw_values" in arrays:
            values, index = arrays["draw_values"], arrays["draw_index"]
            series = values.reshape(-1, values.shape[-1])
            draws = series[np.arange(series.shape[0])[:, None], index.reshape(series.shape[0], -1)]
            draws = draws.reshape(index.shape)
        return cls(*fields, draws, meta.get("provenance"))

    def _scale(self) -> str:
        return f"{self.n_flows:,} test flows"

    def draws(self, row: str, tau: float, beta: float) -> np.ndarray:
        """(D,) the bootstrap draws over the learning runs of ``row``'s best-of-K test <R_tot> at (tau, beta),
        zeros for a reference row or without :attr:`run_draws` (one draw)."""
        r, t, b = self._r(row), self._t(tau), self._b(beta)
        return np.zeros(1) if self.run_draws is None else self.run_draws[t, b, r]

    def run_sd(self, combination) -> float:
        """The run-to-run and selection spread of a linear combination of rows: ``combination`` a list of
        (weight, row, tau, beta), its bootstrap draws combined draw by draw, their standard deviation."""
        total = sum(w * self.draws(row, t, b) for w, row, t, b in combination)
        total = np.atleast_1d(total)
        return float(total.std(ddof=1)) if total.size > 1 else 0.0

    def estimate(self, row: str, over: str, tau: float, beta: float, family: int = 1, level: float = LEVEL,
                 words: dict | None = None) -> Estimate:
        """The paired gain ``row`` - ``over`` at (tau, beta) as an :class:`~lagpair.analyses.estimates.Estimate`:
        the paired flow noise of these common flows and, in quadrature, the spread over the learning runs of
        both rows (:meth:`run_sd`; the two learners' runs are independent), simultaneous over ``family``;
        ``words``: its sentence's parts (default: ``row`` gains ... over ``over``)."""
        g, s = self.gain(row, over, tau, beta)
        sd = self.run_sd([(1.0, row, tau, beta), (-1.0, over, tau, beta)])
        return estimate(g, s, sd, level, family, **(self._words(row, over) if words is None else words))

    def _words(self, row: str, over: str) -> dict:
        name = {"paper": "the 16 states", "heuristic": "the best heuristic"}.get(over, over)
        return {"subject": row, "over": f"over {name}", "against": f"to {name}"}

    def knowledge_gains(self, observation: str, level: float = LEVEL) -> list:
        """``observation``'s gain over the paper's 16 states at every (tau, beta): T lists of B Estimates,
        simultaneous over the T x B cells (Bonferroni)."""
        self._r(observation)
        m = self.taus.size * self.betas.size
        return [[self.estimate(observation, BASELINE, t, b, m, level) for b in self.betas] for t in self.taus]

    def coding_gains(self, level: float = LEVEL) -> dict:
        """Each coarse learner's gain over the table of its observation (``conventions.CODING``):
        {(observation, tau, beta): Estimate} for every coarse learner whose table is a row too, simultaneous
        over all of them."""
        pairs = [(row, learner_of(row)[0]) for row in self.observations
                 if learner_of(row)[1] == "coarse" and learner_of(row)[0] in self.observations]
        m = max(1, len(pairs) * self.taus.size * self.betas.size)
        return {(o, float(t), float(b)): self.estimate(row, o, t, b, m, level, {
            "subject": row, "over": f"over the {o} table", "against": f"to the {o} table"})
            for row, o in pairs for t in self.taus for b in self.betas}

    def learning_gains(self, observation: str, level: float = LEVEL) -> dict:
        """``observation``'s gain over the best heuristic at every (tau, beta), simultaneous over the T x B
        cells: {"estimates" (T lists of B), "answers" (T,): "gains" when the interval of some beta is above
        zero, "loses" when every one is below, else "not resolved"; "gains_at" (the taus that gain)}."""
        self._r(observation)
        m = self.taus.size * self.betas.size
        ests = [[self.estimate(observation, "heuristic", t, b, m, level) for b in self.betas] for t in self.taus]
        answers = ["gains" if any(e.sign > 0 for e in row) else "loses" if all(e.sign < 0 for e in row)
                   else "not resolved" for row in ests]
        return {"estimates": ests, "answers": answers,
                "gains_at": [float(t) for t, a in zip(self.taus, answers) if a == "gains"]}

    def large_taus(self) -> np.ndarray:
        """The taus at or beyond the Lyapunov time 1/lambda (the decisions held long enough to need a forecast)."""
        return self.taus[self.taus >= self.lyapunov_time]

    def _large(self) -> np.ndarray:
        large = self.large_taus()
        if not large.size or large.min() <= self.taus.min():
            fail("taus", "must hold a tau below the Lyapunov time and one at or beyond it",
                 f"{self.taus.tolist()}, 1/lambda = {self.lyapunov_time:.3f}")
        return large

    def _growth(self, observation: str, taus, beta: float) -> tuple:
        """(big, grow): ``observation``'s gain over the 16 states averaged over ``taus``, and that minus its gain
        at the smallest tau, as combinations (weight, row, tau, beta) of :meth:`combine`."""
        t0 = float(self.taus.min())
        big = [(w / len(taus), r, t, beta) for t in taus for w, r in ((1.0, observation), (-1.0, BASELINE))]
        return big, big + [(-1.0, observation, t0, beta), (1.0, BASELINE, t0, beta)]

    def knowledge_growth(self, observation: str, beta: float) -> tuple:
        """(effect, stderr): ``observation``'s gain over the 16 states averaged over :meth:`large_taus` minus
        its gain at the smallest tau, paired flow by flow (the taus share their flows)."""
        self._r(observation)
        self._b(beta)
        return self.combine(self._growth(observation, self._large().tolist(), beta)[1])

    def claim(self, settled=None, level: float = LEVEL) -> dict:
        """The abstract's "large decision times require enhanced knowledge of the flow", on these learners.

        Per richer learner and beta two estimates, simultaneous over all of them (Bonferroni): "large", its gain
        over the 16 states averaged over the large taus (tau >= 1/lambda) where it has settled, and "growth",
        that gain minus its gain at the smallest tau (:meth:`knowledge_growth`, paired flow by flow).  A learner
        that has not settled at any large tau (``settled``: {learner: the taus at which it has settled at
        every beta}; None: every learner at every tau) gives a lower bound only, and no conclusion: status
        "lower bound".  Otherwise an (observation, beta) "supports" the claim when both intervals are above
        zero, "contradicts" it when either is below, else "not resolved".  The claim "holds" when some
        (observation, beta) supports it, "does not hold" when every settled one contradicts it, else "not
        resolved"; with no settled learner, "no conclusion (no richer learner has settled)".  Returns
        {"answer", "large", "growth" ({observation: B Estimates}), "status", "supporting", "large_taus",
        "used_taus" ({observation: the large taus used})}."""
        critical_value(level)  # the level is checked before the data
        rich = [o for o in self.observations if o != BASELINE]
        large = self._large()
        if settled is not None and not isinstance(settled, dict):
            fail("settled", "must be a dict {learner: taus where it has settled} or None", type(settled).__name__)
        used = {o: [float(t) for t in large if settled is None or any(np.isclose(t, u) for u in
                                                                          settled.get(o, ()))] for o in rich}
        m = max(1, 2 * sum(1 for o in rich if used[o]) * self.betas.size)
        at_large, growth, status = {}, {}, {}
        for o in rich:
            at_large[o], growth[o] = [], []
            taus = used[o] or large.tolist()
            for b in self.betas:
                big, grow = self._growth(o, taus, b)
                w = self._words(o, BASELINE)
                at_large[o].append(estimate(*self.combine(big), self.run_sd(big), level, m, **w))
                growth[o].append(estimate(*self.combine(grow), self.run_sd(grow), level, m, subject=f"{o}'s gain",
                                          gain="grows by", loss="shrinks by", over="at the large taus",
                                          against="at the large taus", noun="growth"))
                pair = (at_large[o][-1].sign, growth[o][-1].sign)
                status[(o, float(b))] = ("lower bound" if not used[o] else "supports" if pair == (1, 1)
                                         else "contradicts" if -1 in pair else "not resolved")
        judged = {v for v in status.values() if v != "lower bound"}
        answer = ("no conclusion (no richer learner has settled)" if not judged else
                  "holds" if "supports" in judged else "does not hold" if judged == {"contradicts"}
                  else "not resolved")
        return {"answer": answer, "large": at_large, "growth": growth, "status": status,
                "supporting": [k for k, v in status.items() if v == "supports"],
                "large_taus": large.tolist(), "used_taus": used}


def _draw_table(draws: np.ndarray) -> tuple:
    """(values (..., U), index (..., D)) of draws (..., D): each series' distinct values (padded with its last)
    and the index of every draw among them, ``values[..., index] == draws`` bit for bit (uint8 while a series
    holds at most 256 values, int64 beyond)."""
    series = draws.reshape(-1, draws.shape[-1])
    found = [np.unique(x, return_inverse=True) for x in series]
    U = max(u.size for u, _ in found)
    values = np.array([np.concatenate([u, np.full(U - u.size, u[-1])]) for u, _ in found])
    index = np.array([i for _, i in found], dtype=np.uint8 if U <= 256 else np.int64)
    return values.reshape(draws.shape[:-1] + (U,)), index.reshape(draws.shape)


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


def replay(studies, n_flows: int | None = None, progress: bool = False, command: str | None = None,
           two_interval: bool = False) -> dict:
    """Replay the studies of every observation model on common test flows: the per-flow values of :func:`compare`.

    ``studies``: {learner: {tau: Study}}, a learner an observation model (:func:`lagpair.study.reproduce.load_extension`
    of "observations") or one learned with coarse coding (:func:`learner_label`, "vorticity, coarse": the set
    "coarse"), the same taus, betas and seed for every learner, "paper" among them; the rows are the tables in
    the order of ``conventions.OBSERVATIONS``, then the coarse learners.  ``n_flows`` (default the
    studies' number of test flows): flows 0..n_flows-1 of stream "test" of their seed.  With all of them,
    every row equals its study's own test figures to round-off.  Returns the arguments of
    :meth:`Knowledge.from_flows`, among them "R_tot" (T, B, rows, V) the per-flow R_tot; with ``two_interval``,
    the two-interval forecast on the same flows is the last row (:data:`TWO_INTERVAL`); its "provenance"
    (``command``: the command that recomputes it) is taken when the replay starts, with its wall time.
    """
    import time

    from lagpair.study.protocol import provenance

    prov = provenance(command)
    start = time.perf_counter()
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
    names = tuple(obs) + REFERENCE_ROWS + ((TWO_INTERVAL,) if two_interval else ())
    if two_interval:
        from lagpair.analyses.forecast import two_interval_taus

        f2 = two_interval_taus(paper, betas, n_flows, base.seed, "test", progress=progress)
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
            if two_interval:
                R[i, b, len(obs) + 4] = f2[i].R_tot(beta)[b]
    lam = float(np.mean([-fc[i].policies.mean("R_lambda")[0][B + 1] for i in range(len(taus))]))
    # the spread over the learning runs: one resample of a learner's runs for all its taus (one run learns
    # every tau), an independent one for each learner (seed j)
    draws = np.zeros((len(taus), B, len(names), DRAWS))
    for j, o in enumerate(obs):
        for i, t in enumerate(taus):
            st = studies[o][t]
            if st.selection.R_tot.shape[0] >= 2:
                draws[i, :, j] = best_run_draws(st.selection.R_tot, st.test.R_tot, DRAWS, seed=j).T
    prov["seconds"] = round(time.perf_counter() - start, 1)
    return {"taus": np.array(taus, dtype=float), "betas": betas.copy(), "rows": names, "R_tot": R,
            "heuristic_row": rows, "n_states": {o: int(studies[o][taus[0]].params.n_states) for o in obs},
            "episodes": {o: int(studies[o][taus[0]].episodes) for o in obs},
            "learning_s": {o: float(studies[o][taus[0]].timings.get("learning_s", np.nan)) for o in obs},
            "lyapunov_time": 1.0 / lam, "seed": int(base.seed), "run_draws": draws, "provenance": prov}


def compare(studies, n_flows: int | None = None, progress: bool = False, command: str | None = None,
            two_interval: bool = False) -> Knowledge:
    """Replay the studies of every observation model on common test flows (:func:`replay`, whose arguments
    these are): a :class:`Knowledge`, the per-flow values kept as their moments (:meth:`Knowledge.from_flows`).
    With all the test flows every row equals its study's own test figures to round-off.  This is the
    command that recomputes the committed ``book/data/paper/knowledge.npz`` (:meth:`Knowledge.save`)."""
    return Knowledge.from_flows(**replay(studies, n_flows, progress, command, two_interval))


def _check_knowledge(kn) -> Knowledge:
    if not isinstance(kn, Knowledge):
        fail("kn", "must be a Knowledge (knowledge.compare)", type(kn).__name__)
    return kn


def _learners(kn: Knowledge, coding) -> list:
    """The learner rows of ``kn`` under ``coding`` (one of ``conventions.CODINGS``), or all (None)."""
    _check_knowledge(kn)
    return [o for o in kn.observations if coding is None or learner_of(o)[1] == check_choice("coding", coding, CODINGS)]


def gains_table(kn: Knowledge, beta: float, over: str = BASELINE, intervals: bool = False,
                digits: int = 4, coding: str | None = None, lower_bounds=None):
    """Per tau (rows) and learner (columns), the paired gain over ``over`` at ``beta`` (a
    :class:`~lagpair.analyses.tables.Table`), with the forecast reference's in the last column; with
    ``intervals``, each learner's cell is the gain with its 95% interval (flow noise and the spread over the learning runs, simultaneous over the
    table's learner cells); ``lower_bounds``: {learner: taus} where the learner has not settled, its cell marked
    "(lower bound)"; ``coding``: only the learners of that coding (default all)."""
    from lagpair.analyses.tables import Table

    kn._r(over)
    kn._b(beta)
    digits = check_int("digits", digits, 0, MAX_DIGITS)
    cols = [o for o in _learners(kn, coding) if o != over] + ["forecast"]
    m = max(1, (len(cols) - 1) * kn.taus.size)
    lower = {} if lower_bounds is None else lower_bounds
    rows = []
    for t in kn.taus:
        row = [f"{t:g}"]
        for c in cols:
            g, s = kn.gain(c, over, t, beta)
            cell = (kn.estimate(c, over, t, beta, m).cell() if intervals and c != "forecast"
                    else f"{g:+.{digits}f} ± {s:.{digits}f}")
            if any(np.isclose(t, u) for u in lower.get(c, ())):
                cell += " (lower bound)"
            row.append(cell)
        rows.append(row)
    how = (f"; learners: 95% intervals of the flow noise and the runs, simultaneous over the {m} learner cells" if intervals
           else "; plus or minus one paired stderr")
    return Table(["tau"] + cols, rows, f"<R_tot> minus {over}'s at beta = {float(beta):g}, paired over "
                                       f"{kn.n_flows:,} test flows{how}")


def coding_table(kn: Knowledge, beta: float):
    """Per tau (rows) and richer observation (columns), the coarse learner's <R_tot> minus the table's at
    ``beta``, paired on the test flows, with its interval (:meth:`Knowledge.coding_gains`)."""
    from lagpair.analyses.tables import Table

    _check_knowledge(kn)._b(beta)
    found = kn.coding_gains()
    observations = list(dict.fromkeys(o for o, _, _ in found))
    rows = [[f"{t:g}"] + [found[(o, float(t), float(beta))].cell() for o in observations] for t in kn.taus]
    return Table(["tau"] + observations, rows,
                 f"coarse coding minus the table of the same observation at beta = {float(beta):g}, paired over "
                 f"{kn.n_flows:,} test flows; 95% intervals simultaneous over every (learner, tau, beta)")


def fractions_table(kn: Knowledge, beta: float, digits: int = 3, coding: str | None = None):
    """Per tau, the forecast reference's gain over the best heuristic and the fraction of the way to it of every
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


def learning_table(kn: Knowledge):
    """Per learner (rows) and tau (columns), whether learning gains over the best heuristic with that
    knowledge (:meth:`Knowledge.learning_gains`: "gains" when the interval of some beta is above zero)."""
    from lagpair.analyses.tables import Table

    _check_knowledge(kn)
    rows = [[o] + kn.learning_gains(o)["answers"] for o in kn.observations]
    return Table(["learner"] + [f"tau = {t:g}" for t in kn.taus], rows,
                 f"learning gains at tau when the 95% interval (flow noise and runs, simultaneous over the taus and the "
                 f"betas {', '.join(f'{b:g}' for b in kn.betas)}) of some beta is above zero")


def models_table(kn: Knowledge, settle: dict | None = None):
    """The observation models as a Table: states, what they add, episodes and runs per (tau, beta), the learning
    wall time of all their taus, and (with ``settle``, :func:`settling`) the episodes after which the greedy
    table of each beta had settled ("not settled": not before the last checkpoint; "not checked": a learner
    ``settle`` lacks)."""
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
            row.append(", ".join("not settled" if e is None else f"{e:,}" for e in settle[o]["settled"])
                       if o in settle else "not checked")
        rows.append(row)
    return Table(head, rows, "learning time: the wall time of every tau of the model (one flow pass), on the "
                             "machine of the data's provenance")


def claim_table(result: dict):
    """:meth:`Knowledge.claim`'s estimates (one row per observation and beta: the gain at the large taus and
    its growth from the smallest tau) as a Table."""
    from lagpair.analyses.estimates import estimates_table

    if not isinstance(result, dict) or any(k not in result for k in ("growth", "large", "status", "answer")):
        fail("result", "must be a result of Knowledge.claim", type(result).__name__)
    rows, labels = [], []
    for o in result["growth"]:
        for (key, status), big, grow in zip([(k, v) for k, v in result["status"].items() if k[0] == o],
                                           result["large"][o], result["growth"][o]):
            tag = " (lower bound)" if status == "lower bound" else ""
            rows += [big, grow]
            labels += [f"{o}, beta = {key[1]:g}: gain at the large taus{tag}", f"{o}, beta = {key[1]:g}: growth"]
    return estimates_table(rows, labels, caption=f"the claim: {result['answer']}", label="learner")


def settled_taus(kn, settle: dict, tau: float) -> dict:
    """{learner: the taus at which it counts as settled}, chapter 10's reading of its settling runs
    (:func:`load_settling`, run at decision time ``tau``): a learner whose greedy
    table settled at every beta counts as settled at every tau of ``kn`` up to ``tau`` (a shorter decision
    time gives more decisions per episode), at none otherwise (a learner without a settling run too)."""
    if not isinstance(settle, dict):
        fail("settle", "must be a dict of settling results (knowledge.load_settling)", type(settle).__name__)
    return {o: [float(t) for t in kn.taus if t <= tau] if o in settle and None not in settle[o]["settled"] else []
            for o in kn.observations}


def settled_at(differences, stderrs, checkpoints, level: float = LEVEL):
    """The first checkpoint from which every later greedy table is within its interval of the last one: each
    difference's 95% interval holds zero, simultaneous over the checkpoints compared (Bonferroni;
    ``differences``, ``stderrs``: each checkpoint's <R_tot> minus the last's, paired on the same flows; chapter
    6's reading of a learning run), or None if no earlier checkpoint is.  A difference smaller than the
    minimum detectable effect (critical + 0.84) stderr can pass unseen: the criterion is as sharp as the flows
    that judge it."""
    d = check_finite_array("differences", differences, ndim=1)
    s = check_finite_array("stderrs", stderrs, ndim=1)
    marks = check_finite_array("checkpoints", checkpoints, ndim=1)
    if s.shape != d.shape or marks.shape != d.shape:
        fail("stderrs", "must hold one value per checkpoint, as differences and checkpoints do",
             f"shapes {d.shape}, {s.shape}, {marks.shape}")
    if (s < 0).any():
        fail("stderrs", "must be >= 0", s.tolist())
    c = critical_value(level, max(1, d.size - 1))
    checkpoints = [check_int("checkpoints", c, 0) for c in np.asarray(checkpoints).tolist()]
    close = np.abs(d) <= c * s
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


def settle_learners(learners, tau: float = 1.0, fractions=SETTLING_FRACTIONS, n_flows: int = 5_000,
                    seed: int = 0) -> dict:
    """:func:`settling` for every learner of ``learners`` ({learner: {tau: Study}}, :func:`load_learners`) at
    decision time ``tau``, each at its own studies' budget (the episodes of its first study) with checkpoints at
    ``fractions`` of it (each in (0, 1], the last 1), at the betas of the studies.  Returns the dict of
    :func:`settling`, one entry per learner."""
    from lagpair.model.params import ControlParams

    if not isinstance(learners, dict) or not learners:
        fail("learners", "must be a non-empty dict {learner: {tau: Study}} (load_learners)", type(learners).__name__)
    tau = check_positive("tau", tau)
    if isinstance(fractions, (str, bytes)) or not hasattr(fractions, "__iter__"):
        fail("fractions", "must be a list of fractions of the budget in (0, 1], the last 1", fractions)
    fractions = [float(f) for f in fractions]
    if not fractions or not all(0.0 < f <= 1.0 for f in fractions) or fractions[-1] != 1.0:
        fail("fractions", "must be a list of fractions of the budget in (0, 1], the last 1", fractions)
    first = next(iter(next(iter(learners.values())).values()))
    out = {}
    for label, by_tau in learners.items():
        n = int(next(iter(by_tau.values())).episodes)
        marks = sorted({max(1, int(n * f)) for f in fractions})
        out.update(settling([label], ControlParams(tau=tau), first.betas, n, marks, n_flows=n_flows, seed=seed))
    return out


_SETTLING_ARRAYS = ("checkpoints", "R_tot", "stderr", "minus_last", "minus_last_stderr", "changed")


def save_settling(path, settle: dict, betas, tau: float, n_flows: int, seed: int, seconds: float | None = None,
                  command: str | None = None) -> None:
    """Write ``settle`` (:func:`settling`, :func:`settle_learners`) to ``path`` (.npz): every learner's arrays,
    the ``betas``, ``tau``, ``n_flows``, ``seed`` it was run with, its wall time ``seconds`` and the provenance
    (:func:`lagpair.study.protocol.provenance` of ``command``).  :func:`load_settling` reads it back."""
    import json

    from lagpair.study.protocol import provenance

    if not isinstance(settle, dict) or not settle:
        fail("settle", "must be a non-empty dict of settling results (settling)", type(settle).__name__)
    arrays = {}
    for label, r in settle.items():
        learner_of(label)
        for k in _SETTLING_ARRAYS:
            if k not in r:
                fail("settle", f"each learner's result must hold {_SETTLING_ARRAYS} and n_states", sorted(r))
            arrays[f"{label}/{k}"] = np.asarray(r[k])
    meta = {"learners": list(settle), "n_states": {o: int(r["n_states"]) for o, r in settle.items()},
            "betas": [check_beta("betas", b) for b in np.atleast_1d(betas).tolist()],
            "tau": check_positive("tau", tau), "n_flows": check_count("n_flows", n_flows, 2),
            "seed": check_int("seed", seed, 0), "seconds": None if seconds is None else float(seconds),
            "provenance": provenance(command)}
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)


def load_settling(path) -> tuple:
    """(settle, meta) written by :func:`save_settling`: ``settle`` as :func:`settling` returns it, its "settled"
    recomputed by :func:`settled_at` from the stored differences; ``meta`` the betas, tau, n_flows, seed,
    seconds and provenance it was run with."""
    import json

    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        settle = {}
        for o in meta["learners"]:
            r = {k: z[f"{o}/{k}"] for k in _SETTLING_ARRAYS}
            r["n_states"] = meta["n_states"][o]
            r["settled"] = [settled_at(r["minus_last"][:, b], r["minus_last_stderr"][:, b], r["checkpoints"])
                            for b in range(r["minus_last"].shape[1])]
            settle[o] = r
    return settle, meta


# ---------------------------------------------------------------------------
# the ladder of knowledge: the present flow, the coming interval partially, the coming interval fully
# ---------------------------------------------------------------------------

#: The learner of the coming interval on the ladder (``conventions.COMING_OBSERVATIONS``): the paper's 16 states
#: of the gradient at the end of the coming interval.
AHEAD = "ahead"
#: The rungs of chapter 10's ladder of knowledge, lowest first: (row, what it knows of the flow).  "richer" stands
#: for the present flow's richer observations (the rows of the replay of every learner, ``knowledge.npz``); the
#: others are rows of the ladder's replay (:func:`load_ladder`, ``ladder.npz``).
LADDER_RUNGS = (("paper", "the present flow: sigma_par, sigma_perp at the decision, 4 levels each"),
                ("richer", "the present flow, richer: finer levels, the vorticity, or a short memory"),
                (AHEAD, "the coming interval, partially: the 16 states of the gradient at its end"),
                ("forecast", "the coming interval, fully: its maps, one interval ahead"),
                (TWO_INTERVAL, "the next two intervals, fully: their maps, acting on the first"))


def load_ladder(folder) -> dict:
    """{learner: {tau: Study}} of the ladder's replay: the paper's 16 states of extension set "observations" and
    "ahead" of set "ladder" (the same protocol: 16 states, the same budget), as written by
    ``reproduce --extension`` into ``folder``."""
    from lagpair.study.reproduce import load_extension

    return {BASELINE: load_extension(folder, "observations")[BASELINE],
            AHEAD: load_extension(folder, "ladder")[AHEAD]}


def _settled_at(settled, row: str, tau: float) -> bool:
    return settled is None or any(np.isclose(tau, u) for u in settled.get(row, ()))


def ladder_gains(ladder: Knowledge, level: float = LEVEL) -> dict:
    """The rungs of the ladder's replay as Estimates (:meth:`Knowledge.estimate`: the flow noise and the runs),
    T lists of B each, every grid simultaneous over its T x B cells: "over_paper", "ahead" minus the paper's
    16 states; "over_heuristic", "ahead" minus the best heuristic; "paper", the 16 states minus the best
    heuristic; "forecast", the forecast reference minus the best heuristic; "forecast2" (when the replay holds
    it, :data:`TWO_INTERVAL`), the two-interval forecast minus the best heuristic."""
    _check_knowledge(ladder)
    for row in (BASELINE, AHEAD):
        ladder._r(row)
    m = ladder.taus.size * ladder.betas.size

    def grid(row, over):
        return [[ladder.estimate(row, over, t, b, m, level) for b in ladder.betas] for t in ladder.taus]

    out = {"over_paper": grid(AHEAD, BASELINE), "over_heuristic": grid(AHEAD, "heuristic"),
           "paper": grid(BASELINE, "heuristic"), "forecast": grid("forecast", "heuristic")}
    if TWO_INTERVAL in ladder.rows:
        out[TWO_INTERVAL] = grid(TWO_INTERVAL, "heuristic")
        out["two_over_one"] = grid(TWO_INTERVAL, "forecast")
    return out


def ladder_cells(ladder: Knowledge, settled=None, level: float = LEVEL) -> dict:
    """Where the coming interval's learner gains, cell by cell, in the reading of the intervals.

    ``settled``: {learner: the taus at which it has settled at every beta} (None: every one everywhere).
    For "over_paper" (``ahead`` minus the 16 states) and "over_heuristic" (minus the best heuristic), lists
    of (tau, beta): "gains" (interval above zero; where "ahead" has not settled a lower bound, which stands,
    but over the 16 states only where the 16-state learner has settled), "loses" (interval below zero, both
    learners settled), "not resolved" (interval holds zero, settled), "no conclusion" (the rest: a learner not
    settled gives a lower bound and no conclusion)."""
    g = ladder_gains(ladder, level)
    out = {}
    for key in ("over_paper", "over_heuristic"):
        cells = {"gains": [], "loses": [], "not resolved": [], "no conclusion": []}
        for t, row in zip(ladder.taus, g[key]):
            mine = _settled_at(settled, AHEAD, float(t))
            base = key == "over_heuristic" or _settled_at(settled, BASELINE, float(t))
            for b, e in zip(ladder.betas, row):
                if mine and base:
                    status = "gains" if e.sign > 0 else "loses" if e.sign < 0 else "not resolved"
                else:  # "ahead" not settled: a gain over a settled baseline stands as a lower bound
                    status = "gains" if base and e.sign > 0 else "no conclusion"
                cells[status].append((float(t), float(b)))
        out[key] = cells
    return out


def ladder_table(ladder: Knowledge, beta: float, lower_bounds=None, level: float = LEVEL):
    """Per tau (rows) at ``beta``: the gain over the best heuristic of each rung of the ladder's replay (the
    16 states, "ahead", the forecast reference) and "ahead"'s gain over the 16 states, each with its 95%
    interval (:func:`ladder_gains`), and the two-interval forecast's when the replay holds it; ``lower_bounds``: {learner: taus} where the learner has not settled, its
    cells marked "(lower bound)"."""
    from lagpair.analyses.tables import Table

    b = _check_knowledge(ladder)._b(beta)
    g = ladder_gains(ladder, level)
    lower = {} if lower_bounds is None else lower_bounds
    rows = []
    for i, t in enumerate(ladder.taus):
        cells = []
        keys = [("paper", (BASELINE,)), ("over_heuristic", (AHEAD,)), ("forecast", ())]
        keys += [(TWO_INTERVAL, ())] if TWO_INTERVAL in g else []
        for key, who in keys + [("over_paper", (AHEAD, BASELINE))]:
            mark = any(any(np.isclose(t, u) for u in lower.get(r, ())) for r in who)
            cells.append(g[key][i][b].cell() + (" (lower bound)" if mark else ""))
        rows.append([f"{t:g}", f"{t / ladder.lyapunov_time:.2f}"] + cells)
    two = ["two-interval forecast - best heuristic"] if TWO_INTERVAL in g else []
    return Table(["tau", "tau lambda", "16 states - best heuristic", "ahead - best heuristic",
                  "forecast - best heuristic"] + two + ["ahead - 16 states"], rows,
                 f"the ladder at beta = {float(beta):g}, paired over {ladder.n_flows:,} test flows; 95% intervals "
                 f"of the flow noise and the runs, simultaneous over each column's "
                 f"{ladder.taus.size * ladder.betas.size} (tau, beta) cells")


def pairs_words(pairs, empty: str = "no $(\\tau, \\beta)$") -> str:
    """(tau, beta) pairs in words (Markdown): "$(\\tau, \\beta)$ = (1, 0), (2, 0) and (2, 0.3)", or ``empty``."""
    pairs = [f"({t:g}, {b:g})" for t, b in pairs]
    if not pairs:
        return empty
    return "$(\\tau, \\beta)$ = " + (pairs[0] if len(pairs) == 1 else ", ".join(pairs[:-1]) + " and " + pairs[-1])


def ladder_finding(ladder: Knowledge, settled=None, level: float = LEVEL) -> str:
    """One sentence (Markdown) of what the ladder shows, following the intervals (:func:`ladder_cells`): where the
    partial knowledge of the coming interval gains over the 16 states, where it loses, and where its learner
    had not settled (a lower bound, no conclusion)."""
    cells = ladder_cells(ladder, settled, level)["over_paper"]
    parts = [f"knowing the 16 states of the gradient at the end of the coming interval gains over the 16 states "
             f"of the present beyond its interval at {pairs_words(cells['gains'])}"]
    if cells["loses"]:
        parts.append(f"loses at {pairs_words(cells['loses'])}")
    if cells["not resolved"]:
        parts.append(f"is not resolved at {pairs_words(cells['not resolved'])}")
    if cells["no conclusion"]:
        parts.append(f"gives a lower bound and no conclusion at {pairs_words(cells['no conclusion'])} (a learner "
                     "not settled)")
    return "; ".join(parts)


def ladder_reading(ladder: Knowledge, settled=None, level: float = LEVEL) -> str:
    """What "ahead"'s gain over the 16 states says, in words that follow the intervals (:func:`ladder_cells`):
    worth more or less than the present's wherever the two are resolved, mixed, or resolved nowhere."""
    cells = ladder_cells(ladder, settled, level)["over_paper"]
    if cells["gains"] and not cells["loses"]:
        return "is worth more to this learner than the present's wherever the two are resolved"
    if cells["loses"] and not cells["gains"]:
        return "is worth less to this learner than the present's wherever the two are resolved"
    if cells["gains"]:
        return "is worth more than the present's at some $(\\tau, \\beta)$ and less at others"
    return "is not resolved from the present's at any $(\\tau, \\beta)$"
