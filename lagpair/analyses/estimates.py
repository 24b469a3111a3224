r"""Answers as estimates: an effect with an interval that holds its whole uncertainty, and the words for it.

An :class:`Estimate` is a point value with a standard error that combines, in quadrature, the two sources of
uncertainty of a protocol's answer:

* the **flow noise**: the paired standard error of the difference on the test flows (common random numbers,
  from the co-moments the study files hold, :class:`lagpair.control.stats.CrossMoments`);
* the **protocol's spread**: how much the answer moves when the learning runs come out otherwise -- the
  run-to-run and selection spread of the best-of-K protocol, measured by a bootstrap over the learning runs
  (:func:`best_run_draws`: resample the K runs with replacement, choose the best of the resample on the
  selection flows, read it on the test flows), or, with independent replications of the whole protocol, the
  spread over their seeds (:func:`replication_estimate`, a t interval on n - 1 degrees of freedom).

.. math:: \mathrm{se}^2 = \mathrm{se}_\mathrm{flows}^2 + \mathrm{sd}_\mathrm{protocol}^2, \qquad
          [\hat\theta - c\,\mathrm{se},\ \hat\theta + c\,\mathrm{se}],

with c the normal quantile z_{1 - a/2} of the level 1 - a, or for a **family** of m answers read together (the
12 betas of a tau, the taus of a grid) the Bonferroni quantile z_{1 - a/(2m)}, so that all m intervals hold
together with probability at least 1 - a; for a mean over n replications c = t_{1 - a/2, n - 1}.

The shift of the answer under each choice the paper leaves open (c, Q0, the last interval, ...) is *not* in
the interval: it is a property of the conventions, not noise, and is reported beside it as a band
(:func:`choice_band`, :attr:`Estimate.band`).

The power of the test "is the effect non-zero?" is the **minimum detectable effect at 80% power**,

.. math:: \mathrm{mde}_{80} = (c + z_{0.8})\,\mathrm{se}, \qquad z_{0.8} = 0.8416,

(t_{0.8, n - 1} in place of z_{0.8} for a t interval): a true effect of that size gives an interval that
excludes zero four times in five (:attr:`Estimate.mde80`).

:meth:`Estimate.words` says what the interval says, as a sentence for every value, its two ends printed to
two significant digits of their distance (:func:`number_pair`): "learning gains 0.0900 to 0.1000 over the
best heuristic"; "learning gains between -0.0010 and 0.0060 over the best heuristic: no gain this protocol
can resolve".

The bootstrap over the runs is Efron's nonparametric bootstrap of a best-of-K choice; it is known to
understate the spread of a maximum when the runs differ far more than the selection flows can tell them
apart (in synthetic protocols of 100 runs whose spread is ten times the selection noise, 95% intervals cover
about 85% of the time).  Chapter 7 therefore checks it against the replications of the whole protocol.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from lagpair._runtime.checks import (check_count, check_finite, check_finite_array, check_in_range, check_int,
                                     check_nonnegative, check_positive, check_seed, check_text, fail)
from lagpair.analyses.verdicts import check_studies, check_study, check_study_dict

__all__ = ["LEVEL", "POWER", "DRAWS", "Estimate", "estimate", "critical_value", "replication_estimate",
           "bootstrap_indices", "best_run_draws", "gain_draws", "gain_estimate", "gain_family", "tau_gain_draws",
           "tau_gains", "lyapunov_range", "choice_band", "replications", "bootstrap_spread",
           "estimates_table", "number_pair", "bootstrap_table", "bootstrap_glue",
           "choice_band_text", "choice_band_glue"]

#: The coverage of every interval of the book (simultaneous for a family).
LEVEL = 0.95
#: The power at which the book states what a test can detect (:attr:`Estimate.mde80`).
POWER = 0.8
#: Bootstrap draws over the learning runs: the Monte Carlo error of a bootstrap standard deviation is about
#: 1/sqrt(2 DRAWS) of it, 1.6%.
DRAWS = 2000


def critical_value(level: float = LEVEL, family: int = 1, dof: int | None = None) -> float:
    """The multiplier c of an interval value -+ c se of coverage ``level`` that holds for ``family``
    estimates at once (Bonferroni): z_{1 - a/(2m)} with a = 1 - level, m = ``family``, or the t quantile on
    ``dof`` degrees of freedom."""
    level = check_in_range("level", level, 0.5, 1.0, high_open=True)
    family = check_count("family", family, 1)
    p = 1.0 - (1.0 - level) / (2.0 * family)
    if dof is None:
        return float(stats.norm.ppf(p))
    return float(stats.t.ppf(p, check_count("dof", dof, 1)))


def _power_quantile(dof: int | None) -> float:
    return float(stats.norm.ppf(POWER) if dof is None else stats.t.ppf(POWER, dof))


def number_pair(low: float, high: float) -> tuple:
    """``low`` and ``high`` printed to two significant digits of their distance (at least two of the larger),
    in positional notation between 1e-4 and 1e6 and in scientific notation beyond, so that the two differ
    whenever they do: (text of low, text of high)."""
    low, high = check_finite("low", low), check_finite("high", high)
    size = max(abs(low), abs(high))
    if size == 0.0:
        return "0", "0"
    width = abs(high - low)
    scale = width if width > 1e-12 * size else size
    positional = 1e-4 <= size < 1e6
    if positional:
        digits = min(15, max(0, 1 - math.floor(math.log10(scale))))
    else:
        digits = min(16, max(2, 2 + math.floor(math.log10(size)) - math.floor(math.log10(scale)))) - 1
    while True:
        texts = [f"{x:.{digits}f}" if positional else f"{x:.{digits}e}" for x in (low, high)]
        if texts[0] != texts[1] or low == high or digits >= 16:
            break
        digits += 1
    return tuple("0" if float(t) == 0.0 else t for t in texts)


@dataclass(frozen=True)
class Estimate:
    """An effect with an interval that holds its whole uncertainty (module docstring).

    value: the point estimate (the committed protocol's answer on the test flows); stderr: its whole
    standard error, sqrt(flow_stderr^2 + protocol_sd^2); critical: the multiplier c of the interval
    value -+ c stderr (:func:`critical_value`); level: its coverage, simultaneous over ``family`` estimates;
    dof: the t interval's degrees of freedom (None: normal); band: (lowest, highest) shift of ``value`` under
    the open choices, beside the interval and not in it (None: not measured); held: what the interval holds,
    in words.  The words: ``subject`` ``gain`` ... ``over`` for a positive effect ("learning gains ... over
    the best heuristic"), ``subject`` ``loss`` ... ``against`` for a negative one, ``noun`` for what no
    interval across zero can resolve.
    """

    value: float
    stderr: float
    critical: float
    level: float = LEVEL
    family: int = 1
    dof: int | None = None
    flow_stderr: float = 0.0
    protocol_sd: float = 0.0
    band: tuple | None = None
    held: str = "the flow noise"
    subject: str = "learning"
    gain: str = "gains"
    loss: str = "loses"
    over: str = "over the best heuristic"
    against: str = "to the best heuristic"
    noun: str = "gain"

    def __post_init__(self):
        object.__setattr__(self, "value", check_finite("value", self.value))
        object.__setattr__(self, "stderr", check_nonnegative("stderr", self.stderr))
        object.__setattr__(self, "critical", check_nonnegative("critical", self.critical))
        object.__setattr__(self, "flow_stderr", check_nonnegative("flow_stderr", self.flow_stderr))
        object.__setattr__(self, "protocol_sd", check_nonnegative("protocol_sd", self.protocol_sd))
        for name in ("held", "subject", "gain", "loss", "over", "against", "noun"):
            object.__setattr__(self, name, check_text(name, getattr(self, name)))
        if self.band is not None:
            band = check_finite_array("band", self.band, ndim=1)
            if band.shape != (2,) or band[0] > band[1]:
                fail("band", "must be (lowest, highest) shift", self.band)
            object.__setattr__(self, "band", (float(band[0]), float(band[1])))
        if not (math.isfinite(self.low) and math.isfinite(self.high) and math.isfinite(self.mde80)):
            fail("stderr", "must keep the interval within float64", self.stderr)

    @property
    def low(self) -> float:
        """The interval's lower end, value - critical stderr."""
        return self.value - self.critical * self.stderr

    @property
    def high(self) -> float:
        """The interval's upper end, value + critical stderr."""
        return self.value + self.critical * self.stderr

    @property
    def mde80(self) -> float:
        """The minimum detectable effect at 80% power: (critical + z_{0.8}) stderr (t_{0.8, dof} for a t
        interval)."""
        return (self.critical + _power_quantile(self.dof)) * self.stderr

    @property
    def sign(self) -> int:
        """+1 when the whole interval is above zero, -1 when below, 0 when it holds zero."""
        return 1 if self.low > 0.0 else (-1 if self.high < 0.0 else 0)

    def words(self) -> str:
        """What the interval says, as a sentence without a full stop (module docstring)."""
        if self.sign > 0:
            a, b = number_pair(self.low, self.high)
            return f"{self.subject} {self.gain} {a} to {b} {self.over}"
        if self.sign < 0:
            a, b = number_pair(-self.high, -self.low)
            return f"{self.subject} {self.loss} {a} to {b} {self.against}"
        if self.low == self.high:
            return f"{self.subject} neither {self.gain} nor {self.loss} anything {self.over}"
        a, b = number_pair(self.low, self.high)
        return (f"{self.subject} {self.gain} between {a} and {b} {self.over}: no {self.noun} this protocol "
                f"can resolve")

    def cell(self) -> str:
        """The value and its interval for a table: "+0.095 (+0.090 to +0.100)"."""
        a, b = number_pair(self.low, self.high)
        v = number_pair(self.value, self.value + (self.high - self.low))[0]
        sign = lambda t: t if t.startswith("-") or t == "0" else "+" + t  # noqa: E731
        return f"{sign(v)} ({sign(a)} to {sign(b)})"

    def to_dict(self) -> dict:
        """Every field and the derived ends, mde80 and words, JSON-ready."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["band"] = None if self.band is None else list(self.band)
        return {**out, "low": self.low, "high": self.high, "mde80": self.mde80, "sign": self.sign,
                "words": self.words()}


def estimate(value, flow_stderr, protocol_sd=0.0, level: float = LEVEL, family: int = 1, band=None,
             held: str | None = None, **words) -> Estimate:
    """An :class:`Estimate` from its parts: stderr = sqrt(``flow_stderr``^2 + ``protocol_sd``^2), the normal
    interval of ``level`` simultaneous over ``family`` (Bonferroni)."""
    flow_stderr = check_nonnegative("flow_stderr", flow_stderr)
    protocol_sd = check_nonnegative("protocol_sd", protocol_sd)
    if held is None:
        held = ("the flow noise and the run-to-run and selection spread of the protocol" if protocol_sd > 0
                else "the flow noise")
    return Estimate(value, float(np.hypot(flow_stderr, protocol_sd)), critical_value(level, family), level,
                    family, None, flow_stderr, protocol_sd, band, held, **words)


def replication_estimate(values, level: float = LEVEL, family: int = 1, band=None, **words) -> Estimate:
    """The mean of ``values`` measured once per independent replication of the whole protocol (at least 2),
    with the t interval on n - 1 degrees of freedom: stderr = s / sqrt(n), critical t_{1 - a/(2m), n - 1}.
    The replications differ in every random number (learning, selection and test flows), so the interval holds
    the flow noise and the protocol's spread together."""
    vals = check_finite_array("values", values, ndim=1)
    if vals.size < 2:
        fail("values", "must be at least 2 finite numbers (one per replication)", values)
    sd = float(vals.std(ddof=1))
    n = int(vals.size)
    return Estimate(float(vals.mean()), sd / math.sqrt(n), critical_value(level, family, n - 1), level, family,
                    n - 1, 0.0, sd / math.sqrt(n), band,
                    f"the spread over {n} replications of the whole protocol", **words)


# ---------------------------------------------------------------------------
# the bootstrap over the learning runs
# ---------------------------------------------------------------------------

def bootstrap_indices(K: int, draws: int = DRAWS, seed: int = 0) -> np.ndarray:
    """``draws`` resamples of K runs with replacement, (draws, K), from an explicitly seeded
    ``numpy.random.Generator`` (PCG64): the same indices as ``scipy.stats.bootstrap`` draws from that
    generator for a sample of K."""
    K, draws = check_count("K", K, 1), check_count("draws", draws, 2)
    rng = np.random.Generator(np.random.PCG64(check_seed("seed", seed)))
    return rng.integers(0, K, (draws, K))


def best_run_draws(selection, test, draws: int = DRAWS, seed: int = 0) -> np.ndarray:
    """The best-of-K protocol re-run on resampled runs: for each of ``draws`` resamples of the K runs (with
    replacement), the run of the resample with the highest ``selection`` value, read on ``test``.

    ``selection``, ``test`` (K, ...): each run's figure on the selection and on the test flows (trailing axes,
    e.g. betas, are chosen independently).  Returns (draws, ...).  The standard deviation of the draws is the
    run-to-run and selection spread of the protocol's answer (Efron's bootstrap over the runs, the runs being
    independent given the flows)."""
    sel = check_finite_array("selection", selection)
    tst = check_finite_array("test", test)
    if sel.ndim < 1 or sel.shape != tst.shape or sel.shape[0] < 2:
        fail("test", "must have the shape of selection, (K, ...) with K >= 2 runs", f"shapes {sel.shape}, "
                                                                                   f"{tst.shape}")
    idx = bootstrap_indices(sel.shape[0], draws, seed)
    s = sel[idx]  # (draws, K, ...)
    win = np.argmax(s, axis=1)[:, None]
    return np.take_along_axis(tst[idx], win, axis=1)[:, 0]


def _gain_parts(study, flows: str):
    """(K, B) each run's <R_tot> minus the best heuristic of its beta (chosen on the selection flows) on
    ``flows``."""
    v = study.flows(flows)
    h = np.array([study.best_heuristic(b) for b in range(study.betas.size)])
    hr = np.array([v.heuristic_R_tot(beta)[0][h[b]] for b, beta in enumerate(study.betas)])
    return v.R_tot - hr[None, :]


def gain_draws(study, draws: int = DRAWS, seed: int = 0) -> np.ndarray:
    """Bootstrap draws (draws, B) of the gain over the best heuristic at every beta (:func:`best_run_draws`
    on each run's <R_tot> on the selection flows, read as the gain on the test flows)."""
    study = check_study(study)
    return best_run_draws(study.selection.R_tot, _gain_parts(study, "test"), draws, seed)


def _beta_index(study, beta) -> int:
    from lagpair.analyses.headlines import study_beta_index as index
    return index(study, beta)


def gain_estimate(study, beta: float, draws: int = DRAWS, seed: int = 0, level: float = LEVEL,
                  family: int = 1, band=None) -> Estimate:
    """The gain over the best heuristic at ``beta`` (best learned minus best heuristic <R_tot>, both chosen on
    the selection flows, read on the test flows) as an :class:`Estimate`: the paired flow stderr and the
    bootstrap spread over the learning runs (:func:`gain_draws`)."""
    study = check_study(study)
    b = _beta_index(study, beta)
    d = study.best_minus(b, study.best_heuristic(b))
    sd = float(gain_draws(study, draws, seed)[:, b].std(ddof=1))
    return estimate(d["R_tot"], d["R_tot_stderr"], sd, level, family, band)


def gain_family(study, draws: int = DRAWS, seed: int = 0, level: float = LEVEL) -> list:
    """The gain over the best heuristic at every beta of ``study``, :class:`Estimate` s simultaneous over the
    betas (Bonferroni, family = B)."""
    study = check_study(study)
    sd = gain_draws(study, draws, seed).std(axis=0, ddof=1)
    B = study.betas.size
    out = []
    for b in range(B):
        d = study.best_minus(b, study.best_heuristic(b))
        out.append(estimate(d["R_tot"], d["R_tot_stderr"], float(sd[b]), level, B))
    return out


def _chosen_beta(gain_selection) -> np.ndarray:
    """The beta index of the largest gain on the selection flows, along the last axis."""
    return np.argmax(gain_selection, axis=-1)


def tau_gain_draws(study, draws: int = DRAWS, seed: int = 0) -> tuple:
    """The gain over the best heuristic of one tau with its beta chosen on the selection flows: the beta whose
    best run gains most over its best heuristic on the selection flows, read on the test flows.

    Returns (chosen beta index of the committed protocol, draws (draws,) of the same answer with the runs
    resampled: each draw re-selects the best run of every beta and then the beta)."""
    study = check_study(study)
    sel, tst = _gain_parts(study, "selection"), _gain_parts(study, "test")
    best = study.best_run
    B = study.betas.size
    b0 = int(_chosen_beta(sel[best, np.arange(B)]))
    idx = bootstrap_indices(sel.shape[0], draws, seed)
    s, t = sel[idx], tst[idx]  # (draws, K, B)
    win = np.argmax(s, axis=1)[:, None, :]
    s_best = np.take_along_axis(s, win, axis=1)[:, 0]  # (draws, B)
    t_best = np.take_along_axis(t, win, axis=1)[:, 0]
    chosen = _chosen_beta(s_best)
    return b0, t_best[np.arange(t_best.shape[0]), chosen]


def _grid(grid) -> list:
    if not isinstance(grid, dict) or not grid:
        fail("grid", "must be a non-empty dict {tau: Study}", type(grid).__name__)
    for t, st in grid.items():
        check_study(st, f"grid[{t!r}]")
    return sorted(float(t) for t in grid)


def tau_gains(grid, lyapunov_exponent: float | None = None, draws: int = DRAWS, seed: int = 0,
              level: float = LEVEL) -> dict:
    """The gain over the best heuristic at every tau of ``grid`` ({tau: Study}), its beta chosen on the
    selection flows (:func:`tau_gain_draws`), as :class:`Estimate` s simultaneous over the taus (Bonferroni,
    family = T), with tau in units of the Lyapunov time: tau lambda.

    ``lyapunov_exponent``: lambda (default: -<R_lambda> of passive on the test flows, averaged over the taus:
    the exponent of the uncontrolled pair, Eq. (totalRlambda)).  Returns {"taus", "tau_lambda", "lambda",
    "betas" (the chosen beta of each tau), "estimates"}."""
    from lagpair.control.policies import PASSIVE_ROW

    taus = _grid(grid)
    if lyapunov_exponent is None:
        lam = float(np.mean([-grid[t].test.heuristic_mean[PASSIVE_ROW, 0] for t in taus]))
    else:
        lam = check_in_range("lyapunov_exponent", lyapunov_exponent, 0.0, 1e6, low_open=True)
    T = len(taus)
    betas, ests = [], []
    for t in taus:
        st = grid[t]
        b, d = tau_gain_draws(st, draws, seed)
        diff = st.best_minus(b, st.best_heuristic(b))
        betas.append(float(st.betas[b]))
        ests.append(estimate(diff["R_tot"], diff["R_tot_stderr"], float(d.std(ddof=1)), level, T))
    return {"taus": taus, "tau_lambda": [t * lam for t in taus], "lambda": lam, "betas": betas,
            "estimates": ests}


def lyapunov_range(gains: dict) -> dict:
    """The abstract's interval tested as stated: "a range of decision times, in between the Lyapunov time and
    the continuous updating limit, where Reinforcement Learning finds strategies that significantly improve
    over heuristics", from :func:`tau_gains` (intervals simultaneous over the taus).

    Returns {"gains" (tau lambda of every tau whose interval is above zero), "unresolved" (holding zero),
    "losses" (below zero), "inside" (the gaining taus with 0 < tau lambda <= 1), "beyond" (those with tau lambda
    > 1), "holds" (some tau within the abstract's interval gains), "words"}."""
    if not isinstance(gains, dict) or any(k not in gains for k in ("taus", "tau_lambda", "estimates")):
        fail("gains", "must be a result of tau_gains", type(gains).__name__)
    tl = [float(x) for x in gains["tau_lambda"]]
    sign = [e.sign for e in gains["estimates"]]
    up = [x for x, s in zip(tl, sign) if s > 0]
    inside = [x for x in up if x <= 1.0]
    beyond = [x for x in up if x > 1.0]
    flat = [x for x, s in zip(tl, sign) if s == 0]
    down = [x for x, s in zip(tl, sign) if s < 0]

    def span(xs):
        return f"{xs[0]:.2g}" if len(xs) == 1 else f"{min(xs):.2g} to {max(xs):.2g}"

    if not up:
        words = (f"at no decision time of the grid (tau lambda {span(tl)}) does learning gain over the best "
                 f"heuristic beyond its interval")
    else:
        words = f"learning gains over the best heuristic at tau lambda = {span(up)}"
        if inside and beyond:
            words += ", inside the abstract's interval and beyond the Lyapunov time"
        elif inside:
            words += ", inside the abstract's interval (below the Lyapunov time)"
        else:
            words += ", only beyond the Lyapunov time"
        if flat:
            words += f"; the gain is not resolved at tau lambda = {span(flat)}"
        if down:
            words += f"; learning loses at tau lambda = {span(down)}"
    return {"gains": up, "unresolved": flat, "losses": down, "inside": inside, "beyond": beyond,
            "holds": bool(inside), "words": words}


def choice_band(baseline, variants: dict, beta: float) -> dict:
    """The shift of the gain over the best heuristic at ``beta`` when tau is learned again under another value
    of each choice the paper leaves open: {"shifts" {variant: shift}, "band" (lowest, highest shift, 0
    included: the baseline is one of the choices), "gain" (the baseline's gain there), "tau", "beta"}."""
    base = check_study(baseline, "baseline")
    b = _beta_index(base, beta)
    g0 = base.best_minus(b, base.best_heuristic(b))["R_tot"]
    shifts = {}
    for name, st in check_study_dict(variants, "variants", "variant").items():
        bi = _beta_index(st, beta)
        shifts[name] = st.best_minus(bi, st.best_heuristic(bi))["R_tot"] - g0
    vals = [0.0] + list(shifts.values())
    return {"shifts": shifts, "band": (float(min(vals)), float(max(vals))), "gain": float(g0),
            "tau": float(base.tau), "beta": float(base.betas[b])}


def _check_band(band) -> dict:
    if not isinstance(band, dict) or any(k not in band for k in ("shifts", "band", "gain", "tau", "beta")):
        fail("band", "must be a result of choice_band", type(band).__name__)
    return band


def choice_band_text(band) -> str:
    """Per open choice of ``band`` (:func:`choice_band`), how far learning under it moves the gain over the
    best heuristic, as chapter 9 prints it."""
    band = _check_band(band)
    return "\n".join(f"learned with {name}: the gain at tau = {band['tau']:g}, beta = {band['beta']:g} moves by "
                     f"{shift:+.4f}" for name, shift in band["shifts"].items())


def choice_band_glue(band) -> dict:
    """The band of :func:`choice_band` as the values chapter 9 glues: its ends ("band_lo", "band_hi"), the
    baseline's gain ("band_gain") and the widest shift in percent of that gain ("band_ratio")."""
    band = _check_band(band)
    lo, hi = band["band"]
    if band["gain"] == 0.0:
        fail("band", "must be of a beta where the baseline gains (a band relative to a zero gain)", band["gain"])
    return {"band_lo": lo, "band_hi": hi, "band_gain": band["gain"],
            "band_ratio": 100 * max(abs(lo), abs(hi)) / abs(band["gain"])}


# ---------------------------------------------------------------------------
# the replications and the bootstrap, side by side
# ---------------------------------------------------------------------------

def _sd_interval(sd: float, n: int, level: float) -> tuple:
    """The chi-square interval of a standard deviation from n normal values: s sqrt((n - 1) / chi2)."""
    a = 1.0 - level
    lo = sd * math.sqrt((n - 1) / stats.chi2.ppf(1 - a / 2, n - 1))
    hi = sd * math.sqrt((n - 1) / stats.chi2.ppf(a / 2, n - 1))
    return float(lo), float(hi)


def replications(studies, beta: float, level: float = LEVEL) -> dict:
    """The headlines over independent replications of the whole protocol (studies with distinct seeds, at
    least 2; however many there are): per headline ("gain_over_naive" relative, "gain" over the best
    heuristic at ``beta``, "dominated" of 81) the values, their mean as an :class:`Estimate` with the t
    interval on n - 1 degrees of freedom (:func:`replication_estimate`), the standard deviation over the seeds
    and its chi-square interval ("sd", "sd_interval")."""
    from lagpair.analyses import headlines as hl

    studies = check_studies(studies, minimum=2)
    if len({s.seed for s in studies}) != len(studies):
        fail("studies", "must have distinct seeds (independent replications)", [s.seed for s in studies])
    level = check_in_range("level", level, 0.5, 1.0, high_open=True)
    rows = [hl.headlines(s, beta) for s in studies]
    words = {"gain_over_naive": {"over": "over naive at beta = 0 (relative)", "against": "to naive"},
             "gain": {}, "dominated": {"subject": "the learned policies", "gain": "dominate",
                                       "loss": "lose to", "over": "of the 81 heuristics",
                                       "against": "heuristics", "noun": "count"}}
    out = {"seeds": [s.seed for s in studies], "beta": float(beta), "n": len(studies)}
    for key in ("gain_over_naive", "gain", "dominated"):
        vals = np.array([r[key] for r in rows], dtype=float)
        sd = float(vals.std(ddof=1))
        out[key] = {"values": vals.tolist(), "estimate": replication_estimate(vals, level, **words[key]),
                    "sd": sd, "sd_interval": _sd_interval(sd, vals.size, level)}
    return out


def bootstrap_spread(study, beta: float, draws: int = DRAWS, seed: int = 0, groups: int = 10,
                     level: float = LEVEL) -> dict:
    """What the bootstrap over the learning runs predicts for the spread of the gain over the best heuristic
    at ``beta`` between replications of the whole protocol, with its own uncertainty.

    A replication draws new runs, new selection flows and new test flows: its gain spreads by
    sqrt(sd_boot^2 + se_flow^2), the bootstrap spread of the runs and the paired flow stderr (the
    :attr:`Estimate.stderr` of :func:`gain_estimate`).  Its uncertainty: a delete-a-group jackknife over
    ``groups`` groups of runs (the bootstrap repeated without each group), se^2 = (G - 1)/G sum (x_g - x)^2,
    and the normal interval of ``level`` (cut at zero: a spread is not negative).  Returns {"predicted", "stderr", "interval", "bootstrap_sd",
    "flow_stderr"}."""
    from lagpair.control.stats import jackknife_stderr

    study = check_study(study)
    b = _beta_index(study, beta)
    groups = check_int("groups", groups, 2, study.seeds)
    level = check_in_range("level", level, 0.5, 1.0, high_open=True)
    sel, tst = study.selection.R_tot[:, b], _gain_parts(study, "test")[:, b]
    flow = study.best_minus(b, study.best_heuristic(b))["R_tot_stderr"]

    def predicted(keep):
        return float(np.hypot(best_run_draws(sel[keep], tst[keep], draws, seed).std(ddof=1), flow))

    K = sel.size
    full = predicted(np.arange(K))
    edges = np.linspace(0, K, groups + 1).astype(int)
    jack = [predicted(np.r_[0:edges[g], edges[g + 1]:K]) for g in range(groups)]
    se = float(jackknife_stderr(np.array(jack)))
    c = critical_value(level)
    return {"predicted": full, "stderr": se, "interval": (max(0.0, full - c * se), full + c * se),
            "bootstrap_sd": float(np.sqrt(max(full ** 2 - flow ** 2, 0.0))), "flow_stderr": float(flow)}


def estimates_table(rows, labels, caption: str | None = None, label: str = "answer"):
    """:class:`Estimate` s as a :class:`~lagpair.analyses.tables.Table`: per estimate its label, the value
    with its interval, the flow stderr and the protocol's spread, the minimum detectable effect at 80% power,
    and the words."""
    from lagpair.analyses.tables import Table

    rows, labels = list(rows), [str(x) for x in labels]
    if len(rows) != len(labels):
        fail("labels", f"must name each of the {len(rows)} estimates", len(labels))
    for i, e in enumerate(rows):
        if not isinstance(e, Estimate):
            fail(f"rows[{i}]", "must be an Estimate", type(e).__name__)
    if caption is not None:
        check_text("caption", caption)
    body = [[lab, e.cell(), number_pair(e.flow_stderr, e.flow_stderr)[0],
             number_pair(e.protocol_sd, e.protocol_sd)[0], number_pair(e.mde80, e.mde80)[0], e.words()]
            for lab, e in zip(labels, rows)]
    level = f"{100 * rows[0].level:g}%" if rows else "95%"
    fam = f", simultaneous over {rows[0].family}" if rows and rows[0].family > 1 else ""
    return Table([label, f"estimate ({level} interval{fam})", "flow stderr", "protocol sd", "mde80",
                  "what the interval says"], body, caption)


def _check_replications(result, name: str = "replications") -> dict:
    """``result`` a result of :func:`replications`."""
    if not isinstance(result, dict) or any(k not in result for k in ("n", "beta", "gain")):
        fail(name, "must be a result of replications", type(result).__name__)
    return result


def bootstrap_table(spreads: dict, replications: dict, tau: float):
    """The bootstrap's predicted spread of the gain over the best heuristic beside the replications' (chapter
    7), as a :class:`~lagpair.analyses.tables.Table`: per tau of ``spreads`` ({tau: result of
    :func:`bootstrap_spread`}) the bootstrap sd over the runs, the flow stderr and the predicted spread with
    its 95% interval; last, at ``tau`` (the decision time of the replications, a result of
    :func:`replications` at the same beta), the standard deviation over the replications with its chi-square
    interval."""
    from lagpair.analyses.tables import Table

    tau = check_positive("tau", tau)
    reps = _check_replications(replications)
    if not isinstance(spreads, dict) or not spreads:
        fail("spreads", "must be a non-empty dict {tau: result of bootstrap_spread}", type(spreads).__name__)
    for t, b in spreads.items():
        if not isinstance(b, dict) or any(k not in b for k in ("predicted", "interval", "bootstrap_sd",
                                                               "flow_stderr")):
            fail("spreads", "must map each tau to a result of bootstrap_spread", t)
    rows = [[f"{t:g}", f"{b['bootstrap_sd']:.4f}", f"{b['flow_stderr']:.4f}",
             f"{b['predicted']:.4f} ({b['interval'][0]:.4f} to {b['interval'][1]:.4f})"]
            for t, b in spreads.items()]
    seeds = reps["gain"]
    lo, hi = seeds["sd_interval"]
    rows.append([f"{tau:g}, {reps['n']} seeds", "-", "-", f"{seeds['sd']:.4f} ({lo:.4f} to {hi:.4f})"])
    return Table(["tau", "bootstrap sd (runs)", "flow stderr", "predicted spread (95%)"], rows,
                 f"gain over the best heuristic at beta = {reps['beta']:g}, test flows; last row: the standard "
                 f"deviation over the replications, chi-square interval")


def bootstrap_glue(spread: dict, replications: dict) -> dict:
    """The bootstrap's prediction at one tau (``spread`` of :func:`bootstrap_spread`) against the replications'
    spread of the gain over the best heuristic (``replications``, a result of :func:`replications` at the same
    tau and beta), as the values chapter 7 glues: the predicted spread and its interval ("boot_pred",
    "boot_lo", "boot_hi"), the seeds' standard deviation and its chi-square interval ("seed_sd",
    "seed_sd_lo", "seed_sd_hi"), and whether the two intervals overlap ("boot_agree", a sentence)."""
    from lagpair.analyses.tables import Prose

    if not isinstance(spread, dict) or any(k not in spread for k in ("predicted", "interval")):
        fail("spread", "must be a result of bootstrap_spread", type(spread).__name__)
    seeds = _check_replications(replications)["gain"]
    (lo, hi), (s_lo, s_hi) = spread["interval"], seeds["sd_interval"]
    agree = lo <= s_hi and s_lo <= hi
    return {"boot_pred": spread["predicted"], "boot_lo": lo, "boot_hi": hi, "seed_sd": seeds["sd"],
            "seed_sd_lo": s_lo, "seed_sd_hi": s_hi,
            "boot_agree": Prose("the two intervals overlap: the bootstrap agrees with the replications" if agree
                                else "the two intervals do not overlap: the bootstrap misses part of the "
                                "protocol's spread")}
