"""A study as a set of tasks: their on-disk store and where they run (serially, local processes, a Dask cluster).

A task is one call ``func(*args)`` whose result is a dict of NumPy arrays,
named by a key that says what it computes (``learn-0007``: learning run 7;
``selection-3fa2c1d0-002``: validation task 2 on the selection flows of the
policies whose digest starts 3fa2c1d0).  Every task draws its own seeded random
numbers from its key's configuration (:mod:`lagpair.sampling`), so a task's
result is the same bytes wherever it runs.

:class:`TaskStore` keeps the finished tasks of one study in a folder, one
``.npz`` per task (NumPy's own array format, read without unpickling), each
written atomically (:func:`lagpair.fileio.atomic_write`: a temporary file,
then a rename), next to ``config.json`` (the study's configuration).  A study
killed at any moment and started again with the same folder recomputes only
the tasks that are not in it.  Why not joblib's ``Memory`` or a zarr store:
the results must be written by the process that gathers them (Dask workers
on other machines need not share a disk with it), checked before any new
computation starts (a folder of another configuration, a truncated file), and
read without unpickling; one atomic ``.npz`` per task does all three with
nothing but NumPy.

:func:`run_tasks` runs the missing tasks and stores each as it completes:
serially (``jobs=1``), on local processes (``jobs`` > 1: joblib's loky
processes, results in completion order), or on an existing Dask cluster
(``scheduler="tcp://host:8786"``, :mod:`dask.distributed`).  Completion order
never matters: the caller combines task results in key order.
"""
from __future__ import annotations

import json
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .fileio import atomic_write, write_npz
from .parallel import n_processes
from .validation import fail

__all__ = ["STORE_FORMAT", "TaskStore", "open_store", "connect", "run_tasks"]

#: Version of the layout of a task folder (config.json and tasks/*.npz).
STORE_FORMAT = 1
#: Configuration fields that do not change any number (how the work is spread): ignored when a folder is reused.
NEUTRAL_FIELDS = ("jobs",)


class TaskStore:
    """The finished tasks of one study: ``folder/config.json`` and ``folder/tasks/<key>.npz``.

    ``config``: a JSON-ready dict describing everything the numbers depend on.
    :meth:`open` creates the folder or checks that an existing one holds this
    configuration and only readable task files; it raises one ValueError
    naming the problem before anything is computed.
    """

    def __init__(self, folder, config: dict):
        self.folder = Path(folder)
        self.config = _without_neutral(config)
        self.tasks = self.folder / "tasks"
        self._keys: set[str] = set()

    # -- opening and checking ---------------------------------------------------
    def open(self) -> "TaskStore":
        """Create the folder, or check an existing one (configuration, every task file); returns self."""
        if self.folder.exists() and not self.folder.is_dir():
            fail("cache", "must be a folder (or a new path)", str(self.folder))
        meta = self.folder / "config.json"
        record = {"format": STORE_FORMAT, "config": self.config}
        if meta.exists():
            try:
                found = json.loads(meta.read_text())
            except (OSError, ValueError) as err:
                fail("cache", f"must hold a readable config.json ({type(err).__name__}; delete the folder "
                              "to start again)", str(self.folder))
            if found != record:
                fail("cache", "holds the tasks of another configuration (it differs in "
                              f"{_differences(found, record)}): use another folder, or delete this one",
                     str(self.folder))
        else:
            try:
                self.tasks.mkdir(parents=True, exist_ok=True)
                atomic_write(meta, lambda f: f.write(json.dumps(record, indent=1, sort_keys=True).encode()))
            except OSError as err:
                fail("cache", f"must be a folder where files can be written ({err.strerror})", str(self.folder))
        self.tasks.mkdir(exist_ok=True)
        for stale in self.tasks.glob(".*.tmp"):  # a write cut by a kill: never a result, the task is redone
            stale.unlink(missing_ok=True)
        self._keys = set()
        for path in sorted(self.tasks.glob("*.npz")):
            self._read(path)  # a truncated or corrupt file is reported now, not after hours of work
            self._keys.add(path.stem)
        return self

    # -- tasks ------------------------------------------------------------------
    def path(self, key: str) -> Path:
        return self.tasks / f"{key}.npz"

    def __contains__(self, key: str) -> bool:
        return key in self._keys

    def save(self, key: str, arrays: dict) -> None:
        """Store the result of task ``key`` (a dict of arrays), atomically."""
        atomic_write(self.path(key), lambda f: write_npz(f, arrays))
        self._keys.add(key)

    def load(self, key: str) -> dict:
        """The arrays of task ``key`` (also ``store[key]``, as for a dict store)."""
        return self._read(self.path(key))

    __getitem__ = load

    def _read(self, path: Path) -> dict:
        try:
            with np.load(path, allow_pickle=False) as data:
                return {k: data[k] for k in data.files}
        except (OSError, EOFError, ValueError, KeyError, TypeError, zipfile.BadZipFile, zlib.error) as err:
            fail("cache", f"holds an unreadable task file {path.name} (truncated or corrupt: "
                          f"{type(err).__name__}); delete that file and run again to recompute that task",
                 str(self.folder))


