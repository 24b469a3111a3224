"""The package's speed against the package of another commit (default: the last one before the layers).

    python benchmarks/bench_against_commit.py [--commit b49d629] [--rounds 6] [--episodes 2000] [--flows 1024]

Exports ``lagpair/`` of ``--commit`` with ``git archive`` into a temporary folder next to a copy of this
checkout's ``lagpair/`` (as it is on disk), and runs each copy in its own processes, alternated over
``--rounds`` rounds (processes, because where the code lands in memory moves a kernel's speed by several per
cent between two packages in one process; alternated, because on a shared machine a busy spell then slows
both).  Each process times, after an untimed call that compiles into the copy's own numba cache:

* a learning episode of the tau grid: the one-pass learner ``learn_taus`` over the 12 betas of
  ``config.BETAS`` and every tau of ``config.TAU_GRID``, as a reproduction's learning task runs it;
* a paper validation flow at tau = 0.3: ``evaluate`` of the paper's 1,281 policies (12 x 100 fixed random
  tables and the 81 heuristics, ``lagpair.study.bench.paper_validation_policies``);
* ``lagpair bench``'s ``learning_episode_us``: ``learn`` of the 12 betas sharing each flow at tau = 0.3.

Prints, per workload, each copy's best time over the rounds and the median of the per-round ratios new/old
(only the ratios are worth quoting on a loaded machine), and whether the two copies give the same bytes (a
SHA-256 of every output array: Q, visits, R_lambda, R_E of every learning run, R_lambda, R_E of the
validation).  The older package is flat (``lagpair.learning``, ``lagpair.evaluation``, ...), the newer in
layers (``lagpair.control.learning``, ...): the timed script imports whichever the copy has.

Not a test: timings depend on the machine and its load.  Exit status 1 if the bytes differ.
"""
from __future__ import annotations

import argparse
import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

#: The last commit before the package was split into layers.
DEFAULT_COMMIT = "b49d629"
#: Where this checkout's package is (the "new" side).
PACKAGE = Path(__file__).resolve().parents[1] / "lagpair"

#: What one process times; argv: episodes, flows, bench episodes.  Prints one JSON line.
_CHILD = r"""
import hashlib, json, sys, time
import numpy as np
try:  # the package in layers
    from lagpair.control.evaluation import evaluate
    from lagpair.control.learning import learn, learn_taus
    from lagpair.control.policies import all_heuristics
    from lagpair.model.params import ControlParams
    from lagpair.study.config import BETAS, TAU_GRID
    layout = "layers"
except ImportError:  # the flat package before it
    from lagpair.evaluation import evaluate
    from lagpair.learning import learn, learn_taus
    from lagpair.policies import all_heuristics
    from lagpair.params import ControlParams
    from lagpair.config import BETAS, TAU_GRID
    layout = "flat"

episodes, flows, bench_episodes = (int(a) for a in sys.argv[1:4])
betas = list(BETAS)
grid = [ControlParams(tau=t) for t in TAU_GRID]
params = ControlParams(tau=0.3)
# the paper's validation set, as lagpair.study.bench.paper_validation_policies draws it (12 x 100 + 81)
tables = np.random.default_rng(20230101).integers(0, 15, size=(len(betas) * 100, 16)).astype(np.int64)
policies = np.vstack([tables, all_heuristics()])
learn_taus(betas, grid, episodes=4)  # compile, or load the copy's numba cache
evaluate(policies, params, n_flows=4)
learn(betas, params, episodes=4)
t0 = time.perf_counter()
runs = learn_taus(betas, grid, episodes=episodes)
t1 = time.perf_counter()
ev = evaluate(policies, params, n_flows=flows)
t2 = time.perf_counter()
one = learn(betas, params, episodes=bench_episodes)
t3 = time.perf_counter()
digest = hashlib.sha256()
for r in list(runs) + [one]:
    for a in (r.Q, r.visits, r.R_lambda, r.R_E):
        digest.update(np.ascontiguousarray(a).tobytes())
for a in (ev.R_lambda, ev.R_E):
    digest.update(np.ascontiguousarray(a).tobytes())
print(json.dumps({"grid_us": (t1 - t0) / episodes * 1e6, "paper_flow_us": (t2 - t1) / flows * 1e6,
                  "bench_episode_us": (t3 - t2) / bench_episodes * 1e6, "digest": digest.hexdigest(),
                  "layout": layout}))
"""

