"""How much the results hinge on the choices the paper leaves open (``lagpair.conventions``).

Chapter 3 (and chapter 2 for the initial separation):

* the state constant c (:func:`sensitivity_c`), the last interval when tau does
  not divide T_max (:func:`sensitivity_last`), the initial separation of the
  two-particle model (:func:`sensitivity_delta0`) and the two models on the same
  flows (:func:`compare_models`): each returns a :class:`Sensitivity`, means with
  standard errors and paired differences to a reference variant, flow by flow
  on common random numbers;
* the evidence for ``conventions.DELTA0``: how small the initial separation must
  be for a pair to follow the tangent (linear) prediction over T_max
  (:func:`linear_regime`, :func:`linear_regime_verdict`, :func:`linear_window`,
  :func:`linear_regime_table`);
* chapter 2's other open choices of the Lyapunov exponent: the integrator and
  time step (:func:`integrator_table`, ``conventions.INTEGRATOR``) and the
  transient of the finite-time exponent, which sets how far an episode's
  exponent lies above lambda and what discarding a transient buys
  (:func:`ftle_transient`);
* the policies these comparisons use (:func:`chapter3_policies`) and, at the
  paper's scale, how far relearning under each open choice moves the headlines
  of chapter 7 (:func:`open_choice_summary`).

Why the comparisons are paired: every variant is evaluated on the same flow
realizations.  Changing c, f, delta0 or the model keeps the number of time
steps, hence the random stream of each realization, unchanged, so
:func:`lagpair.control.evaluation.evaluate` with the same seed sees the same flows.
Changing ``last`` from "truncate" to "drop" shortens the episode and would
shift the stream of every realization after the first of each block; so
:func:`sensitivity_last` instead simulates the "truncate" episode once and
reads the "drop" episode off it as its first floor(T_max / tau) intervals
(the decisions of those intervals are identical in both conventions).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair import conventions as cv
from lagpair.analyses.diagnostics import trace_episodes
from lagpair.analyses.tables import Table
from lagpair.extensions import evaluate
from lagpair.model.flow import FlowParams
from lagpair.chaos.lyapunov import (DEFAULT_TIME, flow_realizations, flow_with_dt, ftle_statistics, pair_series,
                                    tangent_series, trajectory)
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import check_policies, heuristic
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import (check_choice, check_finite, check_finite_array, check_multiple, check_int,
                                     check_positive, check_seed, fail)

__all__ = [
    "Sensitivity",
    "sensitivity_c",
    "sensitivity_last",
    "sensitivity_delta0",
    "compare_models",
    "final_separation",
    "linear_regime",
    "linear_regime_verdict",
    "linear_window",
    "linear_regime_table",
    "integrator_table",
    "ftle_transient",
    "chapter3_policies",
    "open_choice_summary",
]


# ---------------------------------------------------------------------------
# sensitivity to the conventions, on common random numbers
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Sensitivity:
    """Results of P policies under K variants of one choice, on the same V flows.

    ``R_lambda``, ``R_E`` : per-flow arrays (K, P, V); ``variants`` : the K values
    of the choice (``name``); ``reference`` : index of the variant differences
    are taken against; ``labels`` : P policy labels; ``budget`` : a text saying
    which flows (count, seed, stream) produced the numbers.
    """

    name: str
    variants: tuple
    labels: tuple
    R_lambda: np.ndarray
    R_E: np.ndarray
    reference: int
    budget: str

    def mean(self, what: str = "R_lambda"):
        """(mean, stderr), each (K, P), of ``what`` in {"R_lambda", "R_E"}."""
        check_choice("what", what, ("R_lambda", "R_E"))
        return mean_stderr(getattr(self, what))

    def difference(self, what: str = "R_lambda"):
        """(mean, stderr), each (K, P), of the per-flow difference variant - reference."""
        check_choice("what", what, ("R_lambda", "R_E"))
        x = getattr(self, what)
        return mean_stderr(x - x[self.reference][None])

    def rows(self) -> list[dict]:
        """One dict per (variant, policy): means, stderrs, paired differences to the reference and z = diff / stderr."""
        ml, sl = self.mean("R_lambda")
        me, se = self.mean("R_E")
        dl, dsl = self.difference("R_lambda")
        de, dse = self.difference("R_E")
        out = []
        for k, v in enumerate(self.variants):
            for p, lab in enumerate(self.labels):
                z = dl[k, p] / dsl[k, p] if dsl[k, p] > 0 else 0.0
                out.append({self.name: v, "policy": lab, "R_lambda": ml[k, p], "R_lambda_stderr": sl[k, p],
                            "R_E": me[k, p], "R_E_stderr": se[k, p], "dR_lambda": dl[k, p],
                            "dR_lambda_stderr": dsl[k, p], "dR_E": de[k, p], "dR_E_stderr": dse[k, p], "z": z})
        return out

    def table(self, digits: int = 3):
        """:meth:`rows` as a :class:`~lagpair.analyses.tables.Table` (Markdown in the book): per variant and
        policy the means +- stderr and the paired differences variant - reference; the caption gives the
        budget.  digits : the decimals shown, an integer in [1, 8]."""
        digits = check_int("digits", digits, minimum=1, maximum=8)

        def pm(m, s):
            return f"{m:.{digits}f} ± {s:.{digits}f}"

        ref = self.variants[self.reference]
        header = [self.name, "policy", r"$\langle R_\lambda\rangle$", r"$\langle R_E\rangle$",
                  rf"$\Delta\langle R_\lambda\rangle$ vs {ref}", r"$\Delta\langle R_E\rangle$"]
        rows = [[str(r[self.name]), r["policy"], pm(r["R_lambda"], r["R_lambda_stderr"]),
                 pm(r["R_E"], r["R_E_stderr"]), pm(r["dR_lambda"], r["dR_lambda_stderr"]),
                 pm(r["dR_E"], r["dR_E_stderr"])] for r in self.rows()]
        return Table(header, rows, f"differences: variant - {ref}, paired on the same flows; {self.budget}")


def _labels(pol, labels):
    if labels is None:
        return tuple(f"policy {i}" for i in range(pol.shape[0]))
    labels = tuple(str(x) for x in labels)
    if len(labels) != pol.shape[0]:
        raise ValueError(f"labels must have one entry per policy ({pol.shape[0]}), got {len(labels)}")
    return labels


def _budget(n_flows, seed, stream, params, extra=""):
    return f"{n_flows} flows, seed {seed}, stream {stream!r}, tau = {params.tau}{extra}"


def sensitivity_c(policies, cs=(2.0, 2.8, 3.6), params: ControlParams | None = None, n_flows: int = 5000,
                  seed: int = 0, labels=None, stream: str = "validation") -> Sensitivity:
    """<R_lambda>, <R_E> for each state constant c (thresholds -c, 0, c), paired against ``params.c``.

    ``params.c`` (default C_STATE = 2.8) must be one of ``cs``.  Uses
    :func:`lagpair.control.evaluation.evaluate`; c does not change the flows.
    """
    params = check_params(params)
    pol = check_policies(policies)
    cs = tuple(check_positive("c", c) for c in np.atleast_1d(cs))
    if params.c not in cs:
        raise ValueError(f"cs must contain the reference c = params.c = {params.c}, got {cs}")
    evs = [evaluate(pol, params.replace(c=c), n_flows, seed, stream=stream) for c in cs]
    return Sensitivity("c", cs, _labels(pol, labels), np.stack([e.R_lambda for e in evs]),
                       np.stack([e.R_E for e in evs]), cs.index(params.c), _budget(n_flows, seed, stream, params))


def sensitivity_last(policies, tau: float = 0.3, params: ControlParams | None = None, n_flows: int = 5000,
                     seed: int = 0, labels=None, stream: str = "validation") -> Sensitivity:
    """"truncate" versus "drop" for the last decision interval (``conventions.LAST_INTERVAL``), paired.

    The "truncate" episode is traced once (it equals ``evaluate`` with
    last="truncate" flow by flow); the "drop" episode is its first
    floor(T_max / tau) intervals, with the same 1/T_max normalization of
    Eqs. (rlambda), (rE).  If tau divides T_max both variants coincide.
    """
    params = check_params(params)
    params = params.replace(tau=tau, last="truncate")
    tr = trace_episodes(policies, params, n_flows, seed, stream)
    n_full = params.replace(last="drop").n_decisions
    R_lambda = np.stack([tr.R_lambda(), tr.R_lambda(n_full)])
    R_E = np.stack([tr.R_E(), tr.R_E(n_full)])
    pol = check_policies(policies)
    return Sensitivity("last", ("truncate", "drop"), _labels(pol, labels), R_lambda, R_E, 0,
                       _budget(n_flows, seed, stream, params))


def final_separation(R_lambda, delta0: float, T_max: float) -> np.ndarray:
    """dX(T_max) = delta0 exp(-T_max R_lambda): Eq. (Rtot) summed, the sum of logs telescopes."""
    return delta0 * np.exp(-T_max * np.asarray(R_lambda))


def sensitivity_delta0(policies, delta0s=(1e-8, 1e-6, 1e-4, 1e-3), params: ControlParams | None = None,
                       n_flows: int = 5000, seed: int = 0, labels=None, stream: str = "validation") -> Sensitivity:
    """The two-particle model at several initial separations delta0, paired against the linear model.

    Variant 0 is the linear model (the limit delta0 -> 0), the others
    ``evaluate(model="pair")`` at each delta0; the flows are the same.
    """
    params = check_params(params)
    pol = check_policies(policies)
    delta0s = tuple(check_positive("delta0", d) for d in np.atleast_1d(delta0s))
    evs = [evaluate(pol, params, n_flows, seed, model="linear", stream=stream)]
    evs += [evaluate(pol, params.replace(delta0=d), n_flows, seed, model="pair", stream=stream) for d in delta0s]
    return Sensitivity("delta0", ("linear",) + delta0s, _labels(pol, labels), np.stack([e.R_lambda for e in evs]),
                       np.stack([e.R_E for e in evs]), 0, _budget(n_flows, seed, stream, params))


def compare_models(policies, params: ControlParams | None = None, n_flows: int = 5000, seed: int = 0,
                   labels=None, stream: str = "validation") -> Sensitivity:
    """The linear (tangent) and the two-particle model on the same flows; differences pair - linear."""
    params = check_params(params)
    pol = check_policies(policies)
    evs = [evaluate(pol, params, n_flows, seed, model=m, stream=stream) for m in ("linear", "pair")]
    return Sensitivity("model", ("linear", "pair"), _labels(pol, labels), np.stack([e.R_lambda for e in evs]),
                       np.stack([e.R_E for e in evs]), 0,
                       _budget(n_flows, seed, stream, params, f", delta0 = {params.delta0:g}"))


# ---------------------------------------------------------------------------
# the linear regime of the two-particle model: the evidence for conventions.DELTA0
# ---------------------------------------------------------------------------

def linear_regime(delta0s=tuple(10.0**-e for e in range(14, 2, -1)), samples: int = 1000,
                  seed: int = 0, T_max: float = cv.T_MAX, dt: float = cv.DT, integrator: str = cv.INTEGRATOR,
                  *, flow: FlowParams | None = None) -> dict:
    """How well a pair started at ``delta0`` follows the tangent (linear) prediction over T_max.

    On the same realizations (stream "lyapunov", ``T_max / dt`` steps), compares
    the pair's ln(delta(T_max)/delta0) with the tangent ln|R(T_max)| from the same
    start and direction, for each ``delta0``.  Returns per delta0 the per-sample
    deviations ``dev`` (D, samples) = ln(delta(T)/delta0) - ln|R(T)| and the
    largest separation reached ``max_sep`` (D, samples) in units of L; the
    tangent ln|R(T_max)| ``log_tangent`` (samples,).  Deviations grow like delta0
    (curvature of the flow) at large delta0 and like eps/delta0 (round-off in
    u(X_2) - u(X_1)) at small delta0.
    """
    fp = flow_with_dt(flow, dt)
    n_steps = check_multiple("T_max", T_max, fp.dt)
    samples = check_int("samples", samples, 1)
    traj = trajectory(fp, integrator, n_steps)
    d0 = np.array([check_positive("delta0s", d) for d in np.atleast_1d(delta0s)])
    dev = np.empty((d0.size, samples))
    max_sep = np.empty((d0.size, samples))
    log_tan = np.empty(samples)
    empty = np.empty(0)
    for i, (x0, y0, theta, amps) in enumerate(flow_realizations(samples, check_seed("seed", seed), n_steps, fp)):
        log_tan[i] = tangent_series(amps, traj, np.array([x0, y0, np.cos(theta), np.sin(theta)]), 0, empty)
        for j, d in enumerate(d0):
            state = np.array([x0, y0, d * np.cos(theta), d * np.sin(theta), d])
            # never renormalized before the end: n_renorm > n_steps; the final rescaling returns ln(delta(T)/delta0)
            g = pair_series(amps, traj._replace(delta0=float(d)), state, 0, empty)
            dev[j, i] = g - log_tan[i]
            max_sep[j, i] = state[4] / fp.L
    return {"delta0s": d0, "dev": dev, "max_sep": max_sep, "log_tangent": log_tan, "samples": samples,
            "seed": seed, "T_max": float(T_max), "dt": fp.dt, "integrator": integrator}


def linear_regime_verdict(result: dict, delta0: float = cv.DELTA0, tol: float = 0.01, quantile: float = 0.99) -> dict:
    """Does a pair started at ``delta0`` stay in the linear regime over T_max?

    Criterion: the ``quantile`` (0.99) of |ln(delta(T_max)/delta0) - ln|R(T_max)||
    is below ``tol`` (0.01): 99 % of the pairs end within 1 % of the tangent
    (linear) prediction, i.e. their finite-time exponent (-R_lambda) is off by
    less than 0.01 / T_max ~ 2e-3.  Also reports the rms and mean deviation
    (with its standard error), the fraction of pairs beyond ``tol``, and the
    largest separation reached (units of L; the flow scale is L / (2 pi)).
    """
    d0 = result["delta0s"]
    j = int(np.argmin(np.abs(np.log(d0) - np.log(delta0))))
    if not np.isclose(d0[j], delta0, rtol=1e-9):
        raise ValueError(f"delta0 must be one of the measured separations {d0.tolist()}, got {delta0!r}")
    dev = np.abs(result["dev"][j])
    mean, se = mean_stderr(result["dev"][j])
    q = float(np.quantile(dev, quantile))
    return {"delta0": float(d0[j]), "quantile": quantile, "dev_quantile": q, "fraction_beyond_tol": float(np.mean(dev > tol)),
            "rms_dev": float(np.sqrt(np.mean(dev**2))), "mean_dev": mean, "mean_dev_stderr": se,
            "max_sep": float(result["max_sep"][j].max()), "median_max_sep": float(np.median(result["max_sep"][j])),
            "tol": tol, "holds": bool(q < tol)}


def linear_window(result: dict, tol: float = 0.01, quantile: float = 0.99) -> np.ndarray:
    """The measured separations delta0 for which :func:`linear_regime_verdict` holds."""
    return np.array([d for d in result["delta0s"] if linear_regime_verdict(result, d, tol, quantile)["holds"]])


def linear_regime_table(verdicts: dict, samples: int, seed: int) -> Table:
    """The verdicts of :func:`linear_regime_verdict` side by side (chapter 2, the choice of ``conventions.DELTA0``).

    ``verdicts`` : {name: verdict} of one :func:`linear_regime` result, ``samples`` and ``seed`` its flows.  One
    row per verdict: delta0, the quantile of |ln(delta(T_max)/delta0) - ln|R(T_max)||, the rms deviation, the
    median largest separation (units of L) and the mean deviation with its standard error.
    """
    if not isinstance(verdicts, dict) or not verdicts:
        fail("verdicts", "must be a non-empty dict {name: linear_regime_verdict(...)}", verdicts)
    samples, seed = check_int("samples", samples, 1), check_seed("seed", seed)
    rows = [[name, f"{v['delta0']:g}", f"{v['dev_quantile']:.1e}", f"{v['rms_dev']:.1e}",
             f"{v['median_max_sep']:.1e} L", f"{v['mean_dev']:+.1e} ± {v['mean_dev_stderr']:.1e}"]
            for name, v in verdicts.items()]
    q = 100 * next(iter(verdicts.values()))["quantile"]
    tol = next(iter(verdicts.values()))["tol"]
    return Table(["", "$\\delta_0$", f"{q:g} % quantile of the deviation", "rms deviation",
                  "median largest separation", "mean deviation ± stderr"], rows,
                 caption="deviation of $\\ln\\delta(T_{max})$ from the tangent prediction, "
                 f"in absolute value (tolerance {tol}), over {samples} flows, seed {seed}")


def integrator_table(convergence: dict, reference: str = "rk4") -> Table:
    """lambda by integrator and time step, +- 1 stderr, from :func:`lagpair.chaos.lyapunov.convergence_study`.

    Chapter 2's check of ``conventions.INTEGRATOR``: one row per time step, one column per integrator; the
    caption gives the budget and, at the smallest time step, every other integrator minus ``reference``
    (an integrator of the study) with the two standard errors combined in quadrature.
    """
    keys = ("dts", "integrators", "lam", "stderr", "time", "samples", "seed")
    if not isinstance(convergence, dict) or any(k not in convergence for k in keys):
        fail("convergence", f"must be a result of lagpair.chaos.lyapunov.convergence_study (keys {keys})",
             type(convergence).__name__)
    names = list(convergence["integrators"])
    reference = check_choice("reference", reference, names)
    lam, se = np.asarray(convergence["lam"]), np.asarray(convergence["stderr"])
    dts = np.asarray(convergence["dts"])
    last = int(np.argmin(dts))
    r = names.index(reference)
    vs = "; ".join(f"{n} - {reference} = {lam[last, b] - lam[last, r]:+.3f} ± "
                   f"{np.hypot(se[last, b], se[last, r]):.3f}" for b, n in enumerate(names) if b != r)
    rows = [[f"{dt:g}", *(f"{lam[a, b]:.3f} ± {se[a, b]:.3f}" for b in range(len(names)))]
            for a, dt in enumerate(dts)]
    return Table(["$dt$", *names], rows,
                 caption=f"$\\lambda$ by integrator and time step ({convergence['samples']} trajectories x "
                 f"{convergence['time']:g} time units per point, seed {convergence['seed']}, ± 1 stderr); "
                 f"at $dt$ = {dts[last]:g}: {vs}")


def ftle_transient(gamma_T, horizons, lam: float, lam_stderr: float, T_max: float = cv.T_MAX,
                   time: float = DEFAULT_TIME, at=(1.0, 2.0, 3.0)) -> dict:
    """The transient of the finite-time Lyapunov exponent (chapter 2): <gamma_T> - lambda = c / T.

    ``gamma_T`` (samples, H) : the finite-time exponents of each episode at the ``horizons`` (H,), the last
    of them ``T_max``; ``lam``, ``lam_stderr`` : the long-time exponent and its standard error (independent
    flows).  At each horizon of ``at`` and at T_max, the offset c = T (<gamma_T> - lambda) with its standard
    error T sqrt(se(<gamma_T>)^2 + se(lambda)^2): a constant c means the finite-time mean approaches lambda as
    c / T.  Returns {"rows": [(T, <gamma_T>, c, its stderr)], "values": {"ftle_mean", "ftle_se", "ftle_std"
    (:func:`lagpair.chaos.lyapunov.ftle_statistics` at T_max), "c" (at T_max), "bias" = c / T_max (how far an
    episode's exponent lies above lambda on average), "bias_z" (bias over its stderr), "time", "c_long" =
    c / time (the shift of an estimate of lambda over ``time`` that keeps its transient), "c_long_z" (over
    lambda's stderr)}, "lines": the rows and the two shifts as printed text}.
    """
    horizons = check_finite_array("horizons", horizons, ndim=1)
    gamma_T = check_finite_array("gamma_T", gamma_T, ndim=2)
    if gamma_T.shape[1] != horizons.size or gamma_T.shape[0] < 2:
        fail("gamma_T", f"must be (samples >= 2, {horizons.size}): one column per horizon", gamma_T.shape)
    T_max, time = check_positive("T_max", T_max), check_positive("time", time)
    lam, lam_stderr = check_finite("lam", lam), check_positive("lam_stderr", lam_stderr)
    if not np.isclose(horizons[-1], T_max, rtol=1e-12, atol=0):
        fail("horizons", f"must end at T_max = {T_max:g}", horizons[-1])

    def column(T):
        k = np.flatnonzero(np.isclose(horizons, T, rtol=1e-12, atol=0))
        if k.size == 0:
            fail("at", f"must be horizons of gamma_T ({horizons.tolist()})", T)
        return gamma_T[:, int(k[0])]

    rows = []
    for T in (*(check_positive("at", t) for t in at), T_max):
        g = column(T)
        rows.append((float(T), float(g.mean()), float(T * (g.mean() - lam)),
                     float(T * np.hypot(mean_stderr(g)[1], lam_stderr))))
    s = ftle_statistics(gamma_T[:, -1])
    offset = T_max * (s["mean"] - lam)
    bias_se = np.hypot(s["mean_stderr"], lam_stderr)
    values = {"ftle_mean": float(s["mean"]), "ftle_se": float(s["mean_stderr"]), "c": float(offset),
              "bias": float(offset / T_max), "bias_z": float(offset / T_max / bias_se), "ftle_std": float(s["std"]),
              "time": float(time), "c_long": float(offset / time), "c_long_z": float(offset / time / lam_stderr)}
    lines = [f"T = {T:3.1f}: <gamma_T> = {m:.4f}, c = T (<gamma_T> - lambda) = {c:.3f} +- {c_se:.3f}"
             for T, m, c, c_se in rows]
    lines.append(f"mean over an episode - lambda = c / T_max = {values['bias']:+.4f}")
    lines.append(f"c / {time:g} = {values['c_long']:.1e}: the shift of the estimate of lambda without its "
                 "discarded transient")
    return {"rows": rows, "values": values, "lines": lines}


#: The six policies of chapter 3 (and of the appendix on the open choices): naive, passive and four heuristics,
#: each a code of one action per level of sigma_par, contraction first.
CHAPTER3_CODES = ((2, 2, 2, 2), (0, 0, 0, 0), (2, 2, 0, 0), (0, 0, 2, 2), (2, 1, 1, 0), (1, 2, 2, 0))


def chapter3_policies(codes=CHAPTER3_CODES) -> tuple:
    """(labels, tables (P, 16, 2)) of heuristic policies given by their codes (:func:`lagpair.control.policies.heuristic`).

    The code (2, 2, 2, 2) is labelled "naive", (0, 0, 0, 0) "passive", every other its code; the default is
    the six policies of chapter 3 (:data:`CHAPTER3_CODES`).
    """
    try:
        codes = [tuple(int(x) for x in np.asarray(c).reshape(-1)) for c in codes]
    except (TypeError, ValueError):
        fail("codes", "must be a sequence of heuristic codes, 4 integers in {0, 1, 2} each", codes)
    if not codes or any(len(c) != 4 or not set(c) <= {0, 1, 2} for c in codes):
        fail("codes", "must be a non-empty sequence of heuristic codes, 4 integers in {0, 1, 2} each", codes)
    names = {(2, 2, 2, 2): "naive", (0, 0, 0, 0): "passive"}
    return [names.get(c, str(c)) for c in codes], np.stack([heuristic(c) for c in codes])


def open_choice_summary(baseline, variants: dict, replications=(), betas=(0.0, 0.3, 0.6),
                        beta: float = 0.3) -> dict:
    """The numbers of the appendix on the open choices at the paper's scale: relearning tau = 0.3 under each.

    ``baseline`` : the study learned with the paper's choices; ``variants`` : {name: study} learned again
    under another value of one open choice; ``replications`` : studies of the whole protocol with other seeds
    (at least one).  Returns a flat {name: value}:

    * "rep_sd", "rep_n": the protocol's spread (sample sd) of the gain over the best heuristic at ``beta``
      over the baseline and its replications (:func:`lagpair.analyses.headlines.protocol_spread`), and their count;
    * "gain", "gain_lo", "gain_hi": the baseline's gain at ``beta`` with its interval
      (:func:`lagpair.analyses.estimates.gain_estimate`);
    * per beta of ``betas`` (written ``{beta:g}``): "band_lo_", "band_hi_" the range of the gain's shift over
      the choices (0 included) and "{variant}_" each variant's shift (:func:`lagpair.analyses.estimates.choice_band`);
    * per variant: "{variant}_gain_over_naive_shift" (in percent), "_gain_shift", "_gain_shift_stderr",
      "_dominated_shift" (:func:`lagpair.analyses.headlines.open_choice_shifts`);
    * "big" (Markdown) the choice whose shift of the gain is largest, "big_shift" that shift, and "reversed"
      (Markdown) a sentence on the verdicts of chapter 7 that a choice reverses by itself.

    Variant names enter the keys without dots.
    """
    from lagpair.analyses import estimates, headlines
    from lagpair.study.config import OPEN_CHOICE_NAMES

    if not isinstance(variants, dict) or not variants:
        fail("variants", "must be a non-empty dict {name: Study}", variants)
    runs = [baseline, *replications]
    spread = headlines.protocol_spread(runs, beta)
    gain = estimates.gain_estimate(baseline, beta)
    out = {"rep_sd": spread["gain"]["sd"], "rep_n": len(runs), "gain": gain.value, "gain_lo": gain.low,
           "gain_hi": gain.high}
    for b in betas:
        band = estimates.choice_band(baseline, variants, b)
        out[f"band_lo_{b:g}"], out[f"band_hi_{b:g}"] = band["band"]
        for name, shift in band["shifts"].items():
            out[f"{name.replace('.', '')}_{b:g}"] = shift
    shifts = headlines.open_choice_shifts(baseline, variants, beta)
    for name, r in shifts.items():
        key = name.replace(".", "")
        out[f"{key}_gain_over_naive_shift"] = 100 * r["gain_over_naive_shift"]
        for k in ("gain_shift", "gain_shift_stderr", "dominated_shift"):
            out[f"{key}_{k}"] = r[k]
    big = max(shifts, key=lambda n: abs(shifts[n]["gain_shift"]))
    out["big"], out["big_shift"] = OPEN_CHOICE_NAMES.get(big, big), shifts[big]["gain_shift"]
    changed = headlines.reversed_verdicts(baseline, variants)
    text = "; ".join(f'"{v}" turns "{q}" from {a} to {b}' for v, q, a, b in changed)
    out["reversed"] = (f"A choice reverses a verdict: {text}." if changed
                       else "None of the choices reverses a verdict of chapter 7 by itself.")
    return out
