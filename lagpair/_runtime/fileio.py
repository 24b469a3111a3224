"""Writing results so that they cannot be lost: the output path checked first, atomic writes, stable bytes.

* :func:`check_output_path` answers, before any computation, whether a file
  can be written at a path: one suffix rule (the path must end with the
  suffix: nothing is appended, so the printed path is the written one), the
  path not a folder, its nearest existing parent a folder where a file can be
  created (tried, not guessed from permission bits).
* :func:`atomic_write` writes into a temporary file of the same folder,
  flushes it to disk and renames it over the target (``os.replace``): a write
  that fails halfway -- a full disk, a file-size limit, Ctrl-C -- leaves the old
  file byte for byte, and never a truncated one.
* :func:`remove_stale_temporaries` removes the temporaries of writers that are
  gone (a SIGKILL between the temporary's creation and its rename).
* :func:`append_line` appends one line to a log in one ``write`` of an
  ``O_APPEND`` file: a kill leaves every earlier line whole (at most the last
  one cut, which the reader skips).
* :func:`write_npz` writes an ``.npz`` archive with fixed member dates,
  permissions and order, so that the same arrays give the same bytes (numpy's
  own writer stamps the time).
"""
from __future__ import annotations

import errno
import functools
import io
import json
import math
import os
import re
import socket
import stat
import tempfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lagpair._runtime.checks import fail, memory_limit

__all__ = ["check_output_path", "atomic_write", "remove_stale_temporaries", "append_line", "write_npz", "WriteError",
           "BadFile", "FileError", "Dim", "read_npz", "read_json", "parse_json", "check_values", "check_finite",
           "check_range", "check_increasing", "check_comoments", "check_joint_comoments", "check_derived",
           "open_regular", "temporary_owner", "MAX_JSON_BYTES", "MAX_JSON_DEPTH", "MAX_MEMBERS", "ROUNDOFF"]

#: Largest JSON text read (config.json, a policy file, a results file's metadata): they hold kilobytes.
MAX_JSON_BYTES = 1 << 20
#: Deepest nesting of a JSON text read: the package writes at most 4 levels; Python's parser recurses.
MAX_JSON_DEPTH = 32
#: Most members of an .npz read (a study file has about 30).
MAX_MEMBERS = 256
#: Largest .npy header read (numpy's own bound).
MAX_HEADER_BYTES = 10_000

#: Relative tolerance of a value derived from others (a stderr from its sums of squares, <R_tot> from its means, a
#: matrix positive semi-definite): far above the round-off of sums over up to 10^6 flows in float64 (about 1e-13
#: relative, measured at 3e-16 on the committed files), far below any hand edit that changes a figure.
ROUNDOFF = 1e-9

_EPOCH = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip member can carry: the same bytes on every run


def check_output_path(name: str, path, suffix: str) -> Path:
    """``path`` as a Path if a ``suffix`` file can be written there (nothing is created); else DomainError."""
    if not isinstance(path, (str, os.PathLike)) or not str(path):
        fail(name, f"must be a file path ending in {suffix}", path)
    path = Path(path)
    if path.suffix != suffix:
        fail(name, f"must be a file path ending in {suffix} (nothing is appended)", str(path))
    _check_name_lengths(name, path)
    if path.is_dir():
        fail(name, f"must be a file path ending in {suffix}, not a folder", str(path))
    if path.exists() and not path.is_file():
        fail(name, "must be a regular file (or a new one)", str(path))
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        fail(name, f"must be in a folder, but {str(parent)!r} is a file", str(path))
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as err:
        fail(name, f"must be in a folder where files can be written ({parent}: {err.strerror})", str(path))
    return path


