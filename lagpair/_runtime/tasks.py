"""A study as a set of tasks: their on-disk store and where they run (serially, local processes, a Dask cluster).

A task is one call ``func(*args)`` whose result is an object with ``to_arrays()`` (a dataclass whose
arrays are its task file; a plain dict of arrays also serves), named by a key that says what it computes
(``learn-0007``: learning run 7;
``selection-3fa2c1d0-002``: validation task 2 on the selection flows of the
policies whose digest starts 3fa2c1d0).  Every task draws its own seeded random
numbers from its key's configuration (:mod:`lagpair.model.sampling`), so a task's
result is the same bytes wherever it runs.

:class:`TaskStore` keeps the finished tasks of one study in a folder, one
``.npz`` per task (NumPy's own array format, read without unpickling), each
written atomically (:func:`lagpair._runtime.fileio.atomic_write`: a temporary file,
then a rename), next to ``config.json`` (the study's configuration).  A study
killed at any moment and started again with the same folder recomputes only
the tasks that are not in it.  Why not joblib's ``Memory`` or a zarr store:
the results must be written by the process that gathers them (Dask workers
on other machines need not share a disk with it), checked before any new
computation starts (a folder of another configuration, a truncated file), and
read without unpickling; one atomic ``.npz`` per task does all three with
nothing but NumPy.

Each task file records the digest of its arrays (:func:`arrays_digest`: an edited
value is refused), its key, the digest of its folder's
``config.json`` (:func:`store_digest`), so that a file copied from another
study's cache is refused by name, and the code digest of the process that
computed it; ``config.json`` records the code that computed the tasks
(:func:`lagpair._runtime.codeid.identity`), so that a cache is resumed only by
the same code.  Every task returns, with its result, the code digest
(:func:`lagpair._runtime.codeid.code_digest`) of the process that ran it, and a
result of other code -- a Dask worker that joined after the check of
:func:`connect`, a local process started after the sources changed -- is refused
by the worker's name before it is stored.  A task file is read through
:func:`lagpair._runtime.fileio.read_npz` with the schema of its task
(:class:`TaskFile`: every array's name, dtype and shape checked from its header
before anything is decompressed, then its values), every failure one line naming
the file.  Every entry of the folder is checked to be a
regular file (or the ``tasks`` folder) before it is opened.  Two processes may
share a folder: each writes its own temporaries (named by process and host,
:func:`lagpair._runtime.fileio.atomic_write`) and removes only those of processes that
are gone; a task both compute is the same bytes, renamed atomically.

:func:`run_tasks` runs the missing tasks and stores each as it completes:
serially (``jobs=1``), on local processes (``jobs`` > 1: joblib's loky
processes, results in completion order), or on an existing Dask cluster
(``scheduler="tcp://host:8786"``, :mod:`dask.distributed`).  Completion order
never matters: the caller combines task results in key order.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import stat
import tempfile
from pathlib import Path

import numpy as np

from lagpair._runtime.codeid import code_digest, identity, worker_identity
from dataclasses import dataclass
from typing import Any, Callable

from lagpair._runtime.fileio import BadFile, FileError, atomic_write, is_stale_temporary, read_json, read_npz, \
    write_npz
from lagpair._runtime.parallel import n_processes
from lagpair._runtime.checks import fail

__all__ = ["STORE_FORMAT", "TaskFile", "TaskStore", "open_store", "store_digest", "arrays_digest", "check_address",
           "connect", "check_workers", "run_tasks"]

#: Version of the layout of a task folder (config.json with the code's identity; tasks/*.npz with their key and
#: the code digest of the process that computed them).
STORE_FORMAT = 3
#: The kinds of the arrays a task file may hold (numbers only: never objects).
TASK_KINDS = "biuf"
#: Configuration fields that do not change any number (how the work is spread): ignored when a folder is reused.
NEUTRAL_FIELDS = ("jobs",)


@dataclass(frozen=True)
class TaskFile:
    """How the file of one task is read back: ``schema`` the arrays it holds (the schema of
    :func:`lagpair._runtime.fileio.read_npz`: {name: (shape, dtype kinds)}, checked from the headers before
    anything is decompressed), ``build`` the function that checks their values (raising
    :class:`~lagpair._runtime.fileio.BadFile` naming the array) and returns the task's result, ``max_bytes``
    a bound on the arrays' total size (None: the memory limit)."""

    schema: dict
    build: Callable[[dict], Any]
    max_bytes: int | None = None


