"""Where numba caches the compiled kernels: a fallback when no cache folder is writable.

The kernels are compiled with ``cache=True``; numba stores them in the first
writable place among ``NUMBA_CACHE_DIR``, the package's ``__pycache__`` and the
user's cache folder (``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``), and fails
at import when there is none (a read-only installation for a user without a
home).  Then this module points ``NUMBA_CACHE_DIR`` at a temporary folder,
removed at exit -- the kernels are compiled in every process, i.e. no caching
-- with one warning; where not even a temporary folder can be made, numba's
caching is switched off.  Imported first by :mod:`lagpair`, before numba.
"""
from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
import warnings

__all__ = ["ensure_cache"]

_PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # lagpair/


def _writable(path: str) -> bool:
    """Whether a file can be created in ``path`` (made if missing), tried as numba tries it."""
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


def _candidates():
    if os.environ.get("NUMBA_CACHE_DIR"):
        yield os.environ["NUMBA_CACHE_DIR"]
    yield os.path.join(_PACKAGE, "__pycache__")
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    yield os.path.join(base, "numba")


def ensure_cache() -> str | None:
    """The writable cache folder numba will use, after falling back if there was none (None: no caching)."""
    for path in _candidates():
        if _writable(path):
            return path
    try:
        tmp = tempfile.mkdtemp(prefix="lagpair-numba-")
    except OSError:
        tmp = None
    if tmp is not None:
        atexit.register(shutil.rmtree, tmp, ignore_errors=True)
        os.environ["NUMBA_CACHE_DIR"] = tmp
        if "numba" in sys.modules:  # numba read its configuration at import: read it again
            sys.modules["numba"].core.config.reload_config()
        what = f"compiling into a temporary folder {tmp} removed at exit (no caching)"
    else:
        from numba.core.dispatcher import Dispatcher

        Dispatcher.enable_caching = lambda self: None
        what = "numba's caching is off"
    warnings.warn(f"lagpair: no writable cache folder for numba (NUMBA_CACHE_DIR, the package's __pycache__, "
                  f"~/.cache/numba): {what}; set NUMBA_CACHE_DIR to a writable folder to keep the compiled kernels",
                  RuntimeWarning, stacklevel=3)
    return tmp