def atomic_write(path, write) -> Path:
    """Call ``write(f)`` on a temporary binary file next to ``path``, then rename it over ``path``.

    On any failure (an exception, or an interruption) the temporary file is
    removed and ``path`` is left as it was; a failure of the system (a full
    disk, a file-size limit, a read-only folder) is one :class:`WriteError`.
    The temporary's name carries this process's id and host
    (:func:`temporary_owner`), so that another process sharing the folder
    removes it only once this process is gone; a write that succeeds removes
    the temporaries of ``path`` that such gone writers left (a SIGKILL between
    the temporary's creation and its rename).
    """
    path = Path(path)
    if os.path.lexists(path) and not path.is_file():  # never rename over a device, a FIFO or a folder
        raise WriteError(errno.EEXIST, f"file {str(path)!r}: cannot be written (it is not a regular file): "
                                       "write to another path")
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_temporary_prefix(path.name), suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; a results file is as readable as any other
        os.replace(tmp, path)
        tmp = None
        remove_stale_temporaries(path.parent, path.name)  # those a kill left of earlier writes of this file
    except BaseException as err:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
        if isinstance(err, OSError) and not isinstance(err, WriteError):
            raise WriteError(err.errno, _write_message(path, err)) from None
        raise
    return path


class WriteError(OSError, ValueError):
    """A write the system refused (a full disk, a file-size limit, a read-only folder): one line naming the file.

    An OSError (its ``errno`` is the system's) and a ValueError (the command line prints it as one line)."""

    def __str__(self) -> str:
        return str(self.strerror)


def _write_message(path: Path, err: OSError) -> str:
    reason = err.strerror or type(err).__name__
    hint = {errno.ENOSPC: "free some disk space", errno.EFBIG: "raise the file-size limit (ulimit -f)",
            errno.EDQUOT: "free some of your disk quota", errno.EROFS: "write to another folder",
            errno.EACCES: "write to a folder you may write in"}.get(err.errno, "write to another path")
    return f"file {str(path)!r}: cannot be written ({reason}): {hint}; an earlier file there is left as it was"


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())[:32]


def _temporary_prefix(name: str) -> str:
    """``.<name>~<pid>~<host>~``: a temporary of this process (the name cut so that any name fits)."""
    return f".{name[:64]}~{os.getpid()}~{_host()}~"


_TEMPORARY = re.compile(r"\..*~(?P<pid>[0-9]+)~(?P<host>[A-Za-z0-9-]*)~[A-Za-z0-9_]+\.tmp")


def temporary_owner(name: str):
    """(pid, host) of the process writing the temporary file ``name`` of :func:`atomic_write`, else None."""
    m = _TEMPORARY.fullmatch(name)
    return (int(m["pid"]), m["host"]) if m else None


def is_stale_temporary(name: str) -> bool:
    """Whether ``name`` is a temporary of :func:`atomic_write` whose writer is gone: a process of this host that
    is not alive (a temporary of another host, or of a live process, is never stale)."""
    owner = temporary_owner(name)
    if owner is None or owner[1] != _host():
        return False
    pid = owner[0]
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except (OSError, OverflowError):  # alive, of another user (or not a pid at all): left alone
        return False
    return False


def remove_stale_temporaries(folder, name: str | None = None) -> list:
    """Remove from ``folder`` the temporaries of :func:`atomic_write` (those of the file ``name`` only, if given)
    whose writer is gone (:func:`is_stale_temporary`); returns their names.  A missing or read-only folder is
    left as it is."""
    removed = []
    prefix = "." if name is None else f".{name[:64]}~"
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return removed
    for entry in entries:
        try:
            if entry.name.startswith(prefix) and entry.is_file(follow_symlinks=False) \
                    and is_stale_temporary(entry.name):
                os.unlink(entry.path)
                removed.append(entry.name)
        except OSError:  # another process removed it first, or the folder is read-only
            continue
    return removed


