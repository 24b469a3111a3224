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
  the paper's "concave", Sec. 4.2, Fig. 7);
* :func:`replay`: what :func:`hypervolumes` and :func:`gains_across_taus` need of the per-flow values, which
  the study files do not keep, from one replay of the grid's policies on its test flows, as a
  :class:`GridReplay` that is saved with the book (:meth:`GridReplay.save`, :meth:`GridReplay.load`), so that
  both take either the grid or the stored replay and give the same dicts.

Command line (the stored replay of the paper-scale grid):
``python -m lagpair.analyses.decision_time OUT.npz [--folder book/data/paper]``.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lagpair.control.pareto import nondominated
from lagpair._runtime.checks import (check_beta, check_count, check_finite_array, check_int,
                                     check_positive, check_text, fail)
from lagpair._runtime.fileio import (BadFile, Dim, FileError, atomic_write, check_comoments, check_finite,
                                     check_increasing, check_output_path, check_range, read_npz, write_npz)
from lagpair.analyses.estimates import (DRAWS, LEVEL, Estimate, gain_family, lyapunov_range, number_pair,
                                       tau_gains)
from lagpair.analyses.verdicts import check_study, check_study_dict

__all__ = ["REFERENCE", "REPLAY_FILE", "load_grid", "longer_runs", "budget_changes", "improvement", "gains", "gains_table", "same_best_table",
           "gains_across_taus", "front_of", "front_points", "bend", "bends", "hypervolumes", "GridReplay", "replay",
           "grid_text", "estimate_glue", "gains_glue", "edge_glue", "runs_compare", "across_text",
           "across_glue", "budget_glue", "hypervolume_glue", "bends_text", "bends_glue", "scale_text",
           "scale_glue"]

#: Reference point (R_lambda, R_E) of the hypervolumes: below passive's R_lambda and naive's R_E (-2 lambda_norm).
REFERENCE = np.array([-1.6, -3.0])

#: The stored replay of the paper-scale grid, in the folder of its studies (:meth:`GridReplay.load`).
REPLAY_FILE = "grid_replay.npz"

#: The format of a replay file (:meth:`GridReplay.save`), raised when what it stores changes.
REPLAY_FORMAT = 1