def _without_neutral(config):
    """``config`` without the fields of NEUTRAL_FIELDS, at any depth."""
    if isinstance(config, dict):
        return {k: _without_neutral(v) for k, v in config.items() if k not in NEUTRAL_FIELDS}
    return config


def _flat(d, prefix=""):
    out = {}
    for k, v in (d.items() if isinstance(d, dict) else ()):
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _differences(found, expected) -> str:
    if not isinstance(found, dict) or found.get("format") != expected["format"]:
        return f"format: {found.get('format') if isinstance(found, dict) else found!r} instead of {expected['format']!r}"
    a, b = _flat(found.get("config") or {}), _flat(expected["config"])
    names = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    return ", ".join(f"{k}: {a.get(k)!r} instead of {b.get(k)!r}" for k in names[:4]) or "its layout"


def open_store(cache, config: dict) -> "TaskStore | dict":
    """The store of a computation of configuration ``config``: a dict (in memory) if ``cache`` is None, else the
    folder ``cache`` opened and checked (:meth:`TaskStore.open`); an already opened TaskStore must be of
    ``config`` (so a caller may check every folder before computing anything and pass the stores on)."""
    if cache is None:
        return {}
    if isinstance(cache, TaskStore):
        expected = _without_neutral(config)
        if cache.config != expected:
            found, wanted = ({"format": STORE_FORMAT, "config": c} for c in (cache.config, expected))
            fail("cache", f"holds the tasks of another configuration (it differs in {_differences(found, wanted)})",
                 str(cache.folder))
        return cache
    return TaskStore(cache, config).open()


# -- where tasks run ------------------------------------------------------------
def connect(scheduler: str, timeout: float = 10.0):
    """A :class:`distributed.Client` of the Dask scheduler at ``scheduler``; one ValueError if unreachable."""
    if not isinstance(scheduler, str) or not scheduler:
        fail("scheduler", "must be the address of a Dask scheduler, e.g. tcp://127.0.0.1:8786", scheduler)
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - distributed is a pinned requirement
        fail("scheduler", "needs the package distributed (pip install distributed)", scheduler)
    try:
        return Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        fail("scheduler", f"must be a reachable Dask scheduler ({type(err).__name__}: "
                          f"{' '.join(str(err).split())[:100]})", scheduler)


def _call(key, func, args):
    return key, func(*args)


def run_tasks(func, tasks: dict, store: TaskStore | dict, jobs: int | None = 1, scheduler=None,
              progress: str | None = None) -> None:
    """Run ``func(*tasks[key])`` for every key not yet in ``store``, storing each result as it completes.

    ``store``: a :class:`TaskStore` (results on disk) or a dict (in memory).
    ``scheduler``: a Dask scheduler address or :class:`distributed.Client`
    (then ``jobs`` is ignored); otherwise ``jobs`` local processes.  With
    ``progress`` (a description) a tqdm bar counts the finished tasks; ``progress`` may also be a bar
    (anything with ``update``) that several calls share, left open.
    """
    todo = [k for k in sorted(tasks) if k not in store]
    bar, own_bar = None, False
    if progress is not None and hasattr(progress, "update"):  # a bar shared by several calls (a task graph)
        bar = progress
        bar.update(len(tasks) - len(todo))
    if not todo:
        return
    if progress and bar is None:
        from tqdm.auto import tqdm

        bar, own_bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=progress, unit="task"), True

    def put(key, result):
        if isinstance(store, TaskStore):
            store.save(key, result)
        else:
            store[key] = result
        if bar is not None:
            bar.update(1)

    try:
        if scheduler is not None:
            _run_dask(func, tasks, todo, scheduler, put)
        elif n_processes(jobs, len(todo)) == 1:
            for key in todo:
                put(key, func(*tasks[key]))
        else:
            from joblib import Parallel, delayed

            par = Parallel(n_jobs=n_processes(jobs, len(todo)), return_as="generator_unordered")
            for key, result in par(delayed(_call)(key, func, tasks[key]) for key in todo):
                put(key, result)
    finally:
        if own_bar:
            bar.close()


def _run_dask(func, tasks, todo, scheduler, put):
    from distributed import Client, as_completed

    client = scheduler if isinstance(scheduler, Client) else connect(scheduler)
    try:
        futures = [client.submit(_call, key, func, tasks[key], key=f"lagpair-{key}-{os.getpid()}", pure=False)
                   for key in todo]
        for future in as_completed(futures, loop=client.loop):
            key, result = future.result()
            put(key, result)
            future.release()
    finally:
        if client is not scheduler:
            client.close()
