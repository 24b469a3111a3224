"""Every study the chapters load, in one call: ``python -m lagpair reproduce --scale {book,paper}``.

* the MORL protocol (:func:`lagpair.study.protocol.run_study`) at every decision time of
  :data:`TAU_GRID` (tau = 0.3 is the paper's, loaded by chapters 7 and 8; the grid
  is the "where in tau learning pays" chapter), each written to
  ``OUT/morl_tau<tau>.npz``;
* the 81 heuristics at every tau of chapter 4's grid (:data:`HEURISTIC_TAUS`, which
  holds Fig. 7's), on the same selection and test flows as the studies, written to
  ``OUT/heuristics.npz`` (:class:`HeuristicMoments`).

Every piece is a task of :mod:`lagpair._runtime.tasks`, one set of tasks for the whole
command (every tau of a learning run learns on one flow pass), stored in ``CACHE`` as it
finishes: a run killed at any point and started again with the same command
recomputes only what was not finished, and ends with the same files.  The
tasks run serially, on local processes (``jobs``) or on a Dask cluster
(``scheduler``); the numbers do not depend on where.
"""
from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lagpair import __version__
from lagpair.study.config import EXTENSIONS, HEURISTIC_TAUS, SCALES, TAU_GRID, StudyConfig
from lagpair._runtime.fileio import (ROUNDOFF, BadFile, Dim, FileError, atomic_write, check_comoments, check_finite,
                                    check_increasing, check_output_path, check_range, read_json, read_npz,
                                    write_npz)
from lagpair.study.result import FLOWS, Study
from lagpair.study.protocol import provenance, run_studies
from lagpair.study.validation import HEURISTICS
from lagpair.control.stats import CoMoments
from lagpair._runtime.checks import check_choice, fail
from lagpair._runtime.codeid import SOURCE_ROOT

__all__ = ["TAU_GRID", "HEURISTIC_TAUS", "EXTENSIONS", "PAPER_DATA", "HeuristicMoments", "load_study", "study_path", "extension_path",
           "extension_configs", "load_extension", "reproduce", "reproduce_extension"]

#: Layout version of heuristics.npz.
HEURISTICS_FORMAT = 1


#: The committed paper-scale results the book loads: ``book/data/paper/`` of the source tree (``python -m
#: lagpair reproduce --scale paper``).  An installed package holds ``lagpair/`` only, not these few MB of
#: results: there, pass ``folder=`` a copy of that folder or the output of the command.
PAPER_DATA = SOURCE_ROOT / "book" / "data" / "paper"


def load_study(tau: float, folder=None) -> Study:
    """The MORL study at decision time ``tau`` from ``folder`` (default: the committed :data:`PAPER_DATA`).

    Parameters
    ----------
    tau : float
        The decision time; the file is ``morl_tau<tau>.npz`` (:func:`study_path`).
    folder : path-like, optional
        Where the files are (the ``--out`` of ``python -m lagpair reproduce``).

    Returns
    -------
    Study
        The study, every array checked as it is read (:meth:`Study.load`).
    """
    return Study.load(study_path(PAPER_DATA if folder is None else folder, tau))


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
        """Read a heuristics file written by :meth:`save`, checked: the arrays' names, exact dtypes (float64) and
        shapes (T taus, at most the T_max / dt decision times of the configuration) from their headers before
        any is decompressed (:func:`lagpair._runtime.fileio.read_npz`), then the values
        (:func:`_check_heuristics`); one ValueError ``heuristics file '<path>': <member>: <what is wrong>``."""
        path = Path(path)
        H, found = len(HEURISTICS), {}

        def schema(meta):
            if meta.get("format") != HEURISTICS_FORMAT:
                raise BadFile(f"has format {meta.get('format')!r}, expected {HEURISTICS_FORMAT}")
            try:
                found["config"] = config = StudyConfig.from_dict(meta.get("config"))
            except (ValueError, TypeError) as err:
                raise BadFile(f"its configuration is invalid ({' '.join(str(err).split())[:160]})") from None
            n = meta.get("n")
            if isinstance(n, bool) or not isinstance(n, int) or n < 1 or n != config.validate:
                raise BadFile(f"its count n must equal validate = {config.validate}, got {n!r}")
            if not isinstance(meta.get("provenance", {}), dict):
                raise BadFile("its provenance must be a JSON object")
            T = Dim("T", 1, _decision_times(config))
            return {"taus": ((T,), _FLOAT), **{f"{f}_mean": ((T, H, 2), _FLOAT) for f in FLOWS},
                    **{f"{f}_M2": ((T, H, 2, 2), _FLOAT) for f in FLOWS}}

        arrays = read_npz(path, schema, what="heuristics file")
        meta = arrays.pop("meta")
        try:
            _check_heuristics(arrays, found["config"], meta["n"])
        except BadFile as err:
            raise FileError("heuristics file", path, str(err)) from None
        return cls(found["config"], arrays["taus"], meta["n"], {f: arrays[f"{f}_mean"] for f in FLOWS},
                   {f: arrays[f"{f}_M2"] for f in FLOWS}, meta.get("provenance", {}))