#: Flows per call of :func:`replay`: a whole number of flow blocks (``lagpair.model.sampling.BLOCK``), so that
#: the calls cover the flows of one pass, and few enough that the per-flow values of a call stay small.
_REPLAY_CHUNK = 40 * 256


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
    gains, smaller than the two stderrs combined.  The per-flow gains are not stored in the study files:
    ``grid`` is either the studies ({tau: Study}), whose chosen policies are then played again on the first
    ``n_flows`` test flows (default: all of them; :func:`replay`), or their :class:`GridReplay` (``n_flows``
    None or its own count), which keeps the gains' means and covariance across the taus.  With g_t the
    per-flow gain at tau t (Eq. totreward) over n flows: gain_t = mean(g_t), stderr_t = sqrt(var(g_t) / n),
    and the difference g_s - g_t has the standard error sqrt((var g_s + var g_t - 2 cov(g_s, g_t)) / n).
    Returns {"taus" (T,), "gain", "stderr" (T,): the gain on those flows; "diff", "diff_stderr" (T, T): gain at
    row tau minus gain at column tau, paired; "unpaired_stderr" (T, T): the two stderrs combined}.
    """
    if isinstance(grid, GridReplay):
        stats = grid
        if n_flows is not None and n_flows != stats.n_flows:
            fail("n_flows", f"must be None or the replay's own {stats.n_flows} flows", n_flows)
    else:
        taus = _taus(grid)
        n = None if n_flows is None else check_count("n_flows", n_flows, 2)
        check_int("beta_index", beta_index, 0, grid[taus[0]].betas.size - 1)
        stats = replay(grid, n_batches=1, n_flows=n)
    b = check_int("beta_index", beta_index, 0, stats.betas.size - 1)
    mean, cov, n = stats.gain_mean[b], stats.gain_cov[b], stats.n_flows
    var = np.diag(cov)
    se = np.sqrt(var / n)
    diff_var = np.maximum(var[:, None] + var[None, :] - 2 * cov, 0.0)  # >= 0 but for round-off
    return {"taus": stats.taus.copy(), "beta": float(stats.betas[b]), "n": int(n), "gain": mean.copy(),
            "stderr": se, "diff": mean[:, None] - mean[None, :], "diff_stderr": np.sqrt(diff_var / n),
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
    convention for a hypervolume (:func:`lagpair.control.pareto.hypervolume_stderr_of_means`): the spread over
    ``n_batches`` independent batches of the flows.  The study files keep moments, not per-batch values:
    ``grid`` is either the studies ({tau: Study}), whose 81 heuristics and best learned policies are then
    played again on all the test flows (:func:`replay`: one flow pass for every tau, the same flows, so the
    means are the studies'), or their :class:`GridReplay`, which keeps the batches' means (``n_batches`` must
    then be its own).  The gain's batches are paired (each batch's gain).  Returns {"taus", "heuristics",
    "with_learned", "gain", and the same with "_stderr"} as arrays (T,), and "n_flows"."""
    from lagpair.control.pareto import hypervolume_stderr_of_means

    n_batches = check_count("n_batches", n_batches, 2)
    reference = check_finite_array("reference", reference, ndim=1)
    if reference.shape != (2,):
        fail("reference", "must be one point (R_lambda, R_E)", f"shape {reference.shape}")
    if isinstance(grid, GridReplay):
        stats = grid
        if n_batches != stats.batch_sizes.size:
            fail("n_batches", f"must be the replay's own {stats.batch_sizes.size} batches", n_batches)
    else:
        stats = replay(grid, n_batches=n_batches)
    out = {k: np.empty(stats.taus.size) for k in ("heuristics", "with_learned", "gain", "heuristics_stderr",
                                                  "with_learned_stderr", "gain_stderr")}
    for i in range(stats.taus.size):
        H, mean, batches = stats.heuristic_rows[i].size, stats.means[i], stats.batch_means[i]
        hv_h, se_h, b_h = hypervolume_stderr_of_means(mean[:H], batches[:, :H], reference)
        hv_a, se_a, b_a = hypervolume_stderr_of_means(mean, batches, reference)
        out["heuristics"][i], out["heuristics_stderr"][i] = hv_h, se_h
        out["with_learned"][i], out["with_learned_stderr"][i] = hv_a, se_a
        out["gain"][i] = hv_a - hv_h
        out["gain_stderr"][i] = float(np.std(b_a - b_h, ddof=1) / np.sqrt(n_batches))
    out["taus"] = stats.taus.copy()
    out["n_flows"] = int(stats.n_flows)
    return out


