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
  (:func:`linear_regime`, :func:`linear_regime_verdict`, :func:`linear_window`).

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
from lagpair.chaos.lyapunov import flow_realizations, flow_with_dt, pair_series, tangent_series, trajectory
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import check_policies
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import check_choice, check_multiple, check_int, check_positive, check_seed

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