def append_line(path, text: str) -> None:
    """Append ``text`` and a newline to the log ``path`` (created if absent) in one ``write`` of an ``O_APPEND``
    file, then flush it to disk: concurrent and killed writers never interleave or cut earlier lines.

    A path that is not a regular file (a folder, a FIFO: opened non-blocking, refused) or a write the system
    refuses is one :class:`WriteError` naming the file."""
    path = Path(path)
    data = (text.replace("\n", " ") + "\n").encode()
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags, 0o666)
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise OSError(errno.EEXIST, "it is not a regular file")
            written = os.write(fd, data)
            if written != len(data):
                raise OSError(errno.EIO, f"only {written} of {len(data)} bytes were appended")
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as err:
        if isinstance(err, WriteError):
            raise
        reason = err.strerror or type(err).__name__
        raise WriteError(err.errno, f"file {str(path)!r}: cannot be appended to ({reason})") from None


def _name_limits(path: Path) -> tuple:
    """(NAME_MAX, PATH_MAX) of the file system of the nearest existing folder above ``path``."""
    for folder in path.parents:
        try:
            return int(os.pathconf(folder, "PC_NAME_MAX")), int(os.pathconf(folder, "PC_PATH_MAX"))
        except (OSError, ValueError):
            continue
    return 255, 4096


def _check_name_lengths(name: str, path: Path) -> None:
    """Refuse a path the system would refuse for its length (before any computation, not at the write)."""
    path = path.absolute()
    name_max, path_max = _name_limits(path)
    for part in path.parts:
        if len(os.fsencode(part)) > name_max:
            fail(name, f"must have file and folder names of at most {name_max} bytes (one has "
                       f"{len(os.fsencode(part))})", str(path))
    if len(os.fsencode(str(path))) >= path_max:
        fail(name, f"must be a path of fewer than {path_max} bytes", str(path))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_npz(f, arrays: dict, compress: bool = True) -> None:
    """Write ``arrays`` ({name: ndarray}) as an .npz archive into the binary file ``f``, in their order, with
    fixed member dates (:data:`_EPOCH`), permissions and system: the same arrays give the same bytes on every
    run and every machine of one zlib version (numpy's own writer stamps the time)."""
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(f, mode="w", compression=method) as zf:
        for name, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_EPOCH)
            info.compress_type = method
            info.external_attr = 0o644 << 16
            info.create_system = 3  # Unix, whatever system writes it
            zf.writestr(info, buf.getvalue())


# -- reading ----------------------------------------------------------------------------------------------------
class BadFile(Exception):
    """What is wrong with a file, without its name (the readers below add it): ``<member>: <reason>``, ``member``
    the array (or "meta") it is in, None for the archive as a whole."""

    def __init__(self, reason: str, member: str | None = None):
        self.reason, self.member = str(reason), member
        super().__init__(self.reason if member is None else f"{member}: {self.reason}")


def _short(err: BaseException) -> str:
    return f"{type(err).__name__}: {' '.join(str(err).split())[:120]}"


class FileError(ValueError):
    """A file that cannot be read as what it should be: ``<what> '<path>': <reason>`` (one line)."""

    def __init__(self, what: str, path, reason: str):
        self.path, self.reason = str(path), reason
        super().__init__(f"{what} {str(path)!r}: {reason}")


def _bad(what: str, path, reason: str) -> FileError:
    return FileError(what, path, reason)


