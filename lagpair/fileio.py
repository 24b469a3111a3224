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
* :func:`write_npz` writes an ``.npz`` archive with fixed member dates, so that
  the same arrays give the same bytes (numpy's own writer stamps the time).
"""
from __future__ import annotations

import io
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from .validation import fail

__all__ = ["check_output_path", "atomic_write", "write_npz"]

_EPOCH = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip member can carry: the same bytes on every run


def check_output_path(name: str, path, suffix: str) -> Path:
    """``path`` as a Path if a ``suffix`` file can be written there (nothing is created); else DomainError."""
    if not isinstance(path, (str, os.PathLike)) or not str(path):
        fail(name, f"must be a file path ending in {suffix}", path)
    path = Path(path)
    if path.suffix != suffix:
        fail(name, f"must be a file path ending in {suffix} (nothing is appended)", str(path))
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
    removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; a results file is as readable as any other
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_npz(f, arrays: dict, compress: bool = True) -> None:
    """Write ``arrays`` ({name: ndarray}) as an .npz archive into the binary file ``f``, with fixed dates."""
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(f, mode="w", compression=method) as zf:
        for name, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_EPOCH)
            info.compress_type = method
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())
