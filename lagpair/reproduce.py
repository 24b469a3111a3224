"""Every study the chapters load, in one call: ``python -m lagpair reproduce --scale {book,paper}``.

* the MORL protocol (:func:`lagpair.protocol.run_study`) at every decision time of
  :data:`TAU_GRID` (tau = 0.3 is the paper's, loaded by chapters 7 and 8; the grid
  is the "where in tau learning pays" chapter), each written to
  ``OUT/morl_tau<tau>.npz``;
* the 81 heuristics at every tau of chapter 4's grid (:data:`HEURISTIC_TAUS`, which
  holds Fig. 7's), on the same selection and test flows as the studies, written to
  ``OUT/heuristics.npz`` (:class:`HeuristicMoments`).

Every piece is a task of :mod:`lagpair.tasks`, stored in ``CACHE`` as it
finishes: a run killed at any point and started again with the same command
recomputes only what was not finished, and ends with the same files.  The
tasks run serially, on local processes (``jobs``) or on a Dask cluster
(``scheduler``); the numbers do not depend on where.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .config import SCALES, StudyConfig
from .fileio import BadFile, atomic_write, check_output_path, check_values, read_npz, write_npz
from .protocol import FLOWS, Study, provenance, run_study
from .scoring import HEURISTICS, fold, moments_arrays, moments_from_arrays, validation_ranges, validation_task
from .stats import CoMoments
from .tasks import connect, open_store, run_tasks
from .validation import check_choice, fail

__all__ = ["TAU_GRID", "HEURISTIC_TAUS", "HeuristicMoments", "study_path", "reproduce", "heuristic_moments"]

#: Decision times of the MORL grid: from near dt (0.01) to beyond 1/lambda (1/1.4 = 0.71).
TAU_GRID = (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 2.0)
#: Decision times of the heuristics file: chapter 4's explorer grid (it holds Fig. 7's 0.01, 0.1, 0.3, 0.5, 1) and 2.
HEURISTIC_TAUS = (0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 2.0)
#: Layout version of heuristics.npz.
HEURISTICS_FORMAT = 1


def study_path(folder, tau: float) -> Path:
    """The file of the MORL study at ``tau`` in ``folder``: ``morl_tau<tau>.npz`` (``morl_tau0.3.npz``)."""
    return Path(folder) / f"morl_tau{tau:g}.npz"


@dataclass
class HeuristicMoments:
    """The 81 heuristics validated at several tau on the selection and test flows of a study's seed.

    taus (T,); for flows in ("selection", "test"): mean (T, 81, 2) of (<R_lambda>, <R_E>) and M2
    (T, 81, 2, 2) their centred sums of products over ``n`` flows; config: the StudyConfig (its tau
    replaced by each of ``taus``).
    """

    config: StudyConfig
    taus: np.ndarray
    n: int
    mean: dict
    M2: dict
    provenance: dict

    def moments(self, tau: float, flows: str = "test") -> CoMoments:
        check_choice("flows", flows, tuple(FLOWS))
        i = int(np.argmin(np.abs(self.taus - tau)))
        if not np.isclose(self.taus[i], tau):
            fail("tau", f"must be one of {self.taus.tolist()}", tau)
        return CoMoments(self.n, self.mean[flows][i], self.M2[flows][i])

    def save(self, path) -> Path:
        path = check_output_path("path", path, ".npz")
        meta = {"format": HEURISTICS_FORMAT, "lagpair": __version__, "config": self.config.to_dict(), "n": self.n,
                "provenance": self.provenance}
        arrays = {"taus": self.taus}
        for flows in FLOWS:
            arrays[f"{flows}_mean"], arrays[f"{flows}_M2"] = self.mean[flows], self.M2[flows]
        return atomic_write(path, lambda f: write_npz(f, {"meta": np.array(json.dumps(meta)), **arrays}))

    @classmethod
    def load(cls, path) -> "HeuristicMoments":
        """Read a heuristics file written by :meth:`save`, checked: the arrays' names, dtypes and shapes from
        their headers before any is decompressed (:func:`lagpair.fileio.read_npz`), then the values (finite,
        M2 >= 0 on its diagonal, the count n that of the configuration); one ValueError naming the file."""
        path = Path(path)
        H, found = len(HEURISTICS), {}

        def schema(meta):
            if meta.get("format") != HEURISTICS_FORMAT:
                raise BadFile(f"has format {meta.get('format')!r}, expected {HEURISTICS_FORMAT}")
            try:
                found["config"] = StudyConfig.from_dict(meta.get("config"))
            except (ValueError, TypeError) as err:
                raise BadFile(f"its configuration is invalid ({' '.join(str(err).split())[:160]})") from None
            n = meta.get("n")
            if isinstance(n, bool) or not isinstance(n, int) or n < 1 or n != found["config"].validate:
                raise BadFile(f"its count n must equal validate = {found['config'].validate}, got {n!r}")
            if not isinstance(meta.get("provenance", {}), dict):
                raise BadFile("its provenance must be a JSON object")
            return {"taus": ((None,), "f"), **{f"{f}_mean": ((None, H, 2), "f") for f in FLOWS},
                    **{f"{f}_M2": ((None, H, 2, 2), "f") for f in FLOWS}}

        arrays = read_npz(path, schema, what="heuristics file")
        meta = arrays.pop("meta")
        try:
            T = arrays["taus"].size
            if T < 1 or (arrays["taus"] <= 0).any() or any(a.shape[0] != T for a in arrays.values()):
                raise BadFile(f"must hold positive taus and one row per tau in every array, got shapes "
                              f"{ {k: a.shape for k, a in arrays.items()} }")
            check_values(arrays, sums_of_squares=[f"{f}_M2" for f in FLOWS])
        except BadFile as err:
            raise ValueError(f"heuristics file {str(path)!r}: {err}") from None
        return cls(found["config"], arrays["taus"], meta["n"], {f: arrays[f"{f}_mean"] for f in FLOWS},
                   {f: arrays[f"{f}_M2"] for f in FLOWS}, meta.get("provenance", {}))


def _heuristics_record(config: StudyConfig, taus) -> dict:
    """What the heuristics' numbers depend on: the configuration (its tau replaced by each of ``taus``)."""
    return {"heuristics": config.to_dict(), "taus": list(taus)}