def open_regular(path, what: str = "file"):
    """``path`` opened for binary reading if it is a regular file; else one ValueError naming it.

    A FIFO, a socket, a device or a folder is refused without blocking (the
    file is opened non-blocking, then checked), a symlink loop by its error."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as err:
        raise _bad(what, path, f"cannot be opened ({err.strerror or type(err).__name__})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise _bad(what, path, "is not a regular file (a folder, FIFO, socket or device)")
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return os.fdopen(fd, "rb")


def _json_depth(text: str) -> int:
    """The deepest nesting of brackets in the JSON ``text`` outside its strings (without parsing it)."""
    code = re.sub(r'"(?:[^"\\]|\\.)*"', '""', text).encode("utf-8", "replace")
    chars = np.frombuffer(code, dtype=np.uint8)
    step = np.isin(chars, (ord("["), ord("{"))).astype(np.int64) - np.isin(chars, (ord("]"), ord("}")))
    return int(np.cumsum(step).max(initial=0))


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise BadFile(f"holds the number {text[:20]}, beyond the floats (only finite numbers are read)")
    return value


def _no_constant(name: str):
    raise BadFile(f"holds {name} (only finite numbers are read)")


def parse_json(text: str, max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_JSON_DEPTH):
    """The value of the JSON ``text``, bounded: at most ``max_bytes`` characters, ``max_depth`` levels of
    nesting (checked before parsing: Python's parser recurses), finite numbers only; else :class:`BadFile`."""
    if len(text) > max_bytes:
        raise BadFile(f"holds {len(text)} characters of JSON, more than the {max_bytes} read")
    depth = _json_depth(text)
    if depth > max_depth:
        raise BadFile(f"nests JSON {depth} levels deep, more than the {max_depth} read")
    try:
        return json.loads(text, parse_float=_finite_float, parse_constant=_no_constant)
    except json.JSONDecodeError as err:
        raise BadFile(f"is not valid JSON ({err.msg} at line {err.lineno} column {err.colno})") from None
    except (ValueError, RecursionError) as err:  # an integer of more than 4300 digits
        raise BadFile(f"is not valid JSON ({_short(err)})") from None


def read_json(path, what: str = "JSON file", max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_JSON_DEPTH):
    """The value of the JSON file ``path`` (:func:`parse_json`'s bounds); one ValueError naming the file."""
    with open_regular(path, what) as f:
        try:
            data = f.read(max_bytes + 1)
        except OSError as err:
            raise _bad(what, path, f"cannot be read ({err.strerror or type(err).__name__})") from None
    if len(data) > max_bytes:
        raise _bad(what, path, f"is larger than the {max_bytes} bytes read (not a file written by lagpair)")
    try:
        return parse_json(data.decode("utf-8"), max_bytes, max_depth)
    except UnicodeDecodeError:
        raise _bad(what, path, "is not UTF-8 text") from None
    except BadFile as err:
        raise _bad(what, path, str(err)) from None


@dataclass(frozen=True)
class Dim:
    """A named axis of the shapes of a :func:`read_npz` schema: the same length in every member that has it, and
    within [low, high] (the most the format can need), checked from the headers before any data is read."""

    name: str
    low: int = 0
    high: int = 1 << 40

    def __str__(self) -> str:
        return self.name


def read_npz(path, schema, what: str = "file", max_bytes: int | None = None) -> dict:
    """The arrays of the ``.npz`` archive ``path``, checked against ``schema`` before any is decompressed.

    ``schema``: {member: (shape, dtype)}, ``shape`` a tuple of axis lengths
    (an int, None for any length, or a :class:`Dim`) or None (any shape),
    ``dtype`` a numpy dtype that the member must have exactly (either byte
    order; the array returned is native) or a string of allowed dtype kinds
    ("f", "iu", ...); the member "*" stands for any other name.  Or a callable
    ``schema(meta)`` returning such a dict from the archive's "meta" member (a
    JSON object, read first, bounded as :func:`parse_json`); the result then
    holds "meta" too, as a dict; the callable raises :class:`BadFile` for a
    meta it refuses.

    Every member's ``.npy`` header is read (a few hundred bytes) and checked
    -- its name, dtype (never an object or pickle), shape, and its size
    against the archive's record of it -- and the sizes summed against
    ``max_bytes`` (default :func:`lagpair._runtime.checks.memory_limit`) before
    any data is decompressed.  Every failure is one ValueError naming the file
    and the member: ``<what> '<path>': <member>: <reason>``.
    """
    with open_regular(path, what) as f:
        try:
            return _read_archive(f, schema, max_bytes)
        except BadFile as err:
            raise _bad(what, path, str(err)) from None
        except (zipfile.BadZipFile, zlib.error, OSError, EOFError, ValueError, KeyError, TypeError, RuntimeError,
                NotImplementedError, OverflowError, SyntaxError, UnicodeError) as err:
            raise _bad(what, path, f"cannot be read as a .npz archive (truncated, corrupt or another format: "
                                   f"{_short(err)})") from None


def _members(zf: zipfile.ZipFile) -> dict:
    infos = zf.infolist()
    if len(infos) > MAX_MEMBERS:
        raise BadFile(f"has {len(infos)} members, more than the {MAX_MEMBERS} read")
    members = {}
    for info in infos:
        if info.is_dir() or not info.filename.endswith(".npy"):
            raise BadFile(f"holds {info.filename[:60]!r}, not a .npy array")
        name = info.filename[:-4]
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise BadFile(f"is compressed with method {info.compress_type}, not stored or deflated", name[:60])
        if name in members:
            raise BadFile("is in the archive twice", name[:60])
        members[name] = info
    return members


def _read_archive(f, schema, max_bytes) -> dict:
    zf = zipfile.ZipFile(f)  # reads the central directory only
    members = _members(zf)
    meta = None
    if callable(schema):
        if "meta" not in members:
            raise BadFile("is missing: not a file written by lagpair", "meta")
        info = members.pop("meta")
        header = _header(zf, info, "meta", ((), "U"), {})
        if header[3] > 4 * MAX_JSON_BYTES:
            raise BadFile(f"holds {header[3]} bytes, more than the {4 * MAX_JSON_BYTES} read", "meta")
        try:
            meta = parse_json(str(_data(zf, info, "meta", header)[()]))
        except BadFile as err:
            raise BadFile(str(err), "meta") from None
        if not isinstance(meta, dict):
            raise BadFile("is not a JSON object", "meta")
        try:
            schema = schema(meta)
        except BadFile as err:
            raise err if err.member is not None else BadFile(err.reason, "meta") from None
    wanted = {k: v for k, v in schema.items() if k != "*"}
    missing = sorted(set(wanted) - set(members))
    unexpected = [] if "*" in schema else sorted(set(members) - set(wanted))
    if missing or unexpected:
        raise BadFile(f"wrong arrays (missing {missing[:8]}, unexpected {unexpected[:8]})",
                      (missing + unexpected)[0][:60])
    dims: dict = {}
    headers = {name: _header(zf, info, name, schema.get(name, schema.get("*")), dims)
               for name, info in members.items()}
    total = sum(h[3] for h in headers.values())
    limit = memory_limit() if max_bytes is None else max_bytes
    if total > limit:
        raise BadFile(f"its arrays hold {total} bytes, more than the {limit} this read may hold "
                      "(LAGPAIR_MEMORY_LIMIT sets the limit)")
    out = {name: _data(zf, members[name], name, h) for name, h in headers.items()}
    for name, arr in out.items():  # a member of an exact dtype in the machine's byte order (the same values)
        if isinstance(schema.get(name, schema.get("*"))[1], np.dtype) and not arr.dtype.isnative:
            out[name] = arr.astype(arr.dtype.newbyteorder("="))
    if meta is not None:
        out["meta"] = meta
    return out


def _shown_shape(shape) -> str:
    return "any" if shape is None else "(" + ", ".join("n" if n is None else str(n) for n in shape) + \
        ("," if len(shape) == 1 else "") + ")"


def _shown_dtype(want) -> str:
    return f"dtype {want}" if isinstance(want, np.dtype) else f"dtype kind {want!r}"


def _dtype_ok(dtype: np.dtype, want) -> bool:
    if dtype.hasobject or dtype.itemsize == 0 or dtype.fields is not None or dtype.subdtype is not None:
        return False
    if isinstance(want, np.dtype):  # exact: kind and size, either byte order
        return dtype.kind == want.kind and dtype.itemsize == want.itemsize
    return dtype.kind in want


def _header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, name: str, spec, dims: dict):
    """(offset, shape, fortran, nbytes, dtype) of member ``name`` from its .npy header, checked against ``spec``
    (shape, dtype), the lengths ``dims`` of the named axes seen so far ({name: (length, member)}, updated) and
    the archive's record of the member's size; nothing beyond the header is decompressed."""
    with zf.open(info) as stream:
        version = np.lib.format.read_magic(stream)
        if version not in ((1, 0), (2, 0)):
            raise BadFile(f"has .npy format {version}, not 1.0 or 2.0", name)
        size_bytes = 2 if version == (1, 0) else 4
        size = stream.read(size_bytes)
        length = int.from_bytes(size, "little") if len(size) == size_bytes else -1
        if not 0 <= length <= MAX_HEADER_BYTES:
            raise BadFile(f"has a .npy header of {length} bytes, not 0 to {MAX_HEADER_BYTES}", name)
        text = stream.read(length)
        if len(text) != length:
            raise BadFile("is truncated in its .npy header", name)
        shape, fortran, dtype = _parse_header(version, size + text)
        offset = stream.tell()
    want_shape, want = spec
    if not _dtype_ok(dtype, want):
        raise BadFile(f"must have {_shown_dtype(want)} (never Python objects), got dtype {dtype}", name)
    if want_shape is not None and (len(shape) != len(want_shape)
                                   or any(isinstance(w, int) and w != n for w, n in zip(want_shape, shape))):
        raise BadFile(f"must have shape {_shown_shape(want_shape)} and {_shown_dtype(want)}, got shape {shape}, "
                      f"dtype {dtype}", name)
    for w, n in zip(want_shape or (), shape):
        if isinstance(w, Dim):
            if not w.low <= n <= w.high:
                raise BadFile(f"must have shape {_shown_shape(want_shape)} with {w.name} in [{w.low}, {w.high}], "
                              f"got shape {shape}", name)
            seen = dims.setdefault(w.name, (n, name))
            if seen[0] != n:
                raise BadFile(f"must have shape {_shown_shape(want_shape)} with the {w.name} = {seen[0]} of "
                              f"{seen[1]!r}, got shape {shape}", name)
    nbytes = math.prod(shape) * dtype.itemsize
    if info.file_size != offset + nbytes:
        raise BadFile(f"its header says {nbytes} bytes of data, the archive {info.file_size - offset} "
                      "(hand-made or corrupt)", name)
    return offset, shape, fortran, nbytes, dtype


