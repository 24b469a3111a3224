"""A newcomer's install: ``pip install`` of the project alone, in a fresh virtual environment, then ``lagpair learn``.

No requirements file: only what ``pyproject.toml`` declares gets installed, so a module that ``lagpair`` imports at
run time without declaring it fails this test.  The project is copied to ``tmp_path`` first (pyproject.toml,
README.md and the package, without caches), so that the build writes no ``build/`` or ``*.egg-info`` into the work
tree and cannot pick up stale files from an earlier ``build/lib``.  The test needs the package registry; it is
skipped only when pip says it could not reach it.
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# what pip needs to build the project: what pyproject.toml names (the readme) and the package
SOURCES = ("pyproject.toml", "README.md", "lagpair")
# pip's words when the registry is out of reach (connection refused, no DNS, no route, proxy or timeout; the last:
# not even the build backend is found, as pip says without retries, and setuptools is on every reachable registry)
UNREACHABLE = ("NewConnectionError", "Failed to establish a new connection", "Temporary failure in name resolution",
               "Name or service not known", "Network is unreachable", "Connection refused", "ConnectTimeoutError",
               "ProxyError", "Read timed out", "No matching distribution found for setuptools")
# import every module of the package but __main__ and those of the extras [gym], [widgets]; print where lagpair is
IMPORT_ALL = """
import importlib, pkgutil, lagpair
for m in pkgutil.walk_packages(lagpair.__path__, "lagpair."):
    if not m.name.startswith(("lagpair.__main__", "lagpair.envs.pair", "lagpair.plots.widgets")):
        importlib.import_module(m.name)
print(lagpair.__file__)
"""


def _clean_env(**extra):
    """The environment of the test run, without anything that would let the new venv see this checkout."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(extra)
    return env


@pytest.mark.install
def test_pip_install_alone_then_learn(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            caches = shutil.ignore_patterns("__pycache__", "*.py[cod]", "*.nbi", "*.nbc")
            shutil.copytree(path, src / name, ignore=caches)
        else:
            shutil.copy2(path, src / name)

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    bin_ = venv / "bin"
    env = _clean_env()
    pip = subprocess.run([str(bin_ / "python"), "-m", "pip", "install", "--disable-pip-version-check", str(src)],
                         capture_output=True, text=True, timeout=1800, env=env, cwd=tmp_path)
    if pip.returncode != 0:
        output = pip.stdout + pip.stderr
        said = [line.strip() for line in output.splitlines() if any(word in line for word in UNREACHABLE)]
        if said:
            pytest.skip(f"pip could not reach the package registry (exit {pip.returncode}): {said[0][:300]}")
        pytest.fail(f"pip install of the project failed (exit {pip.returncode}):\n{output[-4000:]}")

    # every module outside the extras imports, and the installed copy is the one that runs, not this checkout
    env = _clean_env(NUMBA_CACHE_DIR=str(tmp_path / "numba_cache"))
    where = subprocess.run([str(bin_ / "python"), "-c", IMPORT_ALL], capture_output=True, text=True, timeout=600,
                           env=env, cwd=tmp_path)
    assert where.returncode == 0, where.stderr
    assert Path(where.stdout.strip()).resolve().is_relative_to(venv.resolve()), where.stdout

    # two seeds: the runs go to two processes (joblib) where there are two cores; one seed would never import joblib
    run = subprocess.run([str(bin_ / "lagpair"), "learn", "--tau", "0.3", "--beta", "0", "--episodes", "300",
                          "--seeds", "2", "--validate", "512", "--seed", "1", "--json"],
                         capture_output=True, text=True, timeout=900, env=env, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    policy = out["best"]["policy"]
    assert len(policy) == 16 and all(isinstance(a, int) and 0 <= a < 15 for a in policy), policy
