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

Every check comes before the first task (the output paths, the memory of every
set of tasks, the scheduler, every cache's configuration and code), and the
machine-speed benchmark after every check.  Each run appends its start, each
finished task and its end to the cache's run log (:class:`RunLog`,
``CACHE/runs.jsonl``), so that a killed run is still counted with the time it
ran; with ``--no-timings`` the files hold no date, wall time, run count, speed
or path, and are the same bytes on every run, interrupted and resumed or not.

:func:`files_provenance` reads back how a folder of these files was made (command, wall time, machine,
speed, code, size), the provenance table of appendix A2.
"""
from __future__ import annotations

import json
import os
import re
import secrets
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lagpair import __version__
from lagpair.study.config import EXTENSIONS, HEURISTIC_TAUS, SCALES, TAU_GRID, StudyConfig
from lagpair._runtime.fileio import (ROUNDOFF, BadFile, Dim, FileError, WriteError, append_line, atomic_write,
                                     check_comoments, check_finite, check_increasing, check_output_path,
                                     check_range, open_regular, parse_json, read_npz,
                                     remove_stale_temporaries, write_npz)
from lagpair.study.result import FLOWS, Study
from lagpair.study.protocol import check_pass_memory, check_study_memory, provenance, run_studies, study_record
from lagpair.study.validation import HEURISTICS
from lagpair.control.stats import CoMoments
from lagpair._runtime.checks import DomainError, check_choice, fail
from lagpair._runtime.parallel import n_processes
from lagpair._runtime.tasks import TaskStore, connect
from lagpair._runtime.codeid import SOURCE_ROOT

__all__ = ["TAU_GRID", "HEURISTIC_TAUS", "EXTENSIONS", "PAPER_DATA", "HeuristicMoments", "load_study", "study_path", "extension_path",
           "extension_configs", "load_extension", "reproduce", "reproduce_extension", "RunLog", "RUN_LOG",
           "files_provenance", "portable_command"]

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

    Raises
    ------
    ValueError
        If there is no such file in ``folder``, or it is not a valid study file (naming the file).

    Examples
    --------
    >>> import lagpair as lp
    >>> study = lp.load_study(0.3)
    >>> study.tau, study.seeds, study.episodes
    (0.3, 100, 50000)
    """
    return Study.load(study_path(PAPER_DATA if folder is None else folder, tau))


_FOLDER_OPTIONS = {"--out": "OUT", "--cache": "CACHE"}


def portable_command(command: str) -> str:
    """The command recorded in a file's provenance as a reader can type it: the folders given to ``--out`` and
    ``--cache`` become OUT and CACHE (where the files were written and the finished tasks kept are the
    machine's, not part of how the result was made); every other word is kept."""
    if not isinstance(command, str):
        fail("command", "must be a string", type(command).__name__)
    words = command.split(" ")
    for k, word in enumerate(words[:-1]):
        if word in _FOLDER_OPTIONS:
            words[k + 1] = _FOLDER_OPTIONS[word]
    return " ".join(words)