@functools.lru_cache(maxsize=1024)
def _parse_header(version: tuple, header: bytes):
    """(shape, fortran, dtype) of a .npy header (its length field and text), numpy's own parser; cached, since the
    members of files of one format carry the same few headers (the parse is most of the cost of a header)."""
    stream = io.BytesIO(header)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(stream, max_header_size=MAX_HEADER_BYTES)
    return np.lib.format.read_array_header_2_0(stream, max_header_size=MAX_HEADER_BYTES)


def _data(zf: zipfile.ZipFile, info: zipfile.ZipInfo, name: str, header) -> np.ndarray:
    """The array of member ``name`` (its ``header`` checked): exactly its size read, the CRC checked."""
    offset, shape, fortran, nbytes, dtype = header
    buf = np.empty(nbytes, dtype=np.uint8)
    view = memoryview(buf)
    with zf.open(info) as stream:
        stream.read(offset)
        got = 0
        while got < nbytes:
            n = stream.readinto(view[got:])
            if not n:
                raise BadFile("is truncated", name)
            got += n
        stream.read(1)  # at the end: the CRC is checked (BadZipFile if the data is corrupt)
    arr = buf.view(dtype)
    return arr.reshape(shape[::-1]).T if fortran else arr.reshape(shape)


# -- the generic checks of values -------------------------------------------------------------------------------
def _where(bad: np.ndarray) -> str:
    """``at [i, j]`` of the first True of ``bad`` (and how many there are)."""
    index = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
    count = int(np.count_nonzero(bad))
    return f"at {list(map(int, index))}" + (f" (and {count - 1} more)" if count > 1 else "")


