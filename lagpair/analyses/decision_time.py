"""Where in tau learning pays: the MORL protocol over a grid of decision times (the abstract's claim).

The abstract: "there is a range of decision times, in between the Lyapunov time and the continuous updating
limit, where Reinforcement Learning finds strategies that significantly improve over heuristics".  Given a
study per tau (:func:`lagpair.study.protocol.run_study`, files of ``lagpair reproduce``), this module measures,
on each study's **test** flows:

* :func:`improvement`: the paired <R_tot> difference best learned - best heuristic (the best of each chosen
  on the selection flows) at every (tau, beta), with its standard error;
* :func:`learning_pays`: the verdict of the book's one rule (:func:`lagpair.analyses.headlines.pays_threshold`) at
  every (tau, beta), the range of taus where learning pays, its lower edge, and the Lyapunov time 1/lambda of
  the uncontrolled flow (lambda = -<R_lambda> of passive);
* :func:`hypervolumes`: the hypervolume of the heuristic front and of the front of the heuristics together
  with the best learned policies, and their difference, with the book's one error convention for a
  hypervolume, the spread over independent batches of the flows;
* :func:`bend`: the concavity of a front, the mean height of its points above the chord joining its ends,
  in units of the chord's height (0 for a straight front, positive for one bulging toward better values:
  the paper's "concave", Sec. 4.2, Fig. 7).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from lagpair.control.pareto import nondominated
from lagpair.control.policies import PASSIVE_ROW
from lagpair._runtime.checks import (check_beta, check_count, check_finite, check_finite_array, check_int,
                                     check_positive, fail)
from lagpair.analyses.verdicts import NOT_RESOLVED, Z, check_verdicts, check_study, check_study_dict, check_z, verdict

__all__ = ["REFERENCE", "load_grid", "improvement", "learning_pays", "tau_answer", "range_verdict", "same_best_table", "pays_table", "gains_across_taus", "front_of", "front_points", "bend", "bends",
           "hypervolumes"]

#: Reference point (R_lambda, R_E) of the hypervolumes: below passive's R_lambda and naive's R_E (-2 lambda_norm).
REFERENCE = np.array([-1.6, -3.0])


def load_grid(folder, taus) -> dict:
    """{tau: Study} of the files ``morl_tau<tau>.npz`` in ``folder`` (:func:`lagpair.study.reproduce.study_path`)."""
    from lagpair.study.result import Study
    from lagpair.study.reproduce import study_path

    if not isinstance(folder, (str, Path)):
        fail("folder", "must be a path (a string or a pathlib.Path)", type(folder).__name__)
    if isinstance(taus, (str, bytes)) or not hasattr(taus, "__iter__"):
        fail("taus", "must be a list of decision times", taus)
    taus = [check_positive("taus", t) for t in taus]
    grid = {}
    for tau in taus:
        path = study_path(folder, tau)
        if not Path(path).is_file():
            fail("folder", f"must hold {Path(path).name} (run `python -m lagpair reproduce`)", str(folder))
        grid[float(tau)] = Study.load(path)
    return grid


def _taus(grid):
    if not isinstance(grid, dict) or not grid:
        fail("grid", "must be a non-empty dict {tau: Study}", type(grid).__name__)
    check_study_dict(grid, "grid", "tau")
    for tau in grid:
        check_positive("grid", tau)  # a key is a decision time: a number, not a string
    return sorted(grid)


#: What :func:`range_verdict` reads of a result of :func:`learning_pays`, and what :func:`pays_table` reads.
_RANGE_KEYS = ("threshold", "taus", "answers")
_TABLE_KEYS = _RANGE_KEYS + ("z", "max_gain", "max_stderr", "best_beta", "losses", "lyapunov_time")


def _check_pays(pays, name: str = "pays", keys=_RANGE_KEYS) -> dict:
    if not isinstance(pays, dict) or any(k not in pays for k in keys):
        fail(name, "must be a result of learning_pays", type(pays).__name__)
    return pays


def _heuristics_for(params):
    """The 81 heuristics as tables of ``params``' observation model (``extensions.observations.lift``)."""
    from lagpair.extensions.observations import lift
    from lagpair.study.validation import HEURISTICS

    return lift(HEURISTICS, params.observation)


