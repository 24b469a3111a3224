"""The study of the 81 reduced heuristics (paper Sec. 2.3, Figs. 5-7): rewards, Pareto front, R_tot(beta).

For a decision time tau, :func:`study` evaluates the 81 heuristic policies on
the same flows (common random numbers, :func:`lagpair.control.evaluation.evaluate`)
and returns a :class:`HeuristicStudy`: the means and standard errors of
R_lambda and R_E, the Pareto front of the objective vectors (R_lambda, R_E)
(the order of the Gymnasium vector reward [r_lambda, r_E]), the lines
<R_tot>(beta) = <R_lambda> + beta <R_E> (Eq. totreward) and the best heuristic
for each beta.  :func:`study_taus` does it for several taus (Fig. 7) on the
same flows: the flow realizations do not depend on tau.

The naive and passive baselines ARE two of the 81 heuristics (codes
(2, 2, 2, 2) and (0, 0, 0, 0)), so they are not simulated twice: their
figures are those rows.

:func:`heuristics_summary` is the JSON entry point of
``python -m lagpair heuristics --tau T --episodes N --seed S --json``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair.control.evaluation import MODELS, Evaluation, evaluate
from lagpair.model.params import ControlParams
from lagpair.control.pareto import hypervolume_2d, nondominated, supported
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, all_heuristics, heuristic_codes
from lagpair.model.rewards import total_reward
from lagpair._runtime.checks import MIN_FLOWS, check_choice, check_count, check_finite, check_int, check_seed

__all__ = ["FIG7_TAUS", "HeuristicStudy", "heuristic_study", "study_taus", "heuristics_summary"]

#: The decision times of the paper's Fig. 7.
FIG7_TAUS = (0.01, 0.1, 0.3, 0.5, 1.0)

_CODES = heuristic_codes()


@dataclass(frozen=True)
class HeuristicStudy:
    """The 81 heuristics evaluated on the same flows at one tau.

    ``codes`` (81, 4): the action (0 passive, 1 one toward, 2 both toward) of each
    level of sigma_par, in the order of :func:`lagpair.control.policies.heuristic_codes`;
    ``evaluation``: the per-flow rewards (an :class:`~lagpair.control.evaluation.Evaluation`
    of the 81 policies).  Points are objective vectors, rows (R_lambda, R_E), both
    maximized (the order of :class:`lagpair.study.result.Study` and of the Gymnasium
    vector reward); figures draw R_E on x and R_lambda on y.
    """

    codes: np.ndarray
    evaluation: Evaluation

    # -- what was run ------------------------------------------------------
    @property
    def params(self) -> ControlParams:
        return self.evaluation.params

    @property
    def tau(self) -> float:
        return self.params.tau

    @property
    def n_flows(self) -> int:
        return self.evaluation.n_flows

    @property
    def seed(self) -> int:
        return self.evaluation.seed

    @property
    def model(self) -> str:
        return self.evaluation.model

    # -- the points --------------------------------------------------------
    @property
    def naive_index(self) -> int:
        return NAIVE_ROW

    @property
    def passive_index(self) -> int:
        return PASSIVE_ROW

    @property
    def R_lambda(self) -> np.ndarray:
        """<R_lambda> of each heuristic, (81,)."""
        return self.evaluation.mean("R_lambda")[0]

    @property
    def R_lambda_stderr(self) -> np.ndarray:
        return self.evaluation.mean("R_lambda")[1]

    @property
    def R_E(self) -> np.ndarray:
        """<R_E> of each heuristic, (81,)."""
        return self.evaluation.mean("R_E")[0]

    @property
    def R_E_stderr(self) -> np.ndarray:
        return self.evaluation.mean("R_E")[1]

    @property
    def points(self) -> np.ndarray:
        """(81, 2) array of objective vectors (<R_lambda>, <R_E>), both to maximize."""
        return np.column_stack([self.R_lambda, self.R_E])

    @property
    def front(self) -> np.ndarray:
        """Indices of the Pareto-non-dominated heuristics (sorted), by the means."""
        return nondominated(self.points)

    @property
    def supported(self) -> np.ndarray:
        """Indices of the front points that are the best for some beta in (0, inf) (convex part of the front)."""
        return supported(self.points)

    def hypervolume(self, reference=None) -> float:
        """Area dominated by the 81 points above ``reference`` = (R_lambda, R_E) (default: the minima of the 81)."""
        pts = self.points
        ref = pts.min(axis=0) if reference is None else reference
        return hypervolume_2d(pts, ref)

    # -- scalarization -----------------------------------------------------
    def R_tot(self, beta: float):
        """(mean, stderr) of R_tot = R_lambda + beta R_E (Eq. totreward) for the 81 heuristics."""
        return self.evaluation.mean("R_tot", beta)

    def lines(self, betas) -> np.ndarray:
        """<R_tot>(beta) of the 81 heuristics on a grid of betas: array (81, len(betas)), straight lines in beta."""
        betas = np.asarray(betas, dtype=float)
        if betas.ndim != 1 or not np.all(np.isfinite(betas)):
            raise ValueError("betas must be a 1-d array of finite numbers")
        return total_reward(self.R_lambda[:, None], self.R_E[:, None], betas[None, :])

    def best(self, beta: float) -> int:
        """Index of the heuristic with the largest <R_tot> at ``beta`` (first one on exact ties)."""
        beta = check_finite("beta", beta)
        return int(np.argmax(total_reward(self.R_lambda, self.R_E, beta)))

    def best_codes(self, betas) -> np.ndarray:
        """Index of the best heuristic for each beta of ``betas``."""
        return np.argmax(self.lines(betas), axis=0)

    # -- export ------------------------------------------------------------
    def summary(self, i: int) -> dict:
        """JSON-ready figures of heuristic i: policy code, R_lambda, R_E with their stderrs."""
        i = check_int("i", i, 0, len(self.codes) - 1)
        return {"policy": [int(v) for v in self.codes[i]], **self.evaluation.summary(i)}

    def to_json(self) -> dict:
        """The JSON object of ``python -m lagpair heuristics --json`` (see :func:`heuristics_summary`)."""
        return {
            "tau": self.tau,
            "episodes": self.n_flows,
            "seed": self.seed,
            "model": self.model,
            "policies": [self.summary(i) for i in range(len(self.codes))],
            "pareto": [int(i) for i in self.front],
            "naive": self.summary(self.naive_index),
            "passive": self.summary(self.passive_index),
        }


def _params_for(tau, params):
    if params is None:
        return ControlParams(tau=tau)
    if not isinstance(params, ControlParams):
        raise ValueError(f"params must be a ControlParams, got {type(params).__name__}")
    return params.replace(tau=tau)


def heuristic_study(tau: float = 0.3, n_flows: int = 4096, seed: int = 0, model: str = "linear",
          params: ControlParams | None = None, progress: bool = False) -> HeuristicStudy:
    """Evaluate the 81 heuristics at decision time ``tau`` on ``n_flows`` common flows of ``seed``.

    ``params`` (a ControlParams) sets everything but tau (default: paper values).

    Parameters
    ----------
    tau : float, default 0.3
        The decision time, a whole multiple of ``params.flow.dt``.
    n_flows : int, default 4,096
        Flow realizations (stream "validation"), >= 2; every heuristic plays on the same ones.
    seed : int, default 0
        Seed of the realizations.
    model : {"linear", "pair"}
        The tangent model or the two-particle model (:func:`lagpair.control.evaluation.evaluate`).
    params : ControlParams, optional
        Everything but tau (default: the paper's values).
    progress : bool, default False
        Show a progress bar.

    Returns
    -------
    HeuristicStudy
        The 81 codes and their evaluation: ``points`` (81, 2) of (<R_lambda>, <R_E>) with standard errors,
        the Pareto ``front``, ``best(beta)``, ``hypervolume()`` (paper Figs. 5-7).

    Raises
    ------
    ValueError
        If tau, ``n_flows``, the seed, the model or ``params`` is invalid (the message names it).

    Examples
    --------
    >>> import lagpair as lp
    >>> study = lp.heuristic_study(tau=0.3, n_flows=256, seed=1)
    >>> study.points.shape
    (81, 2)
    >>> study.codes[study.best(0.0)].tolist()  # at beta = 0 the best heuristic always swims: naive
    [2, 2, 2, 2]
    """
    p = _params_for(tau, params)
    n_flows = check_count("n_flows", n_flows, MIN_FLOWS)
    seed = check_seed("seed", seed)
    check_choice("model", model, MODELS)
    ev = evaluate(all_heuristics(), p, n_flows, seed, model=model, progress=progress)
    return HeuristicStudy(_CODES.copy(), ev)


def study_taus(taus=FIG7_TAUS, n_flows: int = 2048, seed: int = 0, model: str = "linear",
               params: ControlParams | None = None) -> dict:
    """{tau: HeuristicStudy} for each tau of ``taus`` (Fig. 7), all on the same flows."""
    taus = [check_finite("taus", t) for t in np.atleast_1d(taus)]
    if not taus:
        raise ValueError("taus must hold at least one decision time")
    return {t: heuristic_study(t, n_flows, seed, model, params) for t in taus}


def heuristics_summary(tau: float, episodes: int, seed: int, model: str = "linear") -> dict:
    """JSON-ready study of the 81 heuristics at ``tau`` on ``episodes`` flows of ``seed``.

    Returns {"tau", "episodes", "seed", "model", "policies": 81 objects
    {"policy": [4 ints], "R_lambda", "R_E", "R_lambda_stderr", "R_E_stderr"},
    "pareto": indices into "policies" of the non-dominated ones,
    "naive": {...}, "passive": {...}} (same fields; codes (2,2,2,2) and (0,0,0,0)).
    ``episodes`` >= 2 (a standard error needs two flows).
    """
    episodes = check_count("episodes", episodes, MIN_FLOWS)
    seed = check_seed("seed", seed)
    check_choice("model", model, MODELS)
    tau = check_finite("tau", tau)
    return heuristic_study(tau, episodes, seed, model).to_json()