def check_finite(name: str, arr: np.ndarray) -> None:
    """Refuse (:class:`BadFile`) a NaN or an infinity in the float array ``arr`` (member ``name``)."""
    if arr.dtype.kind in "fc":
        finite = np.isfinite(arr)
        if not finite.all():
            raise BadFile(f"holds {int(arr.size - finite.sum())} non-finite values, {_where(~finite)}", name)


def check_range(name: str, arr: np.ndarray, low=None, high=None, what: str = "values") -> None:
    """Refuse (:class:`BadFile`) values of ``arr`` (member ``name``) outside [low, high] (either bound None: open);
    ``low``, ``high`` may be arrays broadcasting against ``arr``; ``what`` says what the values are."""
    bad = np.zeros(arr.shape, dtype=bool)
    if low is not None:
        bad |= arr < low
    if high is not None:
        bad |= arr > high
    if bad.any():
        index = np.unravel_index(int(np.argmax(bad)), bad.shape)
        lo = "-inf" if low is None else f"{np.broadcast_to(low, arr.shape)[index]:.6g}"
        hi = "inf" if high is None else f"{np.broadcast_to(high, arr.shape)[index]:.6g}"
        raise BadFile(f"holds {what} outside [{lo}, {hi}]: {arr[index].item()!r} {_where(bad)}", name)