def improvement(grid) -> dict:
    """Best learned - best heuristic <R_tot> on the test flows at every (tau, beta) of ``grid`` ({tau: Study},
    the same betas): {"taus" (T,), "betas" (B,), "diff" (T, B), "stderr" (T, B), "z" (T, B)}."""
    taus = _taus(grid)
    betas = grid[taus[0]].betas
    if any(not np.array_equal(grid[t].betas, betas) for t in taus):
        fail("grid", "must hold studies of the same betas", [grid[t].betas.tolist() for t in taus])
    diff = np.empty((len(taus), betas.size))
    se = np.empty_like(diff)
    for i, tau in enumerate(taus):
        st = grid[tau]
        for b in range(betas.size):
            d = st.best_minus(b, st.best_heuristic(b))
            diff[i, b], se[i, b] = d["R_tot"], d["R_tot_stderr"]
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(se > 0, diff / np.where(se > 0, se, 1.0), 0.0)
    return {"taus": np.array(taus), "betas": betas, "diff": diff, "stderr": se, "z": z}


def tau_answer(row) -> str:
    """The rule's answer for one tau from its Verdicts over the betas: "pays" when some beta pays, "does not
    pay" when every beta does not, else "not resolved at this scale"."""
    got = {v.answer for v in check_verdicts(row, "row")}
    return "pays" if "pays" in got else ("does not pay" if got == {"does not pay"} else NOT_RESOLVED)


def learning_pays(grid, threshold: float = 0.0, z: float = Z) -> dict:
    """Where learning pays over the grid {tau: Study}, on the test flows, by the book's one rule.

    The rule (:func:`lagpair.analyses.headlines.pays_threshold`, which measures ``threshold`` from the open choices and
    the replications): learning pays at (tau, beta) when the gain over the best heuristic exceeds
    ``threshold`` by ``z`` paired stderr, a :class:`~lagpair.analyses.verdicts.Verdict` against it.  Per tau: "pays"
    when it does at some beta, "does not pay" when the gain is below the threshold beyond ``z`` stderr at every
    beta, else "not resolved at this scale".  Returns {"threshold", "z", "taus", "betas", "verdicts" (T lists
    of B Verdicts), "answers" (T,), "pays" (the taus that pay), "range" (smallest and largest of them, or
    None), "lower_edge" (the largest tau below the range that does not pay, None when the grid's smallest tau
    pays: no edge within the grid), "best_beta", "max_gain", "max_stderr" (the largest gain of each tau and
    where), "losses" (betas where learning loses to the best heuristic beyond ``z`` stderr), "lambda" (-<R_lambda>
    of passive), "lyapunov_time" 1/lambda}.
    """
    threshold, z = check_finite("threshold", threshold), check_z(z)
    imp = improvement(grid)
    taus, betas = imp["taus"], imp["betas"]
    verdicts = [[verdict(f"gain over the best heuristic at tau = {t:g}, beta = {b:g}", d, s, threshold, z,
                         labels=("pays", "does not pay"), scale=f"{grid[t].test.n:,} test flows", n=grid[t].test.n)
                 for b, d, s in zip(betas, drow, srow)]
                for t, drow, srow in zip(taus, imp["diff"], imp["stderr"])]
    answers = [tau_answer(row) for row in verdicts]
    pays = [float(t) for t, a in zip(taus, answers) if a == "pays"]
    edge = None
    if pays:
        below = [float(t) for t, a in zip(taus, answers) if t < min(pays) and a == "does not pay"]
        edge = max(below) if below else None
    best = imp["diff"].argmax(axis=1)
    rows = np.arange(taus.size)
    lam = np.array([-grid[t].test.heuristic_mean[PASSIVE_ROW, 0] for t in taus])
    return {"threshold": float(threshold), "z": z, "taus": taus.tolist(), "betas": betas.tolist(),
            "verdicts": verdicts, "answers": answers, "pays": pays,
            "range": (min(pays), max(pays)) if pays else None, "lower_edge": edge,
            "best_beta": betas[best].tolist(), "max_gain": imp["diff"][rows, best].tolist(),
            "max_stderr": imp["stderr"][rows, best].tolist(),
            "losses": [[float(b) for b, zz in zip(betas, row) if zz < -z] for row in imp["z"]],
            "lambda": float(lam.mean()), "lyapunov_time": float(1 / lam.mean())}


