"""The standard normals of a flow realization: numba's ``rng.standard_normal()`` against :mod:`lagpair._runtime.pcg64`.

    python benchmarks/bench_normals.py [--repeat 7] [--episodes 2048]

A realization of the paper's flow takes 4,408 standard normals (551 steps of 4 complex OU amplitudes,
``sampling.draw_normals``).  Prints the time per normal of numba's ``rng.standard_normal()`` in a loop
(what the kernels called before :mod:`lagpair._runtime.pcg64`), of :func:`lagpair._runtime.pcg64.fill_normals` and of
NumPy's ``Generator.standard_normal(out=)``, run in alternation on one generator (best of ``--repeat``),
whether the three give the same bits, and, against learning episodes timed in the same run (12 betas on
one flow pass, ``learning.learn_taus``: the whole tau grid, as a learning task of ``reproduce --scale
paper``, and tau = 0.3 alone, as ``lagpair bench``'s ``learning_episode_us``), the share of each that the
inlined normals save.

Not a test: timings depend on the machine and its load.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from lagpair._runtime.jit import jit
from lagpair.study.config import TAU_GRID, StudyConfig
from lagpair.control.learning import learn_taus
from lagpair._runtime.pcg64 import fill_normals

#: Normals per realization of the paper's flow: (T_max / dt + 1) steps x 4 modes x 2 parts.
PER_REALIZATION = 551 * 4 * 2


@jit
def numba_normals(rng, out):
    """What the kernels did before :mod:`lagpair._runtime.pcg64`: numba's ziggurat, one call through a pointer per 64 bits."""
    for i in range(out.shape[0]):
        out[i] = rng.standard_normal()


def _numpy(rng, out):
    rng.standard_normal(out=out)


def per_normal_ns(repeat: int, realizations: int = 2000) -> tuple[dict, bool]:
    """Best time per normal (ns) of each way, alternated, and whether their bits agree."""
    ways = {"numba": numba_normals, "pcg64": fill_normals, "numpy": _numpy}
    out = np.empty(PER_REALIZATION)
    for way in ways.values():
        way(np.random.default_rng(0), out)  # compile, or load numba's cache, untimed
    draws = []
    for way in ways.values():
        way(np.random.default_rng(5), out)
        draws.append(out.tobytes())
    same = len(set(draws)) == 1
    best = dict.fromkeys(ways, np.inf)
    rng = np.random.default_rng(1)
    for _ in range(repeat):
        for name, way in ways.items():
            t0 = time.perf_counter()
            for _ in range(realizations):
                way(rng, out)
            best[name] = min(best[name], (time.perf_counter() - t0) / (realizations * PER_REALIZATION) * 1e9)
    return best, same


def episode_us(episodes: int, taus=TAU_GRID) -> float:
    """Time of one learning episode of every beta at each of ``taus`` (one flow pass), paper parameters."""
    configs = [StudyConfig.paper(tau=tau) for tau in taus]
    params = [c.params() for c in configs]
    betas = np.asarray(configs[0].betas)
    learn_taus(betas, params, episodes=32)  # compile, or load numba's cache, untimed
    t0 = time.perf_counter()
    learn_taus(betas, params, episodes=episodes)
    return (time.perf_counter() - t0) / episodes * 1e6


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--episodes", type=int, default=2048, help="learning episodes of the grid to time")
    args = ap.parse_args(argv)
    best, same = per_normal_ns(args.repeat)
    saved = (best["numba"] - best["pcg64"]) * PER_REALIZATION / 1e3
    print(f"ns per normal: numba {best['numba']:.2f}   lagpair._runtime.pcg64 {best['pcg64']:.2f}   "
          f"numpy {best['numpy']:.2f}   speedup over numba {best['numba'] / best['pcg64']:.2f}   same bits: {same}")
    print(f"per realization ({PER_REALIZATION} normals): {saved:.1f} us saved")
    for name, taus in (("the whole tau grid", TAU_GRID), ("tau = 0.3 (lagpair bench)", (0.3,))):
        episode = episode_us(args.episodes, taus)
        print(f"  a learning episode of {name} takes {episode:.1f} us now: the normals saved "
              f"{saved / (episode + saved):.0%} of it")
    if not same:
        raise SystemExit("lagpair: error: the inlined normals' bits differ from NumPy's")


if __name__ == "__main__":
    main()
