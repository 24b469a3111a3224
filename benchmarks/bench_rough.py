"""Cost of a rough-flow pair episode against a smooth-flow pair episode, measured in the same run.

    python benchmarks/bench_rough.py [--shells 12] [--episodes 20] [--repeat 3] [--window 3]

The smooth episode is the paper's: ``lagpair.model.pair.pair_episode`` of the passive policy over
T_max = 5.5 at dt = 0.01 (550 Heun steps of the four-mode flow), its OU amplitudes drawn by
``sampling.draw_realization``.  The rough episode is the naive one (``lagpair.extensions.rough``): a pair
integrated through every shell at the smallest shell's time step, over T_max correlation times of the
shell at the pair's scale (:func:`lagpair.extensions.rough.episode_steps`), released at that scale, for
the pair at the smallest, the middle and the largest shell; then the same episodes in the window of
``--window`` shells below the pair's (:func:`lagpair.extensions.rough.window_pair_kernel`).  Each workload
is timed ``--repeat`` times over ``--episodes`` episodes after an untimed call that compiles; the best
time is printed, per episode and per step, with the ratio rough / smooth.

Not a test: timings depend on the machine and its load (ratios are what is worth quoting on a shared
machine).  Prints the cost of the paper's protocol (60 million pair-episodes) on 2 cores at each ratio.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from lagpair import conventions as cv
from lagpair.control.policies import passive
from lagpair.extensions.rough import RoughParams, episode_steps, pair_samples
from lagpair.model.flow import FlowParams
from lagpair.model.pair import pair_episode
from lagpair.model.params import ControlParams
from lagpair.model.sampling import block_generator, draw_realization

#: Pair-episodes of the paper's protocol: 12 betas x 100 runs x 50,000 episodes.
PAPER_EPISODES = 12 * 100 * 50_000


def smooth_episodes(n: int) -> float:
    """Seconds for n smooth pair-episodes (draw of the flow included)."""
    flow, model, policy = FlowParams(), ControlParams().model(), passive()
    n_steps = int(model.steps.sum())
    amps = np.empty((n_steps + 1, 4, 2))
    rng = block_generator(0, "diagnostics", 0)
    start = time.perf_counter()
    for _ in range(n):
        x0, y0, theta = draw_realization(rng, flow.L, flow.sigma, flow.decay, flow.noise, amps)
        pair_episode(model, amps, x0, y0, theta, policy)
    return time.perf_counter() - start


def rough_episodes(params: RoughParams, shell: int, n: int, window=None) -> float:
    """Seconds for n rough pair-episodes at the scale 1 / k_shell (draw of the flow included), in a window."""
    steps = episode_steps(params, shell)
    start = time.perf_counter()
    pair_samples(params, n, 0, delta0=1.0 / params.k_shell[shell], t_max=steps * params.dt, window=window)
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--shells", type=int, default=cv.ROUGH_SHELLS)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--window", type=int, default=cv.ROUGH_WINDOW)
    args = parser.parse_args(argv)
    params = RoughParams(n_shells=args.shells)
    smooth_steps = int(ControlParams().model().steps.sum())
    smooth_episodes(2)
    smooth = min(smooth_episodes(50 * args.episodes) for _ in range(args.repeat)) / (50 * args.episodes)
    print(f"smooth pair episode: {smooth * 1e6:9.1f} us  ({smooth_steps} steps, {smooth / smooth_steps * 1e9:.0f} ns "
          f"per step, 4 modes)")
    for shell in sorted({params.n_shells - 1, params.n_shells // 2, 0}):
        rough_episodes(params, shell, 1)
        n = max(1, args.episodes if shell > 0 else args.episodes // 10)
        best = min(rough_episodes(params, shell, n) for _ in range(args.repeat)) / n
        steps = episode_steps(params, shell)
        ratio = best / smooth
        print(f"rough pair episode, {params.n_shells} shells, pair at shell {shell:2d}: {best * 1e3:9.2f} ms  "
              f"({steps} steps of dt = {params.dt:.3g}, {best / steps * 1e9:.0f} ns per step, "
              f"{4 * params.n_shells} modes); ratio rough / smooth {ratio:8.0f}; the paper's protocol on 2 cores "
              f"{PAPER_EPISODES * best / 2 / 86400:.1f} days")
        rough_episodes(params, shell, 1, args.window)
        windowed = min(rough_episodes(params, shell, n, args.window) for _ in range(args.repeat)) / n
        print(f"    in the window of {args.window} shells below the pair's: {windowed * 1e3:9.2f} ms; ratio rough / "
              f"smooth {windowed / smooth:8.0f}; the paper's protocol on 2 cores "
              f"{PAPER_EPISODES * windowed / 2 / 86400:.1f} days")


if __name__ == "__main__":
    main()
