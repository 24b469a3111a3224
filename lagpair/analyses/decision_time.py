"""Where in tau learning pays: the MORL protocol over a grid of decision times (the abstract's claim).

The abstract: "there is a range of decision times, in between the Lyapunov time and the continuous updating
limit, where Reinforcement Learning finds strategies that significantly improve over heuristics".  Given a
study per tau (:func:`lagpair.study.protocol.run_study`, files of ``lagpair reproduce``), this module measures,
on each study's **test** flows:

* :func:`improvement`: the paired <R_tot> difference best learned - best heuristic (the best of each chosen
  on the selection flows) at every (tau, beta), with its standard error;
* :func:`gains`: the gain over the best heuristic at every tau as an estimate with an interval simultaneous
  over the taus (:mod:`lagpair.analyses.estimates`), tau in units of the Lyapunov time 1/lambda of the
  uncontrolled flow (lambda = -<R_lambda> of passive), and the abstract's interval, from the continuous
  limit to tau lambda = 1, tested as stated;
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
from lagpair._runtime.checks import (check_beta, check_count, check_finite_array, check_int,
                                     check_positive, fail)
from lagpair.analyses.estimates import DRAWS, LEVEL, gain_family, lyapunov_range, number_pair, tau_gains
from lagpair.analyses.verdicts import check_study, check_study_dict

__all__ = ["REFERENCE", "load_grid", "improvement", "gains", "gains_table", "same_best_table", "gains_across_taus",
           "front_of", "front_points", "bend", "bends", "hypervolumes"]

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


def gains(grid, lyapunov_exponent: float | None = None, draws: int = DRAWS, seed: int = 0,
          level: float = LEVEL) -> dict:
    """Where learning gains over the best heuristic, over the grid {tau: Study}, as estimates.

    Per tau, the gain with its beta chosen on the selection flows and read on the test flows
    (:func:`lagpair.analyses.estimates.tau_gains`: flow noise and the bootstrap over the learning runs,
    intervals simultaneous over the taus), tau in units of the Lyapunov time (tau lambda), and the abstract's
    interval tested as stated (:func:`lagpair.analyses.estimates.lyapunov_range`).  Per tau and beta, the
    gain at every beta with intervals simultaneous over the betas (:func:`lagpair.analyses.estimates.gain_family`):
    the betas where learning gains or loses.  Returns {"taus", "tau_lambda", "lambda", "lyapunov_time",
    "betas" (the chosen beta of each tau), "estimates" (T,), "families" (T lists of B), "gaining", "losing"
    (T lists of betas), "peak" (the index of the largest gain), "range" (of lyapunov_range), "runs"
    (learning runs per beta of each tau)}."""
    taus = _taus(grid)
    out = tau_gains(grid, lyapunov_exponent, draws, seed, level)
    fam = [gain_family(grid[t], draws, seed, level) for t in taus]
    bs = [grid[t].betas.tolist() for t in taus]
    out.update({"lyapunov_time": 1.0 / out["lambda"], "families": fam,
                "gaining": [[b for b, e in zip(bb, f) if e.sign > 0] for bb, f in zip(bs, fam)],
                "losing": [[b for b, e in zip(bb, f) if e.sign < 0] for bb, f in zip(bs, fam)],
                "peak": int(np.argmax([e.value for e in out["estimates"]])), "range": lyapunov_range(out),
                "runs": [int(grid[t].seeds) for t in taus]})
    return out


def same_best_table(a, b, beta: float) -> bool:
    """Whether studies ``a`` and ``b`` (e.g. one tau at 20 and at 100 runs) chose the very same best table at
    ``beta`` (each on its own selection flows)."""
    a, b, beta = check_study(a, "a"), check_study(b, "b"), check_beta("beta", beta)
    ia, ib = (np.flatnonzero(np.isclose(st.betas, beta)) for st in (a, b))
    if not ia.size or not ib.size:
        fail("beta", "must be a beta of both studies", beta)
    return bool(np.array_equal(a.best_policies[ia[0]], b.best_policies[ib[0]]))


def gains_table(result: dict, caption: str | None = None):
    """:func:`gains` as a :class:`~lagpair.analyses.tables.Table`: per tau, tau lambda, the beta chosen on
    the selection flows, the gain over the best heuristic there with its interval (simultaneous over the
    taus), its minimum detectable effect at 80% power, and the betas where the interval of the gain
    (simultaneous over the betas) is above or below zero."""
    from lagpair.analyses.tables import Table

    if not isinstance(result, dict) or any(k not in result for k in ("taus", "tau_lambda", "betas", "estimates",
                                                                     "gaining", "losing")):
        fail("result", "must be a result of gains", type(result).__name__)

    def listed(xs):
        return ", ".join(f"{x:g}" for x in xs) or "-"

    rows = [[f"{t:g}", f"{tl:.2f}", f"{b:g}", e.cell(), number_pair(e.mde80, e.mde80)[0], listed(g), listed(lo)]
            for t, tl, b, e, g, lo in zip(result["taus"], result["tau_lambda"], result["betas"],
                                          result["estimates"], result["gaining"], result["losing"])]
    T, level = len(rows), 100 * (result["estimates"][0].level if rows else LEVEL)
    default = (f"test flows; {level:g}% intervals holding the flow noise and the bootstrap spread over the "
               f"learning runs, simultaneous over the {T} taus (Bonferroni) for the gain at the chosen beta "
               f"and over the betas of each tau for the last two columns")
    return Table(["tau", "tau lambda", "beta (chosen)", "gain over the best heuristic", "mde80", "gains at beta",
                  "loses at beta"], rows, default if caption is None else caption)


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
