"""numba's error model: the package's ``error_model="numpy"`` against numba's default, "python".

    python benchmarks/bench_error_model.py [--rounds 8] [--episodes 2000] [--flows 1024]

``lagpair._runtime.jit`` compiles every kernel with ``error_model="numpy"``: a division is IEEE's, where the
default "python" tests every divisor first (to raise ZeroDivisionError).  This copies the package twice
into a temporary folder, once as it is and once with "python" in ``_runtime/jit.py``, and runs each copy in its
own processes, alternated over ``--rounds`` rounds (processes, because the code's placement in memory
moves a kernel's speed by several per cent between two copies in one process): a learning task's
episodes (the whole tau grid on one flow pass, 12 betas, ``learning.learn_taus``) and a validation
task's flows (the paper's 1,281 policies at tau = 0.3, ``evaluation.evaluate``).  Prints the median
over rounds of the per-round ratio ("numpy" over "python") and of each copy's best time, and whether
the two copies give the same bits (a digest of every output array).

Not a test: timings depend on the machine and its load.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import lagpair

#: What one process times; argv: episodes, flows.  Prints {"learn_us", "validate_us", "digest"}.
_CHILD = r"""
import hashlib, json, sys, time
import numpy as np
from lagpair.study.bench import BETAS, paper_validation_policies
from lagpair.study.config import TAU_GRID
from lagpair.control.evaluation import evaluate
from lagpair.control.learning import learn_taus
from lagpair.model.params import ControlParams

episodes, flows = int(sys.argv[1]), int(sys.argv[2])
grid = [ControlParams(tau=t) for t in TAU_GRID]
policies, params = paper_validation_policies(), ControlParams(tau=0.3)
learn_taus(list(BETAS), grid, episodes=4)
evaluate(policies, params, n_flows=4)
digest = hashlib.sha256()
t0 = time.perf_counter()
runs = learn_taus(list(BETAS), grid, episodes=episodes)
t1 = time.perf_counter()
ev = evaluate(policies, params, n_flows=flows)
t2 = time.perf_counter()
for r in runs:
    for a in (r.Q, r.visits, r.R_lambda, r.R_E):
        digest.update(np.ascontiguousarray(a).tobytes())
for a in (ev.R_lambda, ev.R_E):
    digest.update(np.ascontiguousarray(a).tobytes())
print(json.dumps({"learn_us": (t1 - t0) / episodes * 1e6, "validate_us": (t2 - t1) / flows * 1e6,
                  "digest": digest.hexdigest()}))
"""

#: The module, inside the package, that sets the numba options of every kernel.
JIT = Path("_runtime") / "jit.py"
#: The decorators' option as ``_runtime/jit.py`` writes it (the docstring's mention ends otherwise).
_SETTING = ', error_model="numpy")'


def copies(root: Path) -> dict:
    """{model: folder holding a copy of the package compiled with that error model}."""
    source = Path(lagpair.__file__).parent
    jit_text = (source / JIT).read_text()
    if jit_text.count(_SETTING) != 2:
        raise SystemExit(f"lagpair: error: {source / JIT} does not set {_SETTING} on both decorators")
    out = {}
    for model in ("numpy", "python"):
        folder = root / model
        shutil.copytree(source, folder / "lagpair", ignore=shutil.ignore_patterns("__pycache__"))
        (folder / "lagpair" / JIT).write_text(jit_text.replace(_SETTING, f', error_model="{model}")'))
        out[model] = folder
    return out


def run(folder: Path, episodes: int, flows: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(folder), "NUMBA_CACHE_DIR": str(folder / "numba_cache")}
    done = subprocess.run([sys.executable, "-c", _CHILD, str(episodes), str(flows)], env=env, cwd=folder,
                          capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"lagpair: error: the timing process failed: {done.stderr.strip().splitlines()[-1]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--episodes", type=int, default=2000, help="learning episodes of the grid per process")
    ap.add_argument("--flows", type=int, default=1024, help="validation flows per process")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="lagpair-error-model-") as tmp:
        folders = copies(Path(tmp))
        for folder in folders.values():
            run(folder, 4, 4)  # compile into the copy's cache, untimed
        times = {m: {"learn_us": [], "validate_us": []} for m in folders}
        digests = {}
        for k in range(args.rounds):
            for model in (folders if k % 2 == 0 else list(folders)[::-1]):
                got = run(folders[model], args.episodes, args.flows)
                digests[model] = got["digest"]
                for key in times[model]:
                    times[model][key].append(got[key])
    same = len(set(digests.values())) == 1
    for key, what in (("learn_us", "learning episode of the grid"), ("validate_us", "validation flow")):
        num, py = np.array(times["numpy"][key]), np.array(times["python"][key])
        print(f"{what}: numpy {num.min():.1f} us, python {py.min():.1f} us (best of {args.rounds}); "
              f"median ratio numpy/python {np.median(num / py):.3f}")
    print(f"same bits: {same}")
    if not same:
        raise SystemExit("lagpair: error: the two error models give different bits")


if __name__ == "__main__":
    main()