# ---------------------------------------------------------------------------
# the grid replayed once: what hypervolumes and gains_across_taus need
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class GridReplay:
    """The statistics of a grid's test flows that :func:`hypervolumes` and :func:`gains_across_taus` need, from
    one replay of its policies (:func:`replay`).

    ``taus`` (T,) and ``betas`` (B,) of the grid; ``n_flows`` test flows of (``seed``, "test"), split into
    consecutive batches of sizes ``batch_sizes`` (K,) (as ``numpy.array_split``).  Per tau t (tuples of T
    arrays): ``heuristic_rows[t]`` (H_t,), the indices among the 81 heuristics of those on the front of the
    heuristics' means over all the flows or over some batch (every other heuristic is dominated, in each of
    these, by one kept, and so adds nothing to a hypervolume); ``means[t]`` (H_t + B, 2), the (R_lambda, R_E)
    means over all the flows of those heuristics and then of the best learned policy of each beta;
    ``batch_means[t]`` (K, H_t + B, 2), the same over each batch.  ``best_heuristic`` (T, B): the best
    heuristic of each (tau, beta), chosen on the selection flows; ``gain_mean`` (B, T) and ``gain_cov``
    (B, T, T, ddof 1): the mean and the covariance across the taus of the per-flow gain R_tot(best learned) -
    R_tot(best heuristic) at each beta (Eq. totreward).  ``provenance``: ``lagpair.study.protocol.provenance``
    with the wall time in seconds.
    """

    taus: np.ndarray
    betas: np.ndarray
    n_flows: int
    seed: int
    batch_sizes: np.ndarray
    heuristic_rows: tuple
    means: tuple
    batch_means: tuple
    best_heuristic: np.ndarray
    gain_mean: np.ndarray
    gain_cov: np.ndarray
    provenance: dict

    def learned_means(self) -> np.ndarray:
        """(T, B, 2): the (R_lambda, R_E) means over all the flows of each tau's best learned policies."""
        return np.stack([m[r.size:] for r, m in zip(self.heuristic_rows, self.means)])

    def save(self, path) -> Path:
        """Write the replay to ``path`` (.npz), atomically (:func:`lagpair._runtime.fileio.atomic_write`)."""
        path = check_output_path("path", path, ".npz")
        meta = {"format": REPLAY_FORMAT, "n_flows": int(self.n_flows), "seed": int(self.seed),
                "provenance": self.provenance}
        arrays = {"meta": np.array(json.dumps(meta)), "taus": self.taus, "betas": self.betas,
                  "batch_sizes": self.batch_sizes,
                  "heuristic_counts": np.array([r.size for r in self.heuristic_rows], dtype=np.int64),
                  "heuristic_rows": np.concatenate(self.heuristic_rows),
                  "means": np.concatenate(self.means), "batch_means": np.concatenate(self.batch_means, axis=1),
                  "best_heuristic": self.best_heuristic, "gain_mean": self.gain_mean, "gain_cov": self.gain_cov}
        return atomic_write(path, lambda f: write_npz(f, arrays))

    @classmethod
    def load(cls, path) -> "GridReplay":
        """Read a replay written by :meth:`save`, checked: the arrays' names, dtypes and shapes from their
        headers (:func:`lagpair._runtime.fileio.read_npz`), then the values (finite; the heuristics' indices
        increasing within each tau; the batches covering the flows; covariances that some flows give); one
        ValueError ``grid replay '<path>': <member>: <what is wrong>``."""
        from lagpair.study.validation import HEURISTICS

        f8, i8 = np.dtype("<f8"), np.dtype("<i8")
        T, B, K = Dim("T", 1, 10_000), Dim("B", 1, 10_000), Dim("K", 1, 1 << 40)
        R, M = Dim("R", 0, 1 << 40), Dim("M", 1, 1 << 40)

        def schema(meta):
            if meta.get("format") != REPLAY_FORMAT:
                raise BadFile(f"has format {meta.get('format')!r}, expected {REPLAY_FORMAT}")
            for key in ("n_flows", "seed"):
                if isinstance(meta.get(key), bool) or not isinstance(meta.get(key), int) or meta[key] < 0:
                    raise BadFile(f"its {key} must be an integer >= 0, got {meta.get(key)!r}")
            if not isinstance(meta.get("provenance", {}), dict):
                raise BadFile("its provenance must be a JSON object")
            return {"taus": ((T,), f8), "betas": ((B,), f8), "batch_sizes": ((K,), i8),
                    "heuristic_counts": ((T,), i8), "heuristic_rows": ((R,), i8), "means": ((M, 2), f8),
                    "batch_means": ((K, M, 2), f8), "best_heuristic": ((T, B), i8), "gain_mean": ((B, T), f8),
                    "gain_cov": ((B, T, T), f8)}

        a = read_npz(path, schema, what="grid replay")
        meta = a.pop("meta")
        H = len(HEURISTICS)
        try:
            for name, arr in a.items():
                check_finite(name, arr)
            check_increasing("taus", a["taus"])
            check_range("taus", a["taus"], np.finfo(float).tiny, None, "decision times")
            check_range("batch_sizes", a["batch_sizes"], 1, None, "flows per batch")
            if int(a["batch_sizes"].sum()) != meta["n_flows"]:
                raise BadFile(f"must add up to the n_flows = {meta['n_flows']} of its meta", "batch_sizes")
            counts, rows = a["heuristic_counts"], a["heuristic_rows"]
            check_range("heuristic_counts", counts, 0, H, "counts of heuristics")
            if int(counts.sum()) != rows.size:
                raise BadFile(f"must add up to the {rows.size} heuristic_rows", "heuristic_counts")
            sizes = counts + a["betas"].size
            if int(sizes.sum()) != a["means"].shape[0]:
                raise BadFile(f"must hold {int(sizes.sum())} rows (each tau's heuristics and best learned "
                              "policies)", "means")
            check_range("heuristic_rows", rows, 0, H - 1, "indices of heuristics")
            check_range("best_heuristic", a["best_heuristic"], 0, H - 1, "indices of heuristics")
            check_range("means", a["means"][:, 1], None, 0.0, "energy rewards <R_E> (its second component)")
            check_comoments("gain_cov", a["gain_cov"])
            cut = np.cumsum(counts)[:-1]
            per_tau = np.split(rows, cut)
            for t, r in enumerate(per_tau):
                if (np.diff(r) <= 0).any():
                    raise BadFile(f"must be increasing within each tau (not at tau index {t})", "heuristic_rows")
        except BadFile as err:
            raise FileError("grid replay", path, str(err)) from None
        cut = np.cumsum(sizes)[:-1]
        return cls(a["taus"], a["betas"], int(meta["n_flows"]), int(meta["seed"]), a["batch_sizes"],
                   tuple(per_tau), tuple(np.split(a["means"], cut)), tuple(np.split(a["batch_means"], cut, axis=1)),
                   a["best_heuristic"], a["gain_mean"], a["gain_cov"], meta.get("provenance", {}))