#: The file of a task of a store that knows nothing of its tasks: any arrays of numbers, read as a dict.
ANY_TASK = TaskFile({"*": (None, TASK_KINDS)}, dict)


class _Foreign(Exception):
    """A task file whose record names another key, study or code (raised inside the read, reported by name)."""


class TaskStore:
    """The finished tasks of one study: ``folder/config.json`` and ``folder/tasks/<key>.npz``.

    ``config``: a JSON-ready dict describing everything the numbers depend on; ``files``: the
    :class:`TaskFile` of a key (None for a key that is no task of this study, whose file is then refused by
    name), or None for :data:`ANY_TASK`.  :meth:`open` creates the folder or checks that an existing one holds this
    configuration, computed by this code, and only readable task files of it;
    it raises one ValueError naming the problem before anything is computed.
    """

    def __init__(self, folder, config: dict, files: Callable[[str], TaskFile | None] | None = None):
        self.folder = Path(folder)
        self.files = files
        self.config = _without_neutral(config)
        self.tasks = self.folder / "tasks"
        self.record = {"format": STORE_FORMAT, "config": self.config, "code": identity()}
        self.digest = store_digest(self.record)
        self.writable = True
        self._keys: set[str] = set()

    # -- opening and checking ---------------------------------------------------
    def open(self) -> "TaskStore":
        """Create the folder, or check an existing one (configuration, code, every entry); returns self."""
        if _kind(self.folder) not in (None, "folder"):
            fail("cache", "must be a folder (or a new path)", str(self.folder))
        meta = self.folder / "config.json"
        if _kind(meta) is None:
            self._create(meta)
        else:
            self._check_record(meta)
        kind = _kind(self.tasks)
        if kind not in (None, "folder"):
            fail("cache", f"must hold a folder 'tasks', not a {kind} (delete it to start again)", str(self.folder))
        try:
            self.tasks.mkdir(exist_ok=True)
        except OSError as err:
            fail("cache", f"must be a folder where files can be written ({err.strerror})", str(self.folder))
        self.writable = _can_write(self.tasks)
        self._keys = set()
        for entry in sorted(os.scandir(self.tasks), key=lambda e: e.name):
            self._check_entry(entry)
        return self

    def _create(self, meta: Path) -> None:
        try:
            self.tasks.mkdir(parents=True, exist_ok=True)
            atomic_write(meta, lambda f: f.write(json.dumps(self.record, indent=1, sort_keys=True).encode()))
        except OSError as err:
            fail("cache", f"must be a folder where files can be written ({err.strerror})", str(self.folder))

    def _check_record(self, meta: Path) -> None:
        """Refuse a config.json that is not a regular file, unreadable, of another configuration or code."""
        kind = _kind(meta)
        if kind != "file":
            fail("cache", f"must hold config.json as a regular file, not a {kind} (delete the folder to start "
                          "again)", str(self.folder))
        try:
            found = read_json(meta, "config.json")
        except FileError as err:
            fail("cache", f"must hold a readable config.json ({err.reason}; delete the folder to start again)",
                 str(self.folder))
        expected = {"format": STORE_FORMAT, "config": self.config}
        if not isinstance(found, dict) or {k: found.get(k) for k in expected} != expected:
            fail("cache", "holds the tasks of another configuration (it differs in "
                          f"{_differences(found, expected)}): use another folder, or delete this one",
                 str(self.folder))
        code = found.get("code") if isinstance(found.get("code"), dict) else {}
        if code.get("digest") != code_digest():
            fail("cache", f"holds tasks computed by other code (lagpair {code.get('lagpair')!r}, code digest "
                          f"{str(code.get('digest'))[:16]}; this is lagpair {self.record['code']['lagpair']!r}, code "
                          f"digest {code_digest()[:16]}): delete the folder or pass another --cache to start a fresh "
                          "cache", str(self.folder))

    def _check_entry(self, entry) -> None:
        """A task file read and checked, a stale temporary removed; anything that is not a regular file refused
        by name, without opening it (a FIFO would block the opening)."""
        try:
            mode = entry.stat(follow_symlinks=False).st_mode
        except OSError as err:
            fail("cache", f"holds tasks/{entry.name} that cannot be examined ({err.strerror})", str(self.folder))
        if not stat.S_ISREG(mode):
            fail("cache", f"holds tasks/{entry.name}, a {_mode_kind(mode)}, where only task files belong: remove "
                          "it", str(self.folder))
        if entry.name.endswith(".tmp"):
            if self.writable and is_stale_temporary(entry.name):  # cut by a kill: never a result
                Path(entry.path).unlink(missing_ok=True)
        elif entry.name.endswith(".npz"):
            self._read(Path(entry.path))  # a truncated or corrupt file is reported now, not after hours of work
            self._keys.add(entry.name[:-4])

    # -- tasks ------------------------------------------------------------------
    def path(self, key: str) -> Path:
        return self.tasks / f"{key}.npz"

    def __contains__(self, key: str) -> bool:
        return key in self._keys

    def save(self, key: str, result) -> None:
        """Store the result of task ``key`` (an object with ``to_arrays()``, or a dict of arrays), computed by
        this code, with its key, the store's digest and the code digest, atomically."""
        arrays = _arrays_of(result)
        if "meta" in arrays:
            fail("task result", "must not hold an array named 'meta' (the task file's record)", key)
        meta = np.array(json.dumps({"key": key, "store": self.digest, "code": code_digest(),
                                    "arrays": arrays_digest(arrays)}))
        atomic_write(self.path(key), lambda f: write_npz(f, {"meta": meta, **arrays}))
        self._keys.add(key)

    def load(self, key: str):
        """The result of task ``key`` (also ``store[key]``, as for a dict store): its file read and checked,
        built by its :class:`TaskFile`."""
        return self._read(self.path(key))

    __getitem__ = load

    def _read(self, path: Path):
        """The result in the task file ``path``, every array checked (names, dtypes and shapes from the headers,
        then the values); one ValueError naming the file for anything else."""
        task = ANY_TASK if self.files is None else self.files(path.stem)
        if task is None:
            fail("cache", f"holds {path.name}, the file of no task of this study (a task of another version or "
                          "configuration?): delete that file", str(self.folder))

        def schema(meta):
            if meta.get("key") != path.stem or meta.get("store") != self.digest:
                raise _Foreign(f"a task file of another study: {path.name} records the key "
                               f"{str(meta.get('key'))[:40]!r} and the configuration digest "
                               f"{str(meta.get('store'))[:16]}, this folder's is {self.digest[:16]} (copied from "
                               "another cache?)")
            if meta.get("code") != code_digest():
                raise _Foreign(f"a task file computed by other code: {path.name} records the code digest "
                               f"{str(meta.get('code'))[:16]}, this is {code_digest()[:16]}")
            return task.schema

        try:
            arrays = read_npz(path, schema, what="task file", max_bytes=task.max_bytes)
        except _Foreign as err:
            fail("cache", f"holds {err}; delete that file and run again to recompute that task", str(self.folder))
        except FileError as err:
            fail("cache", f"holds an unreadable task file {path.name} (truncated or corrupt, or not the arrays of "
                          f"this task: {err.reason}); delete that file and run again to recompute that task",
                 str(self.folder))
        meta = arrays.pop("meta")
        try:
            result = task.build(arrays)
            if meta.get("arrays") != arrays_digest(arrays):
                raise BadFile(f"its arrays are not those it was written with (digest {arrays_digest(arrays)[:16]}, "
                              f"it records {str(meta.get('arrays'))[:16]}: edited?)")
        except BadFile as err:
            fail("cache", f"holds a task file {path.name} whose values are wrong ({err}); delete that file and "
                          "run again to recompute that task", str(self.folder))
        return result