def files_provenance(folder=None, tau: float = 0.3) -> dict:
    """How the files of ``folder`` (default :data:`PAPER_DATA`) were made: the provenance of appendix A2.

    Read from the provenance and timings that ``reproduce`` records in the study of ``tau`` (every study of
    one command holds the same provenance) and from the studies of :data:`TAU_GRID`.  Returns {"rows": [[what,
    text]] (the command and its run count, wall time with learning and validation, machine, speed, code, size
    of the files, distinct learned policies per tau), "values": {"total_min", "runs", "cores", "speed_us"
    (µs per learning episode), "learning_min", "validation_min", "size_mb"}}.  Files written with
    ``--no-timings`` hold no provenance to read: one ValueError naming ``folder``.
    """
    if not isinstance(tau, (int, float)) or float(tau) not in TAU_GRID:
        fail("tau", f"must be one of the grid {list(TAU_GRID)}", tau)
    folder = PAPER_DATA if folder is None else Path(folder)
    files = {t: Study.load(study_path(folder, t)) for t in TAU_GRID}
    st = files[float(tau)]
    p, t = st.provenance, st.timings
    keys = ("command", "runs", "wall_s", "machine", "learning_episode_us", "lagpair", "commit", "date")
    if any(k not in p for k in keys) or any(k not in t for k in ("learning_s", "validation_s")):
        fail("folder", "must hold studies written with timings (not --no-timings)", str(folder))
    m = p["machine"]
    size = sum(f.stat().st_size for f in folder.glob("*.npz"))
    distinct = ", ".join(f"{s.timings['distinct_policies']} ({t_grid:g})" for t_grid, s in files.items())
    rows = [["command", f"`{portable_command(p['command'])}` ({p['runs']} run(s))"],
            ["wall time", f"{p['wall_s'] / 60:.1f} min (learning {t['learning_s'] / 60:.1f}, "
                          f"validation {t['validation_s'] / 60:.1f})"],
            ["machine", f"{m['cores']} cores, {m['memory_GiB']} GiB, {m['platform']}"],
            ["learning_episode_us", f"{p['learning_episode_us']:.1f}"],
            ["code", f"lagpair {p['lagpair']}, commit {p['commit']}, {p['date']}"],
            ["files", f"{size / 1e6:.1f} MB"],
            ["distinct learned policies (tau)", distinct]]
    values = {"total_min": p["wall_s"] / 60, "runs": int(p["runs"]), "cores": int(m["cores"]),
              "speed_us": float(p["learning_episode_us"]), "learning_min": t["learning_s"] / 60,
              "validation_min": t["validation_s"] / 60, "size_mb": size / 1e6}
    return {"rows": rows, "values": values}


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

    def save(self, path, timings: bool = True) -> Path:
        """Write the moments to ``path`` (.npz), atomically; with ``timings=False`` without the provenance (the
        date, the machine, the wall time): the same moments then give the same bytes."""
        path = check_output_path("path", path, ".npz")
        meta = {"format": HEURISTICS_FORMAT, "lagpair": __version__, "config": self.config.to_dict(), "n": self.n,
                "provenance": self.provenance if timings else {}}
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


#: The account of the runs of a command on one cache folder (:class:`RunLog`), beside its tasks.
RUN_LOG = "runs.jsonl"
#: Largest run log read: a line per finished task, about a hundred kilobytes for a paper-scale command.
MAX_RUN_LOG_BYTES = 64 << 20
_EVENTS = ("start", "task", "end")