def replay(grid, n_batches: int = 8, n_flows: int | None = None, command: str | None = None) -> GridReplay:
    """The :class:`GridReplay` of ``grid`` ({tau: Study}, the same betas and seed): the 81 heuristics and the
    best learned policies of every tau played again on the first ``n_flows`` test flows (default: all of
    them), in one flow pass for every tau (:func:`lagpair.control.evaluation.evaluate_taus`, in calls of a
    whole number of flow blocks), kept as the means over the flows and over ``n_batches`` consecutive batches
    of them (each of at least 2 flows), and the per-flow gains' means and covariance across the taus.
    ``command`` is recorded in the provenance."""
    from lagpair.extensions import evaluate_taus
    from lagpair.model.rewards import total_reward
    from lagpair.study.protocol import provenance
    from lagpair.study.validation import HEURISTICS

    taus = _taus(grid)
    first = grid[taus[0]]
    betas = first.betas
    if any(not np.array_equal(grid[t].betas, betas) or grid[t].seed != first.seed for t in taus):
        fail("grid", "must hold studies of the same betas and seed",
             [(grid[t].betas.tolist(), grid[t].seed) for t in taus])
    n = first.test.n if n_flows is None else check_count("n_flows", n_flows, 2)
    K = check_int("n_batches", n_batches, 1, n // 2)
    prov = provenance(command)
    t0 = time.perf_counter()
    T, B, H = len(taus), betas.size, len(HEURISTICS)
    pols = [np.vstack([_heuristics_for(grid[t].params), grid[t].best_policies]) for t in taus]
    best_h = np.array([[grid[t].best_heuristic(b) for b in range(B)] for t in taus], dtype=np.int64)
    sizes = np.array([g.size for g in np.array_split(np.arange(n), K)], dtype=np.int64)
    edges = np.concatenate([[0], np.cumsum(sizes)])
    sums = np.zeros((T, K, H + B, 2))
    gain = np.empty((B, T, n))
    for start in range(0, n, _REPLAY_CHUNK):
        count = min(_REPLAY_CHUNK, n - start)
        evs = evaluate_taus(pols, [grid[t].params for t in taus], n_flows=count, seed=first.seed, stream="test",
                            start=start)
        for i, ev in enumerate(evs):
            R = np.stack([ev.R_lambda, ev.R_E], axis=-1)  # (H + B, count, 2)
            for k in range(K):
                lo, hi = max(edges[k], start) - start, min(edges[k + 1], start + count) - start
                if lo < hi:
                    sums[i, k] += R[:, lo:hi].sum(axis=1)
            for b, beta in enumerate(betas):
                rows = [H + b, best_h[i, b]]
                tot = total_reward(ev.R_lambda[rows], ev.R_E[rows], float(beta))
                gain[b, i, start:start + count] = tot[0] - tot[1]
    batch_means = sums / sizes[None, :, None, None]
    means = sums.sum(axis=1) / n
    heuristic_rows, kept_means, kept_batches = [], [], []
    for i in range(T):
        keep = np.zeros(H, dtype=bool)
        for m in (means[i], *batch_means[i]):
            keep[nondominated(m[:H])] = True
        rows = np.flatnonzero(keep)
        sel = np.concatenate([rows, H + np.arange(B)])
        heuristic_rows.append(rows.astype(np.int64))
        kept_means.append(means[i][sel])
        kept_batches.append(batch_means[i][:, sel])
    gain_cov = np.stack([np.atleast_2d(np.cov(gain[b], ddof=1)) for b in range(B)])
    prov["wall_s"] = round(time.perf_counter() - t0, 1)
    return GridReplay(np.array(taus, dtype=float), np.asarray(betas, dtype=float), int(n), int(first.seed), sizes,
                      tuple(heuristic_rows), tuple(kept_means), tuple(kept_batches), best_h, gain.mean(axis=2),
                      gain_cov, prov)


# ---------------------------------------------------------------------------
# what chapter 9 says of the grid, as the values it glues
# ---------------------------------------------------------------------------

_GAINS_KEYS = ("taus", "tau_lambda", "lambda", "lyapunov_time", "betas", "estimates", "gaining", "losing", "peak",
               "range")


def _check_gains(result, name: str = "gains") -> dict:
    if not isinstance(result, dict) or any(k not in result for k in _GAINS_KEYS):
        fail(name, "must be a result of gains", type(result).__name__)
    return result


def _tau_index(result, tau, name: str = "tau") -> int:
    hits = [i for i, t in enumerate(result["taus"]) if np.isclose(t, tau)]
    if not hits:
        fail(name, f"must be one of the decision times {[float(t) for t in result['taus']]}", tau)
    return hits[0]


def _listed(values):
    from lagpair.analyses.tables import listed

    return listed(values, none="no value of the grid")


def grid_text(grid, edge) -> str:
    """The decision times of the paper-scale ``grid`` and of the lower ``edge`` ({tau: Study} each), the runs
    per beta of the edge, and the wall time and cores of the command that made the grid (its tau = 0.3
    file's provenance), as chapter 9 prints them."""
    taus, edge_taus = _taus(grid), _taus(edge)
    runs = sorted({int(edge[t].seeds) for t in edge_taus})
    prov = grid[0.3 if 0.3 in grid else taus[0]].provenance
    if "wall_s" not in prov or "machine" not in prov:
        fail("grid", "must hold studies with their provenance (wall time, machine)", sorted(prov))
    return "\n".join([f"decision times {', '.join(f'{t:g}' for t in taus)}",
                      f"and {', '.join(f'{t:g}' for t in edge_taus)} at {', '.join(map(str, runs))} runs per "
                      f"beta", f"the paper-scale grid took {prov['wall_s'] / 60:.0f} min on "
                      f"{prov['machine']['cores']} cores"])


def estimate_glue(name: str, e) -> dict:
    """One :class:`~lagpair.analyses.estimates.Estimate` as the values a page glues: "<name>_gain" (its value),
    "<name>_lo", "<name>_hi" (its interval) and "<name>_words" (what the interval says, a phrase)."""
    from lagpair.analyses.tables import Prose

    name = check_text("name", name)
    if not isinstance(e, Estimate):
        fail("e", "must be an Estimate", type(e).__name__)
    return {f"{name}_gain": e.value, f"{name}_lo": e.low, f"{name}_hi": e.high, f"{name}_words": Prose(e.words())}


def gains_glue(result) -> dict:
    """What chapter 9 says of the grid's gains (``result`` of :func:`gains`): lambda and the Lyapunov time
    ("lambda", "TL"); the largest gain, its tau and beta ("peak_*"); at the smallest and the largest tau
    ("small_*", "large_*") the tau, tau lambda, the chosen beta, the estimate and the betas where learning
    loses; the abstract's interval in words ("range_words") and the largest tau lambda where learning gains
    beyond its interval ("last_gain_lam", NaN if none)."""
    r = _check_gains(result, "result")
    k = r["peak"]
    out = {"lambda": float(r["lambda"]), "TL": float(r["lyapunov_time"]),
           **estimate_glue("peak", r["estimates"][k]), "peak_tau": float(r["taus"][k]),
           "peak_beta": float(r["betas"][k])}
    for name, i in (("small", 0), ("large", len(r["taus"]) - 1)):
        out.update({f"{name}_tau": float(r["taus"][i]), f"{name}_tau_lam": float(r["tau_lambda"][i]),
                    f"{name}_beta": float(r["betas"][i]), **estimate_glue(name, r["estimates"][i]),
                    f"{name}_losses": _listed(r["losing"][i])})
    from lagpair.analyses.tables import Prose

    out["range_words"] = Prose(r["range"]["words"])
    up = r["range"]["gains"]
    out["last_gain_lam"] = float(max(up)) if up else float("nan")
    return out


def edge_glue(edge_gains, grid_gains, both) -> dict:
    """What chapter 9 says of the lower edge: at tau = 0.05 the edge's estimate ("e05_*") beside the grid's
    gain ("g05_gain"); at tau = 0.01 and 0.02 the estimate, the chosen beta and the betas where learning loses
    ("e01_*", "e02_*"); and over every decision time at once (``both``, :func:`gains` of the edge and the grid
    together) the abstract's interval in words ("claim"), the number of decision times ("n_taus") and whether
    some tau with 0 < tau lambda <= 1 gains beyond its interval ("claim_holds", "yes" or "no")."""
    from lagpair.analyses.tables import Prose

    e, g, b = (_check_gains(x, n) for x, n in ((edge_gains, "edge_gains"), (grid_gains, "grid_gains"),
                                               (both, "both")))
    out = {**estimate_glue("e05", e["estimates"][_tau_index(e, 0.05, "edge_gains")]),
           "g05_gain": g["estimates"][_tau_index(g, 0.05, "grid_gains")].value}
    for name, t in (("e01", 0.01), ("e02", 0.02)):
        j = _tau_index(e, t, "edge_gains")
        out.update({**estimate_glue(name, e["estimates"][j]), f"{name}_beta": float(e["betas"][j]),
                    f"{name}_losses": _listed(e["losing"][j])})
    out.update({"claim": Prose(b["range"]["words"]), "n_taus": len(b["taus"]),
                "claim_holds": Prose("yes" if b["range"]["holds"] else "no")})
    return out


def runs_compare(fewer, more, beta: float) -> str:
    """Whether a tau learned with fewer runs per beta (``fewer``, a Study) chose the very table that more runs
    (``more``) chose at ``beta`` (:func:`same_best_table`), as chapter 9's clause on the lower edge."""
    from lagpair.analyses.tables import Prose

    fewer, more = check_study(fewer, "fewer"), check_study(more, "more")
    if same_best_table(fewer, more, beta):
        return Prose(f"the best of {fewer.seeds} runs is the very table chosen from {more.seeds}, so the edge "
                     f"does not depend on the number of runs")
    return Prose(f"the best of fewer runs is a different table; the edge is judged at the {fewer.seeds} runs of "
                 f"both")


def _check_across(across, result):
    r = _check_gains(result, "result")
    if not isinstance(across, dict) or any(k not in across for k in ("beta", "diff", "diff_stderr",
                                                                     "unpaired_stderr")):
        fail("across", "must be a result of gains_across_taus", type(across).__name__)
    k = r["peak"]
    return r, k, [j for j in (k - 1, k + 1) if 0 <= j < len(r["taus"])]


def across_text(across, result) -> str:
    """The gain at the peak tau of ``result`` (:func:`gains`) minus the gain at each neighbouring tau of the
    grid, paired on the common test flows, beside the stderr as if the flows were independent (``across``:
    :func:`gains_across_taus` at one beta), as chapter 9 prints it."""
    r, k, near = _check_across(across, result)
    lines = []
    for j in near:
        d, se = across["diff"][k, j], across["diff_stderr"][k, j]
        lines += [f"beta = {across['beta']:g}: gain at tau = {r['taus'][k]:g} minus gain at tau = "
                  f"{r['taus'][j]:g}:", f"  {d:+.4f} +- {se:.4f} paired (+- {across['unpaired_stderr'][k, j]:.4f} "
                  f"if the flows were independent)"]
    return "\n".join(lines)


def across_glue(across, result) -> dict:
    """:func:`across_text` as the values chapter 9 glues: the beta ("across_beta") and, for the tau below and
    the tau above the peak ("lo", "hi"; the same one at an end of the grid), the tau, the paired difference of
    the gains, its paired and its unpaired stderr ("across_lo_tau", "across_lo_d", "across_lo_se",
    "across_lo_un", ...)."""
    r, k, near = _check_across(across, result)
    out = {"across_beta": float(across["beta"])}
    for name, j in zip(("lo", "hi"), (near[0], near[-1])):
        out.update({f"across_{name}_tau": float(r["taus"][j]), f"across_{name}_d": float(across["diff"][k, j]),
                    f"across_{name}_se": float(across["diff_stderr"][k, j]),
                    f"across_{name}_un": float(across["unpaired_stderr"][k, j])})
    return out


def longer_runs(folder) -> dict:
    """{tau: Study} of the 16-state learner at eight times the paper's learning budget (10 runs x 400,000
    episodes, betas 0 and 0.3) at every tau of the grid: the "paper" variant of the extension sets
    "observations" (tau = 0.3, 0.5, 1, 2) and "budget" (the others), committed under ``folder``."""
    from lagpair.study.reproduce import load_extension

    longer = {**load_extension(folder, "observations")["paper"], **load_extension(folder, "budget")["paper"]}
    return dict(sorted(longer.items()))


_ANSWER = {1: "gains", 0: "is not resolved", -1: "loses"}


def budget_changes(longer_gains, grid_gains) -> list:
    """[(tau, grid answer, longer answer)] at every tau that both results of :func:`gains` hold and where the
    signs of their intervals differ ("gains", "is not resolved", "loses"): what eight times the learning
    budget changes in chapter 9's answer."""
    lg, g = _check_gains(longer_gains, "longer_gains"), _check_gains(grid_gains, "grid_gains")
    out = []
    for t, e in zip(lg["taus"], lg["estimates"]):
        if t in g["taus"]:
            short = g["estimates"][_tau_index(g, t, "grid_gains")]
            if short.sign != e.sign:
                out.append((float(t), _ANSWER[short.sign], _ANSWER[e.sign]))
    return out


def budget_glue(longer, longer_gains, grid_gains, tau: float = 2.0) -> dict:
    """What chapter 9 says of the learning budget at the upper edge: the taus where the longer runs
    (``longer``, {tau: Study}; ``longer_gains`` its :func:`gains`) gain beyond their interval and the taus
    they were learned at ("long_gains", "long_taus"), their runs and episodes ("long_runs", "long_episodes"),
    their estimate at ``tau`` ("long_2_*") and whether they turn the grid's unresolved or negative answer
    there (``grid_gains``) into a gain ("long_moved", a sentence)."""
    from lagpair.analyses.tables import Prose

    taus = _taus(longer)
    lg, g = _check_gains(longer_gains, "longer_gains"), _check_gains(grid_gains, "grid_gains")
    tau = check_positive("tau", tau)
    first = longer[0.3 if 0.3 in longer else taus[0]]
    long_t, short_t = lg["estimates"][_tau_index(lg, tau)], g["estimates"][_tau_index(g, tau)]
    if long_t.sign > 0 and short_t.sign <= 0:
        text = (f"The upper edge found above is an edge of the paper's budget of 50,000 episodes per run, not of "
                f"what the 16 states can tell: a longer run learns a table that gains at tau = {tau:g}.")
    else:
        text = (f"At tau = {tau:g} the longer runs do not change what the intervals say: the edge is not one of "
                f"the budget alone.")
    changes = budget_changes(lg, g)
    changed = ("; ".join(f"at tau = {t:g} learning {a} at the paper's budget and {b} at eight times it"
                         for t, a, b in changes) + "." if changes else
               "At no tau of the grid does the longer budget change what the intervals say.")
    return {"long_gains": _listed([t for t, e in zip(lg["taus"], lg["estimates"]) if e.sign > 0]),
            "long_changed": Prose(changed[0].upper() + changed[1:]), "long_n_changed": len(changes),
            "long_taus": _listed(lg["taus"]), "long_runs": int(first.seeds), "long_episodes": int(first.episodes),
            **estimate_glue("long_2", long_t), "long_moved": Prose(text)}


def hypervolume_glue(hv, result) -> dict:
    """What chapter 9 says of the hypervolumes (``hv`` of :func:`hypervolumes`) beside the gains (``result``
    of :func:`gains`): the tau where learning adds most hypervolume and that gain in percent of the
    heuristics' ("hv_peak_tau", "hv_peak"), the same at the smallest and the largest tau ("hv_small",
    "hv_small_tau", "hv_large", "hv_large_tau"), whether it peaks "earlier", "later" or "at the same" tau as
    the largest single gain ("hv_order"), the betas where learning gains at tau = 0.3 ("hv_b03") and the
    chosen betas of the larger taus where learning gains ("hv_late_betas")."""
    r = _check_gains(result, "result")
    if not isinstance(hv, dict) or any(k not in hv for k in ("taus", "gain", "heuristics")):
        fail("hv", "must be a result of hypervolumes", type(hv).__name__)
    k = int(np.argmax(hv["gain"]))
    pct = hv["gain"] / hv["heuristics"] * 100
    peak, at = float(hv["taus"][k]), r["taus"][r["peak"]]
    late = [b for t, b, e in zip(r["taus"], r["betas"], r["estimates"]) if t > peak and e.sign > 0]
    return {"hv_peak_tau": peak, "hv_peak": float(pct[k]), "hv_small": float(pct[0]), "hv_large": float(pct[-1]),
            "hv_small_tau": float(hv["taus"][0]), "hv_large_tau": float(hv["taus"][-1]),
            "hv_order": "earlier" if peak < at else ("later" if peak > at else "at the same"),
            "hv_b03": _listed(r["gaining"][_tau_index(r, 0.3, "result")]), "hv_late_betas": _listed(sorted(set(late)))}


def _check_bends(b):
    if not isinstance(b, dict) or any(k not in b for k in ("heuristic_taus", "heuristic", "taus", "learned")):
        fail("b", "must be a result of bends", type(b).__name__)
    return b


def bends_text(b) -> str:
    """The bend of the heuristic front at every tau of ``b`` (:func:`bends`), with the bend of the front with
    the best learned policies where the grid has that tau, as chapter 9 prints it."""
    b, lines = _check_bends(b), []
    for tau, h in zip(b["heuristic_taus"], b["heuristic"]):
        learned = b["learned"][b["taus"] == tau]
        extra = f", with the best learned {learned[0]:+.3f}" if learned.size else ""
        lines.append(f"tau = {tau:4g}: bend of the heuristic front {h:+.3f}{extra}")
    return "\n".join(lines)


def bends_glue(b) -> dict:
    """The bend of the heuristic front at the smallest tau ("bend_dt") and at the largest ("bend_end", its tau
    "bend_end_tau"), from :func:`bends`."""
    b = _check_bends(b)
    return {"bend_dt": float(b["heuristic"][0]), "bend_end": float(b["heuristic"][-1]),
            "bend_end_tau": float(b["heuristic_taus"][-1])}


def scale_text(result, label: str = "book scale") -> str:
    """Per tau of ``result`` (:func:`gains`), what the interval of the gain says, each line folded at the book's
    text column under a two-space indent (chapter 9's book-scale run)."""
    import textwrap

    from lagpair.analyses.tables import WIDTH

    r, label = _check_gains(result, "result"), check_text("label", label)
    return "\n".join(textwrap.fill(f"{label}, tau = {t:g}: {e.words()}", width=WIDTH, subsequent_indent="  ")
                     for t, e in zip(r["taus"], r["estimates"]))


def scale_glue(result, paper) -> dict:
    """A smaller study's gains (``result`` of :func:`gains`, the book's scale) beside the paper's (``paper``,
    :func:`gains` of the grid): per tau i of ``result`` its tau ("book<i>_tau"), its estimate ("book<i>_gain",
    "_lo", "_hi") and the paper-scale gain at that tau ("paper<i>_gain")."""
    r, p = _check_gains(result, "result"), _check_gains(paper, "paper")
    out = {}
    for i, (tau, e) in enumerate(zip(r["taus"], r["estimates"])):
        out.update({f"book{i}_tau": float(tau), f"book{i}_gain": e.value, f"book{i}_lo": e.low, f"book{i}_hi": e.high,
                    f"paper{i}_gain": p["estimates"][_tau_index(p, tau, "paper")].value})
    return out


def main(argv=None) -> int:
    import argparse

    from lagpair.study.config import TAU_GRID

    ap = argparse.ArgumentParser(prog="python -m lagpair.analyses.decision_time",
                                 description="the replay of the paper-scale grid that chapter 9 loads")
    ap.add_argument("out", type=Path, help=f"the replay file to write (.npz; the book's: book/data/paper/"
                                           f"{REPLAY_FILE})")
    ap.add_argument("--folder", type=Path, default=Path("book/data/paper"),
                    help="the folder of the studies morl_tau<tau>.npz (default: book/data/paper)")
    args = ap.parse_args(argv)
    command = f"python -m lagpair.analyses.decision_time {args.out}"
    if args.folder != Path("book/data/paper"):
        command += f" --folder {args.folder}"
    stats = replay(load_grid(args.folder, TAU_GRID), command=command)
    stats.save(args.out)
    print(json.dumps({"out": str(args.out), "wall_s": stats.provenance["wall_s"],
                      "taus": stats.taus.tolist(), "n_flows": stats.n_flows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