_FLOAT = np.dtype("<f8")


def _decision_times(config: StudyConfig) -> int:
    """How many decision times a configuration allows: tau a whole multiple of dt, at most T_max (the most taus a
    heuristics file can hold)."""
    return max(1, int(round(config.T_max / config.dt)))


def _check_heuristics(arrays: dict, config: StudyConfig, n: int) -> None:
    """Refuse (BadFile naming the member) the arrays of a heuristics file of ``config`` over ``n`` flows that no
    validation gives: a NaN or an infinity; taus not strictly increasing (each once, sorted) or not decision
    times of the configuration (a whole multiple of dt, within T_max: the rule of
    :func:`lagpair._runtime.checks.check_multiple`); means of R_E outside [-2 lam_norm, 0] (Eq. (rE): two agents
    swimming at most T_max); sums of products that are not a covariance times n - 1 (a negative diagonal,
    asymmetric, beyond Cauchy-Schwarz) or whose R_E variance exceeds n lam_norm^2 (Popoviciu's bound)."""
    for name, arr in arrays.items():
        check_finite(name, arr)
    taus = arrays["taus"]
    check_increasing("taus", taus)
    ratio = taus / config.dt
    steps = np.round(ratio)
    valid = (steps >= 1) & (np.abs(ratio - steps) <= 1e-9 * np.maximum(1.0, ratio)) \
        & (steps <= _decision_times(config))
    if not valid.all():
        i = int(np.argmin(valid))
        raise BadFile(f"holds {taus[i]!r} at [{i}], not a decision time of its configuration (a positive whole "
                      f"multiple of dt = {config.dt:g}, at most T_max = {config.T_max:g})", "taus")
    lam_norm = config.lam_norm
    for flows in FLOWS:
        check_range(f"{flows}_mean", arrays[f"{flows}_mean"][..., 1], -2 * lam_norm * (1 + ROUNDOFF), 0.0,
                    "energy rewards <R_E> (its second component)")
        M2 = arrays[f"{flows}_M2"]
        check_comoments(f"{flows}_M2", M2)
        check_range(f"{flows}_M2", M2[..., 1, 1], None, n * lam_norm ** 2 * (1 + ROUNDOFF),
                    "sums of squares of R_E (beyond n lam_norm^2: Popoviciu's bound for R_E in [-2 lam_norm, 0])")


def _heuristic_file(config, taus, studies: dict, record) -> HeuristicMoments:
    """The heuristics file at ``taus`` from :func:`lagpair.study.protocol.run_studies`' result: each study's own
    validation where a study of that tau exists (the same flows, the same numbers), the heuristic taus' moments
    elsewhere."""
    mean = {f: np.empty((len(taus), len(HEURISTICS), 2)) for f in FLOWS}
    M2 = {f: np.empty((len(taus), len(HEURISTICS), 2, 2)) for f in FLOWS}
    for t, tau in enumerate(taus):
        for flows in FLOWS:
            if tau in studies:
                v = studies[tau].flows(flows)
                mean[flows][t], M2[flows][t] = v.heuristic_mean, v.heuristic_M2
            else:
                m = studies["heuristics"][tau][flows]
                mean[flows][t], M2[flows][t] = m.mean, m.M2
    return HeuristicMoments(config, np.asarray(taus, dtype=float), config.validate, mean, M2, record)