def _arrays_of(result) -> dict:
    """The arrays of a task's result: ``result.to_arrays()``, or the dict itself."""
    return result.to_arrays() if hasattr(result, "to_arrays") else dict(result)


def arrays_digest(arrays: dict) -> str:
    """SHA-256 (hex) of a task's arrays: each name, dtype, shape and bytes, in the order of the names."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        arr = np.ascontiguousarray(arrays[name])
        h.update(f"{name}\0{arr.dtype.str}\0{arr.shape}\0".encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def store_digest(record: dict) -> str:
    """SHA-256 (hex) of a folder's configuration record: its format, configuration and code digest (not the
    commit, which names the same code in other words)."""
    code = record.get("code") if isinstance(record.get("code"), dict) else {}
    text = json.dumps({"format": record.get("format"), "config": record.get("config"), "code": code.get("digest")},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _mode_kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "folder"), (stat.S_ISLNK, "symbolic link"), (stat.S_ISFIFO, "FIFO"),
                       (stat.S_ISSOCK, "socket"), (stat.S_ISCHR, "device"), (stat.S_ISBLK, "device"),
                       (stat.S_ISREG, "file")):
        if test(mode):
            return name
    return "special file"


def _kind(path: Path) -> str | None:
    """What ``path`` is, without opening it: None (nothing), "file", "folder", "symbolic link loop", a FIFO...
    (a symbolic link is followed, a loop or a dangling link named)."""
    try:
        return _mode_kind(os.stat(path).st_mode)
    except FileNotFoundError:
        return "dangling symbolic link" if os.path.islink(path) else None
    except OSError as err:
        return f"path the system refuses ({err.strerror})"


def _can_write(folder: Path) -> bool:
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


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


def open_store(cache, config: dict, files: Callable[[str], TaskFile | None] | None = None) -> "TaskStore | dict":
    """The store of a computation of configuration ``config``: a dict (in memory) if ``cache`` is None, else the
    folder ``cache`` opened and checked (:meth:`TaskStore.open`, every task file read with its :class:`TaskFile`,
    ``files``); an already opened TaskStore must be of ``config`` (so a caller may check every folder before
    computing anything and pass the stores on), and is checked again with ``files`` if it was opened without."""
    if cache is None:
        return {}
    if isinstance(cache, TaskStore):
        expected = _without_neutral(config)
        if cache.config != expected:
            found, wanted = ({"format": STORE_FORMAT, "config": c} for c in (cache.config, expected))
            fail("cache", f"holds the tasks of another configuration (it differs in {_differences(found, wanted)})",
                 str(cache.folder))
        if files is not None and cache.files is not files:
            cache.files = files
            cache.open()
        return cache
    return TaskStore(cache, config, files).open()


# -- where tasks run ------------------------------------------------------------
#: Seconds a scheduler may take to answer: Dask retries the connection for half of it (a scheduler that is
#: still starting), its answer must come within the whole; then as long for the client's own connection.
CONNECT_TIMEOUT = 10.0
#: Seconds to wait for a scheduler without workers to get one before it is refused.
WORKER_WAIT = 30.0
#: The one line that names what a --scheduler needs when the cluster extra is not installed.
CLUSTER_EXTRA = "needs the cluster extra, the packages dask and distributed (pip install 'lagpair[cluster]')"
_ADDRESS = re.compile(r"(?:(?P<protocol>tcp|tls)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]{1,5})")
_ADDRESS_FORM = "must be the address of a Dask scheduler, tcp://HOST:PORT (or tls://HOST:PORT)"


def check_address(scheduler) -> tuple:
    """(protocol, host, port) of the scheduler address ``scheduler``; DomainError at once for anything else."""
    m = _ADDRESS.fullmatch(scheduler) if isinstance(scheduler, str) else None
    if m is None or not 1 <= int(m["port"]) <= 65535:
        fail("scheduler", _ADDRESS_FORM, scheduler)
    return m["protocol"] or "tcp", m["host"].strip("[]"), int(m["port"])


def _identity(scheduler: str, timeout: float):
    """What the Dask server at ``scheduler`` says it is: the answer to ``identity``, the call every Dask server
    (scheduler, worker, nanny) answers, asked with Dask's own :class:`distributed.core.rpc` and the security
    settings a :class:`distributed.Client` uses.  Dask retries the connection for ``timeout / 2``; the whole
    exchange is bounded by ``timeout`` (Dask's handshake alone waits for a silent listener without a bound)."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from distributed.core import rpc
    from distributed.security import Security

    async def ask():
        server = rpc(scheduler, timeout=timeout / 2, connection_args=Security().get_connection_args("client"))
        try:
            return await server.identity()
        finally:
            await server.close_rpc()

    async def bounded():
        return await asyncio.wait_for(ask(), timeout)

    # an event loop of its own, in a thread of its own: the caller may be running one (a notebook's kernel)
    with ThreadPoolExecutor(1, thread_name_prefix="lagpair-connect") as pool:
        return pool.submit(asyncio.run, bounded()).result()


def _one_line(err: BaseException) -> str:
    """``Type: message`` of an exception on one line (at most 160 characters), with the system's reason
    (``strerror``: "Connection refused", ...) of the first exception in its chain that has one."""
    text, seen, cause = f"{type(err).__name__}: {err}", set(), err
    while cause is not None and id(cause) not in seen:
        seen.add(id(cause))
        if getattr(cause, "strerror", None):
            if cause is not err:
                text += f" ({cause.strerror})"
            break
        cause = cause.__cause__ or cause.__context__
    return " ".join(text.split())[:160]


def connect(scheduler: str, timeout: float = CONNECT_TIMEOUT, wait: float = WORKER_WAIT):
    """A :class:`distributed.Client` of the Dask scheduler at ``scheduler`` with at least one worker, every
    worker running this code (:func:`check_workers`); one ValueError naming ``scheduler`` for a malformed
    address, no cluster extra, nothing listening, a listener that is not Dask (within ``timeout``), a Dask
    worker or nanny given for its scheduler, no worker (within ``wait``), other code.  A refused scheduler
    leaves no client behind."""
    check_address(scheduler)
    try:
        from distributed import Client
        from distributed.comm import CommClosedError
    except ImportError:
        fail("scheduler", CLUSTER_EXTRA, scheduler)
    try:
        found = _identity(scheduler, timeout)
    except TimeoutError:  # asyncio's bound (Dask's own connection timeout is an OSError, below)
        fail("scheduler", f"must be a Dask scheduler (the listener there said nothing Dask-like within "
                          f"{timeout:g} s)", scheduler)
    except CommClosedError:
        fail("scheduler", "must be a Dask scheduler (the listener there closed the connection)", scheduler)
    except OSError as err:
        fail("scheduler", f"must be a reachable Dask scheduler ({_one_line(err)})", scheduler)
    except Exception:  # bytes that are not Dask's: any error of its decoders
        fail("scheduler", "must be a Dask scheduler (the listener there answered something else)", scheduler)
    kind = found.get("type") if isinstance(found, dict) else None
    if not isinstance(kind, str) or not kind:
        fail("scheduler", "must be a Dask scheduler (the listener there answered something else)", scheduler)
    if kind != "Scheduler":  # a Worker (which knows its scheduler), a Nanny, ...
        of = found.get("scheduler")
        hint = f": pass its scheduler, {of}" if isinstance(of, str) and of else ""
        fail("scheduler", f"must be a Dask scheduler, not a Dask {kind.lower()[:40]}{hint}", scheduler)
    try:
        # Dask closes a client whose connection fails (OSError, or ImportError for a refused version)
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except Exception as err:
        fail("scheduler", f"must be a reachable Dask scheduler ({_one_line(err)})", scheduler)
    try:
        try:
            client.wait_for_workers(1, timeout=wait)
        except (TimeoutError, OSError):
            fail("scheduler", f"must have a worker (none joined within {wait:g} s): start one with "
                              f"`dask worker {scheduler}`", scheduler)
        check_workers(client)
    except BaseException:
        client.close()
        raise
    return client


def check_workers(client) -> None:
    """Refuse a cluster with a worker whose lagpair code digest, NumPy or numba version is not the client's,
    naming the worker (:func:`lagpair._runtime.codeid.worker_identity`)."""
    address = str(getattr(client.scheduler, "address", client))
    try:
        found = client.run(worker_identity)
    except Exception as err:  # a worker without lagpair: ModuleNotFoundError, raised there
        fail("scheduler", f"must have workers that can import lagpair ({type(err).__name__}: "
                          f"{' '.join(str(err).split())[:100]})", address)
    mine = worker_identity()
    for worker, theirs in sorted(found.items()):
        differ = [f"{k} {theirs.get(k)!s:.16} instead of {v:.16}" for k, v in mine.items() if theirs.get(k) != v]
        if differ:
            fail("scheduler", f"must have workers running this code, but worker {worker} has "
                              f"{', '.join(differ)} (install the same lagpair there, or start another cluster)",
                 address)


def _worker_address() -> str | None:
    """The address of the Dask worker running this task (None outside a Dask worker)."""
    import sys

    distributed = sys.modules.get("distributed")  # a Dask worker has imported it; a local process need not
    if distributed is None:
        return None
    try:
        return str(distributed.get_worker().address)
    except ValueError:  # not in a worker
        return None


def _call(key, func, args):
    """Task ``key`` run where it is sent: (key, the code digest of *this* process, the address of the Dask worker
    it runs on or None, the result), so that the client can refuse a result of other code before storing it."""
    result = func(*args)
    return key, code_digest(), _worker_address(), result


def _check_result(key: str, digest: str, where: str | None, scheduler) -> None:
    """Refuse the result of task ``key`` if the process that computed it (``where``: a Dask worker's address,
    None for a local process) runs other code than this one (its code digest ``digest``)."""
    mine = code_digest()
    if digest == mine:
        return
    if where is None:
        fail("jobs", f"must run this code, but a local process computed task {key} with code digest "
                     f"{str(digest)[:16]} instead of {mine[:16]} (the package's files changed while the study ran?); "
                     "nothing it computed was stored", key)
    fail("scheduler", f"must have workers running this code, but worker {where} computed task {key} with code "
                      f"digest {str(digest)[:16]} instead of {mine[:16]} (it joined after the check; install the same "
                      "lagpair there, or start another cluster); nothing it computed was stored",
         str(getattr(getattr(scheduler, "scheduler", None), "address", scheduler)))


def run_tasks(func, tasks: dict, store: TaskStore | dict, jobs: int | None = 1, scheduler=None,
              progress: str | None = None) -> None:
    """Run ``func(*tasks[key])`` for every key not yet in ``store``, storing each result as it completes.

    ``store``: a :class:`TaskStore` (results on disk) or a dict (in memory).  Every result comes back with the
    code digest of the process that computed it, and one of other code is refused (one ValueError naming the
    worker) before it is stored.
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
    if isinstance(store, TaskStore) and not store.writable:
        fail("cache", f"is read-only and lacks {len(todo)} of its {len(tasks)} tasks ({todo[0]}, ...): make it "
                      "writable, or pass another --cache", str(store.folder))
    if progress and bar is None:
        from tqdm.auto import tqdm

        bar, own_bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=progress, unit="task"), True

    def put(key, digest, where, result):
        _check_result(key, digest, where, scheduler)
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
                put(*_call(key, func, tasks[key]))
        else:
            from joblib import Parallel, delayed

            par = Parallel(n_jobs=n_processes(jobs, len(todo)), return_as="generator_unordered")
            for outcome in par(delayed(_call)(key, func, tasks[key]) for key in todo):
                put(*outcome)
    finally:
        if own_bar:
            bar.close()


def _run_dask(func, tasks, todo, scheduler, put):
    from distributed import Client, as_completed

    client = scheduler if isinstance(scheduler, Client) else connect(scheduler)
    try:
        if client is scheduler:
            check_workers(client)  # before any task is sent
        futures = [client.submit(_call, key, func, tasks[key], key=f"lagpair-{key}-{os.getpid()}", pure=False)
                   for key in todo]
        try:
            for future in as_completed(futures, loop=client.loop):
                put(*future.result())  # refused before it is stored if its worker runs other code
                future.release()
        except BaseException:
            client.cancel(futures)  # a refused worker computes nothing more of this study
            raise
    finally:
        if client is not scheduler:
            client.close()