def check_increasing(name: str, arr: np.ndarray) -> None:
    """Refuse (:class:`BadFile`) a 1-d ``arr`` (member ``name``) that is not strictly increasing (sorted, no value
    twice)."""
    bad = arr[1:] <= arr[:-1]
    if bad.any():
        i = int(np.argmax(bad))
        raise BadFile(f"must be strictly increasing (sorted, each value once): {arr[i].item()!r} at [{i}] is "
                      f"followed by {arr[i + 1].item()!r}", name)


def _psd_violations(M: np.ndarray) -> np.ndarray:
    """Where the symmetric matrices M (..., d, d), whose off-diagonal entries are within Cauchy-Schwarz
    (|M_ab| <= sqrt(M_aa M_bb), so zero beside a zero diagonal entry), are not positive semi-definite beyond
    round-off.

    Scale-free: the test is on the correlation matrix R = M_ab / sqrt(M_aa M_bb) (1 on the diagonal of a
    component of zero variance), whose eigenvalues must be >= -ROUNDOFF d, however different the components'
    variances.  For d = 2 in closed form (Cauchy-Schwarz is then all of it); else one Cholesky factorization of
    the batch shifted by that tolerance (a fraction of the cost of the eigenvalues), the eigenvalues only to find
    a failure."""
    d = M.shape[-1]
    if M.size == 0 or d < 2:
        return np.zeros(M.shape[:-2], dtype=bool)
    diagonal = np.einsum("...aa->...a", M)
    scale = 1.0 / np.sqrt(np.where(diagonal > 0, diagonal, 1.0))
    R = M * scale[..., :, None] * scale[..., None, :]
    R = R + np.eye(d) * (diagonal <= 0)[..., None, :]
    tol = ROUNDOFF * d
    if d == 2:
        return 1.0 - np.abs(R[..., 0, 1]) < -tol
    try:
        np.linalg.cholesky(R + (tol + np.finfo(float).tiny) * np.eye(d))
        return np.zeros(M.shape[:-2], dtype=bool)
    except np.linalg.LinAlgError:
        return np.linalg.eigvalsh(R).min(axis=-1) < -tol


def _cauchy_schwarz(M: np.ndarray, var_x: np.ndarray, var_y: np.ndarray) -> np.ndarray:
    """Where an entry M_ab of co-moments exceeds sqrt(var_x_a var_y_b) beyond round-off (M (..., d, d), var_x and
    var_y (..., d) the sums of squares of the two sides)."""
    with np.errstate(over="ignore"):  # a product beyond float64 is inf: then no entry exceeds it
        return np.abs(M) > (1 + ROUNDOFF) * np.sqrt(var_x[..., :, None] * var_y[..., None, :])