class WallClock:
    """The wall time of a command summed over every run of it on one cache folder (a resumed command adds to
    what the earlier runs took): this run's elapsed time is written to ``<cache>/wall.json`` every
    ``period`` seconds, beside the earlier runs' times, so a run that is killed loses at most that much."""

    def __init__(self, cache, period: float = 10.0):
        self.path = None if cache is None else Path(cache) / "wall.json"
        self.period = period
        self.earlier = self._read()
        self.t0 = time.perf_counter()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, daemon=True)

    def _read(self) -> list:
        if self.path is None or not self.path.exists():
            return []
        try:
            runs = read_json(self.path, "wall-time file")["runs_s"]
            if not isinstance(runs, list) or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and 0 <= x < 1e9 for x in runs):
                raise ValueError("runs_s must be a list of seconds")
            return [float(x) for x in runs]
        except (ValueError, KeyError, TypeError) as err:
            fail("cache", f"must hold a readable wall.json ({' '.join(str(err).split())[:100]}; delete that file to "
                          "restart the count)", str(self.path.parent))

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    @property
    def total(self) -> float:
        """Seconds over every run so far, this one included."""
        return sum(self.earlier) + self.elapsed

    def _write(self) -> None:
        if self.path is not None and self.path.parent.is_dir():
            record = {"runs_s": [round(x, 1) for x in self.earlier + [self.elapsed]]}
            atomic_write(self.path, lambda f: f.write(json.dumps(record).encode()))

    def _beat(self) -> None:
        while not self._stop.wait(self.period):
            self._write()

    def __enter__(self) -> "WallClock":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self._write()


def extension_path(folder, name: str, variant: str, tau: float) -> Path:
    """The file of one study of extension set ``name``: ``<folder>/<name>/morl_tau<tau>_<variant>.npz``."""
    return Path(folder) / name / f"morl_tau{tau:g}_{variant}.npz"


def extension_configs(name: str, scale: str = "paper", jobs: int = -1, **changes) -> dict:
    """{variant: [StudyConfig]} of extension set ``name`` (:data:`EXTENSIONS`) at ``scale``, with ``changes``
    (tests use few episodes) applied under the set's own."""
    check_choice("extension", name, tuple(EXTENSIONS))
    check_choice("scale", scale, tuple(SCALES))
    return {variant: [SCALES[scale](jobs=jobs, **{**changes, **c}) for c in group]
            for variant, group in EXTENSIONS[name].items()}


def load_extension(folder, name: str) -> dict:
    """{variant: {tau: Study}} of extension set ``name`` written by :func:`reproduce_extension` into ``folder``.

    Each file is read by :meth:`Study.load` (every array checked) and must hold the configuration its variant
    sets (:data:`EXTENSIONS`: a file copied into another variant's name is refused); one ValueError ``study file
    '<path>': <member>: <what is wrong>``."""
    check_choice("extension", name, tuple(EXTENSIONS))
    out = {}
    for variant, group in EXTENSIONS[name].items():
        out[variant] = {}
        for c in group:
            path = extension_path(folder, name, variant, c["tau"])
            if not path.is_file():
                fail("folder", f"must hold {name}/{path.name} (run `python -m lagpair reproduce --extension "
                               f"{name}`)", str(folder))
            study = Study.load(path)
            _check_variant(path, study.config, name, variant, c)
            out[variant][float(c["tau"])] = study
    return out


def _check_variant(path, config: StudyConfig, name: str, variant: str, changes: dict) -> None:
    """Refuse a study whose configuration lacks a field the extension variant sets (``changes``)."""
    for key, value in changes.items():
        found = getattr(config, key)
        if found != (tuple(value) if isinstance(value, (list, tuple)) else value):
            raise FileError("study file", path, f"meta: its configuration has {key} = {found!r}, the extension "
                                                f"{name}/{variant} sets {value!r} (a file of another variant?)")


def machine_speed() -> float:
    """``lagpair bench``'s ``learning_episode_us`` measured in a short slice (about a second): what a wall time is
    to be read beside, since machines here differ up to fivefold."""
    from lagpair.study.bench import learning_episodes
    from lagpair.model.params import ControlParams

    return learning_episodes({"min_time": 0.2, "repeat": 3}, ControlParams(tau=0.3))["learning"][0] * 1e6