def _heuristics_task(params, seed, stream, first, count) -> dict:
    return moments_arrays(validation_task(np.zeros((0, 16), dtype=np.int64), params, seed, stream, first, count))


def heuristic_moments(config: StudyConfig, taus=HEURISTIC_TAUS, cache=None, scheduler=None, progress=False,
                      command=None, record=None) -> HeuristicMoments:
    """The 81 heuristics at every tau of ``taus`` on the selection and test flows of ``config`` (tasks, resumable
    in ``cache`` like a study's)."""
    store = open_store(cache, _heuristics_record(config, taus))
    record = dict(provenance(command) if record is None else record)
    tasks, names = {}, {}
    for t, tau in enumerate(taus):
        params = config.replace(tau=tau).params()
        for flows, stream in FLOWS.items():
            names[t, flows] = []
            for i, (first, count) in enumerate(validation_ranges(config.validate)):
                key = f"heuristics-{t:02d}-{flows}-{i:03d}"
                tasks[key] = (params, config.seed, stream, first, count)
                names[t, flows].append(key)
    run_tasks(_heuristics_task, tasks, store, config.jobs, scheduler, progress and "81 heuristics over tau")
    mean = {f: np.empty((len(taus), len(HEURISTICS), 2)) for f in FLOWS}
    M2 = {f: np.empty((len(taus), len(HEURISTICS), 2, 2)) for f in FLOWS}
    for (t, flows), keys in names.items():
        m = fold(moments_from_arrays(store[k]) for k in keys)
        mean[flows][t], M2[flows][t] = m.y.mean, m.y.M2
    return HeuristicMoments(config, np.asarray(taus, dtype=float), config.validate, mean, M2, record)


def reproduce(scale: str = "book", out=None, cache=None, jobs: int = -1, scheduler=None, taus=TAU_GRID,
              progress: bool = False, command: str | None = None, **changes) -> dict:
    """Run every study the chapters load at ``scale`` ("book" or "paper") and write them to ``out``.

    ``out`` (default ``book/data/<scale>``): the folder of the files; ``cache`` (default
    ``results/cache/<scale>``): the folder of finished tasks; ``changes``: StudyConfig fields to change
    (tests use few episodes).  Everything is checked before any computation (the folders writable, the
    cache of this configuration, the scheduler reachable).  Returns {"files": [...], "timings": {...}}.
    """
    check_choice("scale", scale, tuple(SCALES))
    out = Path(f"book/data/{scale}" if out is None else out)
    cache = Path(f"results/cache/{scale}" if cache is None else cache)
    configs = {tau: SCALES[scale](tau=tau, jobs=jobs, **changes) for tau in taus}
    paths = {tau: check_output_path("out", study_path(out, tau), ".npz") for tau in taus}
    heur_path = check_output_path("out", out / "heuristics.npz", ".npz")
    # every folder checked (and its files read) once, before anything is computed; the stores are passed on
    stores = {tau: open_store(cache / f"morl_tau{tau:g}", c.to_dict()) for tau, c in configs.items()}
    heur_config = SCALES[scale](jobs=jobs, **changes)
    heur_store = open_store(cache / "heuristics", _heuristics_record(heur_config, HEURISTIC_TAUS))
    client = connect(scheduler) if isinstance(scheduler, str) else scheduler
    record = provenance(command)  # once, when the command starts: the code every file of it comes from
    files, timings = [], {}
    t0 = time.perf_counter()
    try:
        # the paper's tau first: chapters 7 and 8 need it, the tau-grid chapter all of them
        for tau, config in sorted(configs.items(), key=lambda item: (item[0] != StudyConfig().tau, item[0])):
            t = time.perf_counter()
            study: Study = run_study(config, cache=stores[tau], scheduler=client, progress=progress,
                                     record=record)
            study.provenance["wall_s"] = round(time.perf_counter() - t, 1)
            files.append(str(study.save(paths[tau])))
            timings[f"morl_tau{tau:g}_s"] = round(time.perf_counter() - t, 1)
        t = time.perf_counter()
        hm = heuristic_moments(heur_config, HEURISTIC_TAUS, cache=heur_store, scheduler=client,
                               progress=progress, record=record)
        hm.provenance["wall_s"] = round(time.perf_counter() - t, 1)
        files.append(str(hm.save(heur_path)))
        timings["heuristics_s"] = round(time.perf_counter() - t, 1)
    finally:
        if client is not None and client is not scheduler:
            client.close()
    timings["total_s"] = round(time.perf_counter() - t0, 1)
    return {"scale": scale, "files": files, "cache": str(cache), "timings": timings}