def range_verdict(pays: dict, edge: dict | None = None) -> dict:
    """The abstract's claim, computed: "there is a range of decision times, in between the Lyapunov time and
    the continuous updating limit, where Reinforcement Learning finds strategies that significantly improve
    over heuristics".  From :func:`learning_pays` of the grid (``pays``) and, optionally, of a grid of
    smaller taus (``edge``, judged by the same rule and threshold): the range of taus that pay, its upper
    edge (the smallest tau above the range that does not pay) and its lower edge (the largest tau below it
    that does not pay, looked for in ``edge`` too).  "answer": "holds" when both edges are observed; otherwise
    which edge is missing ("no lower edge down to tau = ..."); "does not hold" when no tau pays."""
    pays = _check_pays(pays)
    if edge is not None:
        _check_pays(edge, "edge")
    if edge is not None and edge["threshold"] != pays["threshold"]:
        fail("edge", "must be judged against the same threshold as the grid", edge["threshold"])
    taus = list(pays["taus"]) + ([] if edge is None else [t for t in edge["taus"] if t < min(pays["taus"])])
    answers = dict(zip(pays["taus"], pays["answers"]))
    if edge is not None:
        answers.update({t: a for t, a in zip(edge["taus"], edge["answers"]) if t < min(pays["taus"])})
    paying = sorted(t for t in taus if answers[t] == "pays")
    if not paying:
        return {"answer": "does not hold", "range": None, "upper_edge": None, "lower_edge": None,
                "answers": answers}
    above = sorted(t for t in taus if t > paying[-1] and answers[t] == "does not pay")
    below = sorted(t for t in taus if t < paying[0] and answers[t] == "does not pay")
    upper, lower = (above[0] if above else None), (below[-1] if below else None)
    if upper is not None and lower is not None:
        answer = "holds"
    elif upper is not None:
        answer = f"holds above; no lower edge down to tau = {min(taus):g}"
    elif lower is not None:
        answer = f"holds below; no upper edge up to tau = {max(taus):g}"
    else:
        answer = f"learning pays over the whole grid, tau = {min(taus):g} to {max(taus):g}: no edge observed"
    return {"answer": answer, "range": (paying[0], paying[-1]), "upper_edge": upper, "lower_edge": lower,
            "answers": answers}


def same_best_table(a, b, beta: float) -> bool:
    """Whether studies ``a`` and ``b`` (e.g. one tau at 20 and at 100 runs) chose the very same best table at
    ``beta`` (each on its own selection flows)."""
    a, b, beta = check_study(a, "a"), check_study(b, "b"), check_beta("beta", beta)
    ia, ib = (np.flatnonzero(np.isclose(st.betas, beta)) for st in (a, b))
    if not ia.size or not ib.size:
        fail("beta", "must be a beta of both studies", beta)
    return bool(np.array_equal(a.best_policies[ia[0]], b.best_policies[ib[0]]))