class RunLog:
    """The account of every run of a command on one cache folder: ``<cache>/runs.jsonl``, one JSON line per
    event, each appended in one write as it happens (:func:`lagpair._runtime.fileio.append_line`).

    A run appends its start (its provenance: the command, the code, the machine, the date and, if measured,
    its speed) before it computes anything, then one line per task it finished (its key and the seconds since
    its start), then its end.  A run killed at any point, by SIGKILL too, is counted with the time up to its
    last line; a line a kill cut short (the last, without its newline) is skipped.  The result files need not
    hold any of this: with ``--no-timings`` they are the same bytes on every run and every resume.

    Of each run, :meth:`account` takes the seconds it ran (its end, or its last line), split into learning
    (the learning time run_studies measured, or for a killed run up to its last finished learning task) and
    validation (the rest).
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        self.path = self.folder / RUN_LOG
        self.earlier = self._read()  # [{"s", "learning_s", "validation_s", "tasks"}] of every earlier run
        self.id = None
        self.t0 = None
        self.ended = None
        self._this = {"s": 0.0, "learning_s": None, "validation_s": None, "last_learning": 0.0, "validated": False,
                      "tasks": 0}

    # -- reading --------------------------------------------------------------
    def _refuse(self, reason: str):
        fail("cache", f"must hold a readable run log {RUN_LOG} ({' '.join(reason.split())[:160]}; delete that file "
                      "to restart the count of runs)", str(self.folder))

    def _read(self) -> list:
        if not os.path.lexists(self.path):
            return []
        try:
            with open_regular(self.path, "run log") as f:
                data = f.read(MAX_RUN_LOG_BYTES + 1)
        except FileError as err:
            self._refuse(err.reason)
        except OSError as err:
            self._refuse(f"cannot be read: {err.strerror or type(err).__name__}")
        if len(data) > MAX_RUN_LOG_BYTES:
            self._refuse(f"it is larger than the {MAX_RUN_LOG_BYTES} bytes read")
        lines = data.split(b"\n")[:-1]  # what follows the last newline is empty, or a line a kill cut short
        runs: dict = {}
        for number, raw in enumerate(lines, 1):
            try:
                entry = _log_entry(parse_json(raw.decode("utf-8")))
            except UnicodeDecodeError:
                self._refuse(f"line {number} is not UTF-8 text")
            except BadFile as err:
                self._refuse(f"line {number} {err}")
            run = runs.setdefault(entry["run"], {"s": 0.0, "learning_s": None, "validation_s": None,
                                                 "last_learning": 0.0, "validated": False, "tasks": 0})
            _add(run, entry)
        return [_seconds(run) for run in runs.values()]

    # -- appending ------------------------------------------------------------
    def _append(self, entry: dict) -> None:
        try:
            append_line(self.path, json.dumps(entry, sort_keys=True, allow_nan=False))
        except WriteError as err:
            fail("cache", f"must let its run log {RUN_LOG} be appended to ({err.strerror}): make it writable, or "
                          "pass another --cache", str(self.folder))

    @property
    def started(self) -> bool:
        return self.id is not None

    @property
    def elapsed(self) -> float:
        """Seconds since this run's start (0 before it), or up to its end once it ended (as logged)."""
        if self.ended is not None:
            return self.ended
        return 0.0 if self.t0 is None else time.perf_counter() - self.t0

    def start(self, record: dict) -> None:
        """Append this run's start, with ``record`` (its provenance): before any task is computed."""
        self.id = f"{os.getpid()}-{secrets.token_hex(6)}"
        self.t0 = time.perf_counter()
        self._append({"run": self.id, "event": "start", "t": 0.0, "provenance": record})

    def task(self, key: str) -> None:
        """Append that task ``key`` finished (a no-op before :meth:`start`)."""
        if self.started:
            entry = {"run": self.id, "event": "task", "key": key, "t": round(self.elapsed, 3)}
            self._append(entry)
            _add(self._this, entry)

    def end(self, status: str, learning_s: float | None = None, validation_s: float | None = None) -> None:
        """Append this run's end: ``status`` ("done" or "interrupted") and, when done, the learning and the
        validation times measured by run_studies."""
        if self.started:
            entry = {"run": self.id, "event": "end", "status": status, "t": round(self.elapsed, 3)}
            if learning_s is not None:
                entry.update(learning_s=round(learning_s, 3), validation_s=round(validation_s, 3))
            self._append(entry)
            _add(self._this, entry)
            self.ended = entry["t"]

    def account(self) -> dict:
        """The seconds of every run so far (this one included, up to now): {"runs": count, "wall_s": their
        sum, "learning_s", "validation_s": its split, "runs_s": [seconds of each run, in their order]}."""
        runs = self.earlier
        if self.started:
            runs = runs + [_seconds({**self._this, "s": max(self._this["s"], self.elapsed)})]
        return {"runs": len(runs), "wall_s": round(sum(r["s"] for r in runs), 1),
                "learning_s": round(sum(r["learning_s"] for r in runs), 1),
                "validation_s": round(sum(r["validation_s"] for r in runs), 1),
                "runs_s": [round(r["s"], 1) for r in runs]}


