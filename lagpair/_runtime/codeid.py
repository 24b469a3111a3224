"""Which code computed a result: the package's version, a digest of its source and, in a clean checkout, its commit.

A cache of finished tasks (:mod:`lagpair._runtime.tasks`) records :func:`identity` in its
``config.json`` and is refused by other code; every Dask worker's
:func:`worker_identity` is compared with the client's before any task is sent.
"""
from __future__ import annotations

import functools
import hashlib
import subprocess
from pathlib import Path

from lagpair import __version__

__all__ = ["PACKAGE", "SOURCE_ROOT", "SOURCE_SUFFIXES", "code_digest", "git_state", "git_commit", "identity",
           "worker_identity"]

#: The folder of the package whose files :func:`code_digest` reads (``lagpair/``).
PACKAGE = Path(__file__).resolve().parents[1]
#: The folder that holds the package: the repository's root in a source checkout (``book/``, ``benchmarks/``).
SOURCE_ROOT = PACKAGE.parent
#: The files that make the code: the modules and the static assets shipped with them (the explorers' script).
SOURCE_SUFFIXES = (".py", ".js")


def _source_files(root: Path) -> list:
    return sorted(p for p in root.rglob("*") if p.suffix in SOURCE_SUFFIXES and p.is_file()
                  and "__pycache__" not in p.parts)


@functools.lru_cache(maxsize=None)
def code_digest(root: Path = PACKAGE) -> str:
    """SHA-256 (hex) over the package's source: every ``lagpair/**/*.py`` and static asset, in sorted order, each
    as its path relative to the package, its length and its bytes (so that moving bytes between files changes it)."""
    h = hashlib.sha256()
    for path in _source_files(Path(root)):
        data = path.read_bytes()
        h.update(f"{path.relative_to(root).as_posix()}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def git_state(root: Path = PACKAGE) -> tuple[str | None, bool]:
    """(commit, dirty) of the git checkout the package runs from: the commit of HEAD (None without git or
    outside a checkout) and whether a tracked file differs from it.  The one place that runs git."""
    def git(*args):
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10, check=True)

    try:
        commit = git("rev-parse", "HEAD").stdout.strip() or None
        dirty = bool(git("status", "--porcelain", "--untracked-files=no").stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return None, False
    return commit, dirty


def git_commit(root: Path = PACKAGE) -> str | None:
    """The commit of the checkout if no tracked file differs from it, else None (no git, not a checkout,
    local changes)."""
    commit, dirty = git_state(root)
    return commit if commit and not dirty else None


def identity() -> dict:
    """{"lagpair": version, "digest": :func:`code_digest`, "commit": :func:`git_commit`}: what a cache records."""
    return {"lagpair": __version__, "digest": code_digest(), "commit": git_commit()}


def worker_identity() -> dict:
    """What must agree between a Dask client and its workers: the code digest, NumPy's and numba's versions."""
    import numba
    import numpy

    return {"lagpair": __version__, "digest": code_digest(), "numpy": numpy.__version__, "numba": numba.__version__}