#: (key of the child's answer, what it is).
WORKLOADS = (("grid_us", "learning episode of the tau grid (learn_taus, 8 taus x 12 betas)"),
             ("paper_flow_us", "paper validation flow at tau = 0.3 (evaluate, 1281 policies)"),
             ("bench_episode_us", "lagpair bench's learning_episode_us (learn, 12 betas, tau = 0.3)"))


def _fail(message: str):
    raise SystemExit(f"lagpair: error: {message}")


def export_commit(commit: str, folder: Path) -> str:
    """Write ``lagpair/`` of ``commit`` under ``folder`` (``git archive``); returns the full commit hash."""
    root = PACKAGE.parent

    def git(*args) -> bytes:
        done = subprocess.run(["git", *args], cwd=root, capture_output=True)
        if done.returncode:
            _fail(f"--commit: git {args[0]} failed ({done.stderr.decode().strip()[:200]}), got {commit!r}")
        return done.stdout

    full = git("rev-parse", "--verify", f"{commit}^{{commit}}").decode().strip()
    with tarfile.open(fileobj=io.BytesIO(git("archive", "--format=tar", full, "lagpair"))) as tar:
        tar.extractall(folder, filter="data")
    return full


def copy_working_tree(folder: Path) -> None:
    """Copy this checkout's ``lagpair/`` under ``folder``, without bytecode or numba caches."""
    shutil.copytree(PACKAGE, folder / "lagpair", ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))


def run(folder: Path, episodes: int, flows: int, bench_episodes: int) -> dict:
    """One timing process on the package under ``folder``, its numba cache in ``folder``."""
    env = {**os.environ, "PYTHONPATH": str(folder), "NUMBA_CACHE_DIR": str(folder / "numba_cache")}
    done = subprocess.run([sys.executable, "-c", _CHILD, str(episodes), str(flows), str(bench_episodes)],
                          env=env, cwd=folder, capture_output=True, text=True)
    if done.returncode:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        _fail(f"the timing process of {folder.name} failed: {last}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commit", default=DEFAULT_COMMIT, help=f"the older package's commit (default {DEFAULT_COMMIT})")
    ap.add_argument("--rounds", type=_positive, default=6, help="rounds of one process per package (default 6)")
    ap.add_argument("--episodes", type=_positive, default=2000, help="learning episodes of the grid per process")
    ap.add_argument("--flows", type=_positive, default=1024, help="paper validation flows per process")
    ap.add_argument("--bench-episodes", type=_positive, default=8192,
                    help="learning episodes at tau = 0.3 per process (lagpair bench's workload)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="lagpair-against-commit-") as tmp:
        folders = {"old": Path(tmp) / "old", "new": Path(tmp) / "new"}
        full = export_commit(args.commit, folders["old"])
        copy_working_tree(folders["new"])
        layouts = {}
        for side, folder in folders.items():
            layouts[side] = run(folder, 4, 4, 4)["layout"]  # compile into the copy's cache, untimed
        times = {side: {key: [] for key, _ in WORKLOADS} for side in folders}
        digests = {}
        for k in range(args.rounds):
            for side in (("old", "new") if k % 2 == 0 else ("new", "old")):
                got = run(folders[side], args.episodes, args.flows, args.bench_episodes)
                digests.setdefault(side, set()).add(got["digest"])
                for key, _ in WORKLOADS:
                    times[side][key].append(got[key])
    print(f"old: lagpair/ of {full[:12]} ({layouts['old']} modules); new: this checkout's lagpair/ "
          f"({layouts['new']}); {args.rounds} rounds of one process each, alternated")
    for key, what in WORKLOADS:
        new, old = np.array(times["new"][key]), np.array(times["old"][key])
        print(f"{what}: new {new.min():.1f} us, old {old.min():.1f} us (best of {args.rounds}); "
              f"median ratio new/old {np.median(new / old):.3f} (rounds: {', '.join(f'{r:.3f}' for r in new / old)})")
    same = len(digests["old"] | digests["new"]) == 1
    print(f"same bytes: {same} (SHA-256 of every output array, {next(iter(digests['new']))[:16]})")
    if not same:
        print("lagpair: error: the two packages give different bytes", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