def check_comoments(name: str, M2: np.ndarray) -> None:
    """Refuse (:class:`BadFile`) centred sums of products M2 (..., d, d) = sum over draws of (x - mean)(x - mean)^T
    (member ``name``) that no draws give: a negative diagonal (a sum of squares), an asymmetric matrix, an entry
    beyond Cauchy-Schwarz (M2_ab^2 <= M2_aa M2_bb), or a matrix not positive semi-definite, beyond round-off."""
    diagonal = np.einsum("...aa->...a", M2)
    if (diagonal < 0).any():
        raise BadFile(f"holds a negative sum of squares (its diagonal) {_where(diagonal < 0)}", name)
    with np.errstate(over="ignore"):  # sums of squares beyond sqrt(float64's largest): the scale is inf
        scale = np.sqrt(diagonal[..., :, None] * diagonal[..., None, :])
    asymmetric = np.abs(M2 - np.swapaxes(M2, -1, -2)) > ROUNDOFF * scale
    if asymmetric.any():
        raise BadFile(f"is not symmetric {_where(asymmetric)}", name)
    bad = _cauchy_schwarz(M2, diagonal, diagonal)
    if bad.any():
        raise BadFile(f"is not positive semi-definite (a covariance beyond Cauchy-Schwarz) {_where(bad)}", name)
    bad = _psd_violations(M2)
    if bad.any():
        raise BadFile(f"is not positive semi-definite {_where(bad)}", name)


def check_joint_comoments(name: str, Mx: np.ndarray, My: np.ndarray, C: np.ndarray) -> None:
    """Refuse (:class:`BadFile`) co-moments C (X, Y, d, d) = sum over draws of (x_p - mean)(y_q - mean)^T (member
    ``name``) that no draws give with the sums of products Mx (X, d, d) and My (Y, d, d) (already checked): an
    entry beyond Cauchy-Schwarz (C_ab^2 <= Mx_aa My_bb), or a joint matrix [[Mx_p, C_pq], [C_pq^T, My_q]] that is
    not positive semi-definite beyond round-off (so that every paired difference has a variance >= 0)."""
    X, Y, d = C.shape[0], C.shape[1], C.shape[-1]
    var_x, var_y = np.einsum("...aa->...a", Mx), np.einsum("...aa->...a", My)
    bad = _cauchy_schwarz(C, var_x[:, None], var_y[None])
    if bad.any():
        raise BadFile(f"is not a co-moment of its two streams (a covariance beyond Cauchy-Schwarz) {_where(bad)}",
                      name)
    joint = np.empty((X, Y, 2 * d, 2 * d))
    joint[..., :d, :d] = Mx[:, None]
    joint[..., d:, d:] = My[None]
    joint[..., :d, d:] = C
    joint[..., d:, :d] = np.swapaxes(C, -1, -2)
    bad = _psd_violations(joint)
    if bad.any():
        raise BadFile(f"is not a co-moment of its two streams (their joint matrix is not positive semi-definite) "
                      f"{_where(bad)}", name)


def check_derived(name: str, stored: np.ndarray, derived: np.ndarray, what: str, scale=None) -> None:
    """Refuse (:class:`BadFile`) a stored array (member ``name``) that differs from ``derived``, what ``what``
    gives, by more than ROUNDOFF times ``scale`` (default |derived|; an array broadcasting against both)."""
    scale = np.abs(derived) if scale is None else scale
    bad = ~(np.abs(stored - derived) <= ROUNDOFF * scale)
    if bad.any():
        index = np.unravel_index(int(np.argmax(bad)), bad.shape)
        raise BadFile(f"must equal {what} (to round-off): {stored[index].item()!r} {_where(bad)}, where it gives "
                      f"{derived[index].item()!r}", name)


def check_values(arrays: dict, sums_of_squares=()) -> None:
    """Refuse (:class:`BadFile`) non-finite values in the float arrays of ``arrays``, and co-moment arrays named
    in ``sums_of_squares`` (shape (..., d, d)) that no draws give (:func:`check_comoments`)."""
    for name, arr in arrays.items():
        check_finite(name, arr)
    for name in sums_of_squares:
        check_comoments(name, arrays[name])