def pays_table(pays: dict, lyapunov_time: float | None = None):
    """:func:`learning_pays` as a :class:`~lagpair.analyses.tables.Table`: per tau, tau lambda, the largest gain
    over the best heuristic with its paired stderr and beta, the answer of the rule, and the betas where
    learning loses beyond z stderr."""
    from lagpair.analyses.tables import Table

    pays = _check_pays(pays, keys=_TABLE_KEYS)
    T = pays["lyapunov_time"] if lyapunov_time is None else check_positive("lyapunov_time", lyapunov_time)
    rows = [[f"{t:g}", f"{t / T:.2f}", f"{g:+.4f} ± {se:.4f}", f"{b:g}", a, ", ".join(f"{x:g}" for x in lost) or "-"]
            for t, g, se, b, a, lost in zip(pays["taus"], pays["max_gain"], pays["max_stderr"], pays["best_beta"],
                                            pays["answers"], pays["losses"])]
    return Table(["tau", "tau lambda", "largest gain over the best heuristic", "at beta", "learning pays",
                  "loses at beta"], rows, f"test flows, paired stderr; the rule's threshold {pays['threshold']:.4f},"
                                         f" z = {pays['z']:g}")


def gains_across_taus(grid, beta_index: int, n_flows: int | None = None) -> dict:
    """The gain best learned - best heuristic at beta index ``beta_index`` at every tau of ``grid``, and the
    differences of those gains between taus, **paired across tau**.

    Every tau of a reproduction is validated on the same test flows (flows 0..V-1 of (seed, "test"), one flow
    pass for all taus: :func:`lagpair.control.evaluation.evaluate_taus`), so the gain at one tau and at another are
    measured on common flows and their difference has the standard error of the per-flow difference of
    gains, smaller than the two stderrs combined.  The per-flow gains are not stored in the files, so the
    chosen policies (the best learned and the best heuristic of each tau) are played again on the first
    ``n_flows`` test flows (default: all of them).  Returns {"taus" (T,), "gain", "stderr" (T,): the gain on
    those flows; "diff", "diff_stderr" (T, T): gain at row tau minus gain at column tau, paired}.
    """
    from lagpair.extensions import evaluate_taus

    taus = _taus(grid)
    first = grid[taus[0]]
    b = check_int("beta_index", beta_index, 0, first.betas.size - 1)
    n = first.test.n if n_flows is None else check_count("n_flows", n_flows, 2)
    beta = float(first.betas[b])
    pols = [np.vstack([grid[t].best_policies[b], _heuristics_for(grid[t].params)[grid[t].best_heuristic(b)]])
            for t in taus]
    evs = evaluate_taus(pols, [grid[t].params for t in taus], n_flows=n, seed=first.seed, stream="test")
    g = np.stack([ev.R_tot(beta)[0] - ev.R_tot(beta)[1] for ev in evs])  # (T, n) per-flow gains
    gain, se = g.mean(axis=1), g.std(axis=1, ddof=1) / np.sqrt(n)
    d = g[:, None, :] - g[None, :, :]
    return {"taus": np.array(taus), "beta": beta, "n": n, "gain": gain, "stderr": se, "diff": d.mean(axis=2),
            "diff_stderr": d.std(axis=2, ddof=1) / np.sqrt(n),
            "unpaired_stderr": np.hypot(se[:, None], se[None, :])}


def front_of(points) -> np.ndarray:
    """The non-dominated rows of ``points`` (N, 2) = (R_lambda, R_E), sorted by R_E."""
    pts = check_finite_array("points", points, ndim=2)
    if pts.shape[0] < 1 or pts.shape[1] != 2:
        fail("points", "must be an array (N, 2) of points (R_lambda, R_E), N >= 1", f"shape {pts.shape}")
    front = pts[nondominated(pts)]
    return front[np.argsort(front[:, 1])]


def front_points(study, learned: bool = True) -> np.ndarray:
    """The Pareto front (R_lambda, R_E), sorted by R_E, of the 81 heuristics and, if ``learned``, the best
    learned policy of each beta, on the test flows of ``study``."""
    pts = check_study(study).test.heuristic_mean
    if learned:
        pts = np.vstack([pts, study.test.mean[study.best_run, np.arange(study.betas.size)]])
    return front_of(pts)