def _log_entry(entry) -> dict:
    """One line of a run log, checked (:class:`BadFile` naming what is wrong)."""
    if not isinstance(entry, dict):
        raise BadFile("is not a JSON object")
    if not isinstance(entry.get("run"), str) or not 0 < len(entry["run"]) <= 64:
        raise BadFile("must name its run (a string of at most 64 characters)")
    if entry.get("event") not in _EVENTS:
        raise BadFile(f"must have an event among {', '.join(_EVENTS)}, got {str(entry.get('event'))[:20]!r}")
    for name in ("t", "learning_s", "validation_s"):
        value = entry.get(name, 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1e9:
            raise BadFile(f"must have {name} in seconds, in [0, 1e9), got {str(value)[:20]}")
    if entry["event"] == "task" and not isinstance(entry.get("key"), str):
        raise BadFile("must name its task (a key)")
    return entry


def _add(run: dict, entry: dict) -> None:
    """Account ``entry`` (a checked line) to ``run``'s running figures."""
    run["s"] = max(run["s"], float(entry["t"]))
    if entry["event"] == "task":
        run["tasks"] += 1
        if entry["key"].startswith("learn"):
            run["last_learning"] = max(run["last_learning"], float(entry["t"]))
        else:
            run["validated"] = True
    elif entry["event"] == "end" and "learning_s" in entry:
        run["learning_s"], run["validation_s"] = float(entry["learning_s"]), float(entry["validation_s"])


def _seconds(run: dict) -> dict:
    """{"s", "learning_s", "validation_s", "tasks"} of a run's figures: the measured split of a run that ended,
    else learning up to its last learning task once it validated (all its time until then)."""
    if run["learning_s"] is not None:
        learning, validation = run["learning_s"], run["validation_s"]
    else:
        learning = run["last_learning"] if run["validated"] else run["s"]
        validation = run["s"] - learning
    return {"s": run["s"], "learning_s": learning, "validation_s": validation, "tasks": run["tasks"]}


class _LoggedStore(TaskStore):
    """A task store that appends to its run log each task it stores (:class:`RunLog`)."""

    log: RunLog | None = None

    def save(self, key: str, arrays: dict) -> None:
        super().save(key, arrays)
        if self.log is not None:
            self.log.task(key)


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


def load_extension(folder, name: str, missing: str = "refuse") -> dict:
    """{variant: {tau: Study}} of extension set ``name`` written by :func:`reproduce_extension` into ``folder``.

    Each file is read by :meth:`Study.load` (every array checked) and must hold the configuration its variant
    sets (:data:`EXTENSIONS`: a file copied into another variant's name is refused); one ValueError ``study file
    '<path>': <member>: <what is wrong>``.  ``missing``: what a variant's absent file does: "refuse" (a
    ValueError naming ``folder``) or "skip" (the variant is left out, or its tau; variants with no file at all
    are not in the result, so the result holds exactly the variants the folder holds, e.g. the replication
    seeds computed so far)."""
    check_choice("extension", name, tuple(EXTENSIONS))
    check_choice("missing", missing, ("refuse", "skip"))
    out = {}
    for variant, group in EXTENSIONS[name].items():
        found = {}
        for c in group:
            path = extension_path(folder, name, variant, c["tau"])
            if not path.is_file():
                if missing == "skip":
                    continue
                fail("folder", f"must hold {name}/{path.name} (run `python -m lagpair reproduce --extension "
                               f"{name}`)", str(folder))
            study = Study.load(path)
            _check_variant(path, study.config, name, variant, c)
            found[float(c["tau"])] = study
        if found or missing == "refuse":
            out[variant] = found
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


@dataclass
class _Run:
    """One set of tasks of a command (:func:`lagpair.study.protocol.run_studies`): its studies' configurations,
    its cache folder, the heuristic taus that join its validation pass, and what it is called in a refusal."""

    label: str
    configs: list
    folder: Path
    heuristic_taus: tuple = ()
    store: TaskStore | None = None
    log: RunLog | None = None

    def store_config(self) -> dict:
        """The record of its task store: that of :func:`lagpair.study.protocol.run_studies` (which checks it)."""
        taus = {c.tau for c in self.configs}
        extra = [float(t) for t in self.heuristic_taus if float(t) not in taus]
        return {**study_record(self.configs), **({"heuristic_taus": extra} if extra else {})}


def _check_memory(run: _Run, parameter: str, value) -> None:
    """Refuse ``run`` if its studies would not fit in memory, in the words of ``reproduce``'s own options."""
    try:
        for c in run.configs:
            check_study_memory(c)
        check_pass_memory(run.configs)
    except DomainError as err:
        found = re.search(r"memory limit of (?P<limit>[^(]+?) \(this needs (?P<need>[^;]+);", str(err))
        need = (f"{found['need']}, more than the memory limit of {found['limit']}" if found
                else " ".join(str(err).split()))
        c = run.configs[0]
        procs = n_processes(c.jobs, c.seeds)
        hint = ("pass fewer --jobs (each process holds one learning run), or use a machine with more memory"
                if procs > 1 else "use a machine with more memory")
        fail(parameter, f"{run.label} ({c.seeds} runs of {c.episodes} episodes, {len(c.betas)} betas, "
                        f"{len(run.configs)} taus) does not fit: it needs {need} (LAGPAIR_MEMORY_LIMIT sets the "
                        f"limit): {hint}", value)


def _prepare(runs: list, parameter: str, value, scheduler, out_folders, record: dict, measure_speed: bool):
    """Every check of a command before its first task, in this order: the memory of every set of tasks, the
    scheduler, every cache (existing folders first: configuration, code, task files) and its run log; then
    the stale temporaries of the output and cache folders removed and, last, the machine's speed measured
    into ``record``.  Returns the Dask client (None for local processes)."""
    for run in runs:
        _check_memory(run, parameter, value)
    client = connect(scheduler) if isinstance(scheduler, str) else scheduler  # unreachable: refused now
    try:
        for run in sorted(runs, key=lambda r: not (r.folder / "config.json").exists()):
            run.store = _LoggedStore(run.folder, run.store_config()).open()
            run.log = RunLog(run.folder)
    except BaseException:
        if client is not None and client is not scheduler:
            client.close()
        raise
    for folder in out_folders:
        remove_stale_temporaries(folder)
    for run in runs:
        if run.store.writable:
            remove_stale_temporaries(run.folder)
    if measure_speed:
        record["learning_episode_us"] = round(machine_speed(), 2)
    return client


def _compute(run: _Run, client, progress: bool, record: dict) -> dict:
    """Run the tasks of ``run`` (:func:`lagpair.study.protocol.run_studies`), its run log told of each: its
    start (unless the cache is read-only: then nothing can be computed, nor is anything written there), each
    finished task, its end."""
    if run.store.writable:
        run.log.start(record)
        run.store.log = run.log
    try:
        studies = run_studies(run.configs, cache=run.store, scheduler=client, progress=progress, record=record,
                              heuristic_taus=run.heuristic_taus)
    except BaseException:
        try:
            run.log.end("interrupted")
        except ValueError:  # the log itself refused: the error that stopped the run is the one to report
            pass
        raise
    measured = studies[run.configs[0].tau].timings
    run.log.end("done", measured["learning_s"], measured["validation_s"])
    return studies


def _account(run: _Run, record: dict, studies: dict) -> dict:
    """The provenance and timings of the files of ``run``: the wall time summed over every run of it on its cache
    (:meth:`RunLog.account`), not this run's alone."""
    account = run.log.account()
    rec = {**record, "wall_s": account["wall_s"], "runs": account["runs"], "this_run_s": round(run.log.elapsed, 1)}
    for c in run.configs:
        st = studies[c.tau]
        st.provenance = dict(rec)
        st.timings = {**st.timings, "learning_s": account["learning_s"], "validation_s": account["validation_s"],
                      "total_s": account["wall_s"], "runs": account["runs"], "runs_s": account["runs_s"],
                      "this_run_s": rec["this_run_s"]}
    return rec


def reproduce(scale: str = "book", out=None, cache=None, jobs: int = -1, scheduler=None, taus=None,
              progress: bool = False, command: str | None = None, measure_speed: bool = False,
              timings: bool = True, **changes) -> dict:
    """Run every study the chapters load at ``scale`` ("book" or "paper") and write them to ``out``.

    One set of tasks for the whole reproduction (:func:`lagpair.study.protocol.run_studies`): every learning run
    learns every tau of ``taus`` (default :data:`TAU_GRID`) on one flow pass, and one validation pass per task
    serves every tau and the heuristics at the taus of chapter 4's grid without a study (:data:`HEURISTIC_TAUS`);
    the heuristics at the studies' taus are the studies' own (the same flows).  ``out`` (default
    ``book/data/<scale>``): the folder of the files; ``cache`` (default ``results/cache/<scale>``): the folder
    of finished tasks; ``changes``: StudyConfig fields to change (tests use few episodes).

    Everything is checked before any computation (the output paths, the memory, the scheduler reachable, the
    cache of this configuration and code, its run log), and only then, with ``measure_speed``, is the machine's
    speed measured (:func:`machine_speed`).  Every run on the cache is counted in its run log (:class:`RunLog`),
    killed runs too.  With ``timings`` every file's provenance and timings hold the date, the machine, its speed
    and the wall time summed over every run of the command on this cache; without, the files hold none of
    that (nor the command, which may name absolute paths) and are the same bytes on every run, interrupted and
    resumed or not.  Returns {"files": [...], "timings": {...}}.
    """
    check_choice("scale", scale, tuple(SCALES))
    out = Path(f"book/data/{scale}" if out is None else out)
    cache = Path(f"results/cache/{scale}" if cache is None else cache)
    taus = tuple(sorted({float(t) for t in (TAU_GRID if taus is None else taus)}))
    configs = [SCALES[scale](tau=tau, jobs=jobs, **changes) for tau in taus]
    paths = {c.tau: check_output_path("out", study_path(out, c.tau), ".npz") for c in configs}
    heur_path = check_output_path("out", out / "heuristics.npz", ".npz")
    heur_config = SCALES[scale](jobs=jobs, **changes)
    run = _Run(f"scale {scale}", configs, cache, HEURISTIC_TAUS)
    record = provenance(command)  # once, when the command starts: the code every file of it comes from
    client = _prepare([run], "scale", scale, scheduler, [out], record, measure_speed)
    try:
        studies = _compute(run, client, progress, record)
    finally:
        if client is not None and client is not scheduler:
            client.close()
    rec = _account(run, record, studies)
    files = [str(studies[c.tau].save(paths[c.tau], timings=timings)) for c in configs]
    files.append(str(_heuristic_file(heur_config, HEURISTIC_TAUS, studies, rec).save(heur_path, timings=timings)))
    account = run.log.account()
    return {"scale": scale, "files": files, "cache": str(cache),
            "timings": {"learning_s": account["learning_s"], "validation_s": account["validation_s"],
                        "total_s": rec["this_run_s"], "all_runs_s": account["wall_s"], "runs": account["runs"]}}


def reproduce_extension(name: str, scale: str = "paper", out=None, cache=None, jobs: int = -1, scheduler=None,
                        progress: bool = False, command: str | None = None, measure_speed: bool = False,
                        timings: bool = True, variants=None, **changes) -> dict:
    """Run extension set ``name`` (:data:`EXTENSIONS`) at ``scale`` and write its studies under ``out/<name>/``.

    ``variants``: the names of the set's variants to run (default: all of them); ValueError naming
    ``variant`` for a name the set does not hold.
    Each variant runs as one set of tasks (:func:`lagpair.study.protocol.run_studies`) with its own cache folder
    ``cache/<name>/<variant>`` (default ``cache``: ``results/cache/<scale>``), resumable like :func:`reproduce`
    and with its own run log (:class:`RunLog`).  Every variant is checked -- its memory, its cache (configuration,
    code), its output paths -- before the first task of any, and the machine's speed (``measure_speed``) is
    measured after every check.  ``timings`` as for :func:`reproduce`: with it, every file records the
    provenance and the wall time of its variant summed over runs; without, the files are the same bytes on
    every run.  Returns {"files": [...], "timings": {variant: seconds of this run}}.
    """
    every_variant = extension_configs(name, scale, jobs, **changes)
    chosen = list(every_variant) if variants is None else [variants] if isinstance(variants, str) else list(variants)
    if not chosen:
        fail("variant", "must name at least one variant of the set", variants)
    variants = {check_choice("variant", v, tuple(every_variant)): every_variant[v] for v in chosen}
    out = Path(f"book/data/{scale}" if out is None else out)
    cache = Path(f"results/cache/{scale}" if cache is None else cache)
    paths = {v: [check_output_path("out", extension_path(out, name, v, c.tau), ".npz") for c in configs]
             for v, configs in variants.items()}
    runs = [_Run(f"variant {variant!r} of {name} at scale {scale}", configs, cache / name / variant)
            for variant, configs in variants.items()]
    record = provenance(command)
    client = _prepare(runs, "extension", name, scheduler, [out / name], record, measure_speed)
    files, seconds = [], {}
    try:
        for variant, run in zip(variants, runs):
            studies = _compute(run, client, progress, record)
            _account(run, record, studies)
            files += [str(studies[c.tau].save(path, timings=timings)) for c, path in zip(run.configs, paths[variant])]
            seconds[variant] = round(run.log.elapsed, 1)
    finally:
        if client is not None and client is not scheduler:
            client.close()
    return {"scale": scale, "extension": name, "files": files, "cache": str(cache), "timings": seconds}