def reproduce(scale: str = "book", out=None, cache=None, jobs: int = -1, scheduler=None, taus=TAU_GRID,
              progress: bool = False, command: str | None = None, measure_speed: bool = False,
              **changes) -> dict:
    """Run every study the chapters load at ``scale`` ("book" or "paper") and write them to ``out``.

    One set of tasks for the whole reproduction (:func:`lagpair.study.protocol.run_studies`): every learning run
    learns every tau of ``taus`` on one flow pass, and one validation pass per task serves every tau and the
    heuristics at the taus of chapter 4's grid without a study (:data:`HEURISTIC_TAUS`); the heuristics at the
    studies' taus are the studies' own (the same flows).  ``out`` (default ``book/data/<scale>``): the folder of the files;
    ``cache`` (default ``results/cache/<scale>``): the folder of finished tasks; ``changes``: StudyConfig
    fields to change (tests use few episodes).  Everything is checked before any computation (the folders
    writable, the cache of this configuration and code, the memory, the scheduler reachable).  Every file's
    provenance records the command's wall time summed over every run of it on this cache (:class:`WallClock`)
    and, with ``measure_speed``, the machine's speed measured when it started (:func:`machine_speed`).  Returns
    {"files": [...], "timings": {...}}.
    """
    check_choice("scale", scale, tuple(SCALES))
    out = Path(f"book/data/{scale}" if out is None else out)
    cache = Path(f"results/cache/{scale}" if cache is None else cache)
    taus = tuple(sorted({float(t) for t in taus}))
    configs = [SCALES[scale](tau=tau, jobs=jobs, **changes) for tau in taus]
    paths = {c.tau: check_output_path("out", study_path(out, c.tau), ".npz") for c in configs}
    heur_path = check_output_path("out", out / "heuristics.npz", ".npz")
    heur_config = SCALES[scale](jobs=jobs, **changes)
    record = provenance(command)  # once, when the command starts: the code every file of it comes from
    if measure_speed:
        record["learning_episode_us"] = round(machine_speed(), 2)
    with WallClock(cache) as clock:
        studies = run_studies(configs, cache=cache, scheduler=scheduler, progress=progress, record=record,
                              heuristic_taus=HEURISTIC_TAUS)
    record.update(wall_s=round(clock.total, 1), runs=len(clock.earlier) + 1, this_run_s=round(clock.elapsed, 1))
    files = []
    for c in configs:
        study: Study = studies[c.tau]
        study.provenance = dict(record)
        files.append(str(study.save(paths[c.tau])))
    files.append(str(_heuristic_file(heur_config, HEURISTIC_TAUS, studies, dict(record)).save(heur_path)))
    first = studies[configs[0].tau].timings
    timings = {"learning_s": round(first["learning_s"], 1), "validation_s": round(first["validation_s"], 1),
               "total_s": round(clock.elapsed, 1), "all_runs_s": round(clock.total, 1)}
    return {"scale": scale, "files": files, "cache": str(cache), "timings": timings}


def reproduce_extension(name: str, scale: str = "paper", out=None, cache=None, jobs: int = -1, scheduler=None,
                        progress: bool = False, command: str | None = None, measure_speed: bool = False,
                        **changes) -> dict:
    """Run extension set ``name`` (:data:`EXTENSIONS`) at ``scale`` and write its studies under ``out/<name>/``.

    Each variant runs as one set of tasks (:func:`lagpair.study.protocol.run_studies`) with its own cache folder
    ``cache/<name>/<variant>`` (default ``cache``: ``results/cache/<scale>``), resumable like :func:`reproduce`;
    every file records the provenance, the wall time of its variant summed over runs and, with
    ``measure_speed``, the machine's speed.  Returns {"files": [...], "timings": {variant: seconds}}.
    """
    variants = extension_configs(name, scale, jobs, **changes)
    out = Path(f"book/data/{scale}" if out is None else out)
    cache = Path(f"results/cache/{scale}" if cache is None else cache)
    paths = {v: [check_output_path("out", extension_path(out, name, v, c.tau), ".npz") for c in configs]
             for v, configs in variants.items()}
    record = provenance(command)
    if measure_speed:
        record["learning_episode_us"] = round(machine_speed(), 2)
    files, timings = [], {}
    for variant, configs in variants.items():
        folder = cache / name / variant
        with WallClock(folder) as clock:
            studies = run_studies(configs, cache=folder, scheduler=scheduler, progress=progress, record=record)
        rec = {**record, "wall_s": round(clock.total, 1), "runs": len(clock.earlier) + 1,
               "this_run_s": round(clock.elapsed, 1)}
        for c, path in zip(configs, paths[variant]):
            study = studies[c.tau]
            study.provenance = dict(rec)
            files.append(str(study.save(path)))
        timings[variant] = round(clock.elapsed, 1)
    return {"scale": scale, "extension": name, "files": files, "cache": str(cache), "timings": timings}