def bends(grid, heuristics=None) -> dict:
    """The bend of the heuristic front at every tau of ``heuristics`` (a
    :class:`~lagpair.study.reproduce.HeuristicMoments`, test flows) or else of ``grid``, and of the front with the
    best learned policies at every tau of ``grid``: {"heuristic_taus", "heuristic", "taus", "learned"}."""
    taus = _taus(grid)
    if heuristics is not None:
        h_taus = [float(t) for t in heuristics.taus]
        h = [bend(front_of(heuristics.moments(t).mean)) for t in h_taus]
    else:
        h_taus, h = taus, [bend(front_points(grid[t], learned=False)) for t in taus]
    return {"heuristic_taus": np.array(h_taus), "heuristic": np.array(h), "taus": np.array(taus),
            "learned": np.array([bend(front_points(grid[t])) for t in taus])}


def bend(front) -> float:
    """Concavity of a front (rows (R_lambda, R_E), at least 2): the mean height of its points above the chord
    joining its two ends, in units of the chord's R_lambda extent (0: straight; > 0 bulging toward better)."""
    f = check_finite_array("front", front, ndim=2)
    if f.shape[1] != 2 or f.shape[0] < 2:
        fail("front", "must be an array of at least 2 points (R_lambda, R_E)", np.shape(front))
    f = f[np.argsort(f[:, 1])]
    (y0, x0), (y1, x1) = f[0], f[-1]
    if x1 == x0 or y1 == y0:
        return 0.0
    chord = y0 + (f[:, 1] - x0) * (y1 - y0) / (x1 - x0)
    return float(np.mean(f[1:-1, 0] - chord[1:-1]) / abs(y1 - y0)) if f.shape[0] > 2 else 0.0


def hypervolumes(grid, reference=REFERENCE, n_batches: int = 8) -> dict:
    """Hypervolume (both objectives maximized, above ``reference``) of the heuristic front and of the
    heuristics with the best learned policies, at every tau, on the test flows, with the book's one error
    convention for a hypervolume (:func:`lagpair.control.pareto.hypervolume_stderr`): the spread over
    ``n_batches`` independent batches of the flows.  The files keep moments, not per-flow values, so the 81
    heuristics and the best learned policies of every tau are played again on all the test flows (one flow pass
    for every tau, :func:`lagpair.control.evaluation.evaluate_taus`: the same flows, so the means are the studies'); the
    gain's batches are paired (each batch's gain).  Returns {"taus", "heuristics", "with_learned", "gain", and
    the same with "_stderr"} as arrays (T,), and "n_flows"."""
    from lagpair.extensions import evaluate_taus
    from lagpair.control.pareto import hypervolume_stderr
    from lagpair.study.validation import HEURISTICS

    taus = _taus(grid)
    first = grid[taus[0]]
    n_batches = check_count("n_batches", n_batches, 2)
    reference = check_finite_array("reference", reference, ndim=1)
    if reference.shape != (2,):
        fail("reference", "must be one point (R_lambda, R_E)", f"shape {reference.shape}")
    pols = [np.vstack([_heuristics_for(grid[t].params), grid[t].best_policies]) for t in taus]
    evs = evaluate_taus(pols, [grid[t].params for t in taus], n_flows=first.test.n, seed=first.seed, stream="test")
    out = {k: np.empty(len(taus)) for k in ("heuristics", "with_learned", "gain", "heuristics_stderr",
                                            "with_learned_stderr", "gain_stderr")}
    H = len(HEURISTICS)
    for i, ev in enumerate(evs):
        hv_h, se_h, b_h = hypervolume_stderr(ev.R_lambda[:H], ev.R_E[:H], reference, n_batches)
        hv_a, se_a, b_a = hypervolume_stderr(ev.R_lambda, ev.R_E, reference, n_batches)
        out["heuristics"][i], out["heuristics_stderr"][i] = hv_h, se_h
        out["with_learned"][i], out["with_learned_stderr"][i] = hv_a, se_a
        out["gain"][i] = hv_a - hv_h
        out["gain_stderr"][i] = float(np.std(b_a - b_h, ddof=1) / np.sqrt(n_batches))
    out["taus"] = np.array(taus)
    out["n_flows"] = int(first.test.n)
    return out
