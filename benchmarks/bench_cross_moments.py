"""The cross co-moments of one paper-scale validation task: ``np.einsum`` against :mod:`lagpair._runtime.sumprod`.

    python benchmarks/bench_cross_moments.py [--flows 2048] [--repeat 5]

A validation task of ``reproduce --scale paper`` computes, for every tau of the
grid, the co-moments C (P_tau x 81 x 2 x 2) of the distinct learned policies
with the 81 heuristics over its chunk of flows (:class:`lagpair.control.stats.CrossMoments`).
The policy counts P_tau are those of the committed studies.  Prints the time of
``np.einsum("pav,qbv->pqab")`` and of the package's kernel on the same centred
draws, run in alternation (best of ``--repeat``), their ratio, and whether the
bytes are the same (they must be: the kernel keeps einsum's order of additions).

Not a test: timings depend on the machine and its load.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from lagpair.study.config import TAU_GRID
from lagpair.study.reproduce import study_path
from lagpair.study.validation import HEURISTICS
from lagpair.study.result import Study
from lagpair._runtime.sumprod import cross_products

DATA = Path(__file__).resolve().parents[1] / "book" / "data" / "paper"


def policy_counts() -> list[int]:
    """The distinct learned policies of each committed study of the grid (P_tau)."""
    counts = []
    for tau in TAU_GRID:
        st = Study.load(study_path(DATA, tau))
        counts.append(int(np.unique(st.policies.reshape(-1, st.policies.shape[-1]), axis=0).shape[0]))
    return counts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flows", type=int, default=2048, help="flows of the chunk (a paper task: 2048)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    counts = policy_counts()
    rng = np.random.default_rng(0)
    draws = [(rng.standard_normal((P, 2, args.flows)), rng.standard_normal((len(HEURISTICS), 2, args.flows)))
             for P in counts]
    cross_products(draws[-1][0][:2], draws[-1][1])  # compile, or load numba's cache, untimed
    best = {"einsum": np.inf, "kernel": np.inf}
    same = True
    for _ in range(args.repeat):
        for name in best:
            t0 = time.perf_counter()
            out = [np.einsum("pav,qbv->pqab", dx, dy) if name == "einsum" else cross_products(dx, dy)
                   for dx, dy in draws]
            best[name] = min(best[name], time.perf_counter() - t0)
            if name == "einsum":
                reference = out
            else:
                same &= all(a.tobytes() == b.tobytes() for a, b in zip(reference, out))
    print(f"policies per tau {counts} (sum {sum(counts)}), {len(HEURISTICS)} heuristics, {args.flows} flows")
    print(f"np.einsum {best['einsum']:.3f} s   lagpair._runtime.sumprod {best['kernel']:.3f} s   "
          f"speedup {best['einsum'] / best['kernel']:.2f}   same bytes: {same}")
    if not same:
        raise SystemExit("lagpair: error: the kernel's bytes differ from np.einsum's")


if __name__ == "__main__":
    main()
