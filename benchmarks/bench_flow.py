"""Throughput of the flow kernels: numba against the plain-NumPy reference, measured in the same run.

Prints
  * velocity + gradient evaluations per second (``flow.velocity_gradient`` in an
    njit loop along a moving point, against ``flow.velocity_gradient_reference``
    called per point and vectorized over a batch of points);
  * the flow maps of one realization (``linear.realize``: the OU draw, then the
    stages of 16 realizations at once with SIMD sines and cosines) against the
    NumPy reference ``linear.interval_maps_reference``;
  * flow-realization steps per second (``flow.ou_series`` against
    ``flow.ou_series_reference``);
  * tracer + tangent steps per second of ``lyapunov.tangent_series`` (Heun).

Not a test: timings depend on the machine and on its load (the development
machine has 2 cores shared with other jobs; run it on a quiet machine for
figures to quote).  Usage: ``python benchmarks/bench_flow.py [--repeat R]``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from lagpair.model.flow import FlowParams, ou_series, ou_series_reference, velocity_gradient, velocity_gradient_reference
from lagpair.model.linear import LANES, allocate_realizations, interval_maps_reference, realize
from lagpair.chaos.lyapunov import tangent_series, trajectory
from lagpair.model.params import ControlParams
from lagpair.model.sampling import block_generator, draw_realization


@njit(cache=True)
def _loop_kernel(amps, kappa, n):
    x = 0.1
    y = 0.3
    acc = 0.0
    for i in range(n):
        ux, uy, g00, g01, g10, g11 = velocity_gradient(amps[i], kappa, x, y)
        acc += g00 + g01 + g10 + g11
        x += 0.01 * ux
        y += 0.01 * uy
    return acc


def _best(fn, repeat):
    """Best wall time of ``repeat`` calls (the least disturbed by other jobs)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="repetitions; the best time is kept")
    parser.add_argument("--n", type=int, default=400_000, help="kernel evaluations per repetition")
    args = parser.parse_args(argv)
    fp = FlowParams()
    rng = np.random.default_rng(0)
    n = args.n
    amps = ou_series(rng, n, fp.sigma, fp.decay, fp.noise)
    k, kappa = fp.k, fp.kappa

    # warm up (compile or load from the numba cache)
    _loop_kernel(amps, kappa, 10)
    traj = trajectory(fp, "heun", n)
    tangent_series(amps[:11].copy(), traj, np.array([0.1, 0.3, 1.0, 0.0]), 0, np.empty(0))
    params = ControlParams()
    model = params.model()
    re = allocate_realizations(model)
    realize(block_generator(0, "validation", 0), model, re, LANES)

    # agreement of the kernel with the reference at random points
    pts = np.random.default_rng(1).uniform(-3.0, 3.0, (1000, 2))
    dev = max(max(abs(p - q) for p, q in zip(velocity_gradient(amps[i], kappa, *xy),
                                             np.concatenate([r.ravel() for r in velocity_gradient_reference(amps[i], xy, k)])))
              for i, xy in enumerate(pts))

    t_kernel = _best(lambda: _loop_kernel(amps, kappa, n), args.repeat)
    n_ref = 20_000
    xs = np.random.default_rng(2).uniform(0.0, 1.0, (n_ref, 2))
    t_ref_point = _best(lambda: [velocity_gradient_reference(amps[i], xs[i], k) for i in range(2000)], 1) / 2000
    t_ref_batch = _best(lambda: velocity_gradient_reference(amps[0], xs, k), args.repeat) / n_ref

    groups = 50
    gen = block_generator(0, "validation", 1)
    t_maps = _best(lambda: [realize(gen, model, re, LANES) for _ in range(groups)], args.repeat) / (groups * LANES)
    amps_one = np.empty((params.n_steps + 1, fp.sigma.size, 2))
    x0, y0, _ = draw_realization(block_generator(0, "validation", 2), fp.L, fp.sigma, fp.decay, fp.noise, amps_one)
    t_maps_ref = _best(lambda: interval_maps_reference(amps_one, k, fp.dt, x0, y0, params.steps), 1)

    n_ou = 100_000
    t_ou = _best(lambda: ou_series(np.random.default_rng(3), n_ou, fp.sigma, fp.decay, fp.noise), args.repeat) / n_ou
    n_ou_ref = 20_000
    t_ou_ref = _best(lambda: ou_series_reference(np.random.default_rng(3), n_ou_ref, fp.sigma, fp.decay, fp.noise), 1) / n_ou_ref

    state = np.array([0.1, 0.3, 1.0, 0.0])
    t_tan = _best(lambda: tangent_series(amps, traj, state, 0, np.empty(0)), args.repeat) / n

    print("velocity + gradient evaluations per second (one point per call, along a tracer path)")
    print(f"  numba kernel            {1 / (t_kernel / n):12.3e} /s   ({t_kernel / n * 1e9:7.1f} ns)"
          f"   max |kernel - reference| {dev:.1e}")
    print(f"  NumPy reference, 1 pt   {1 / t_ref_point:12.3e} /s   ({t_ref_point * 1e9:7.1f} ns)"
          f"   numba is x{t_ref_point / (t_kernel / n):.0f} faster")
    print(f"  NumPy reference, batch  {1 / t_ref_batch:12.3e} /s   ({t_ref_batch * 1e9:7.1f} ns per point, {n_ref} points per call)"
          f"   numba is x{t_ref_batch / (t_kernel / n):.1f} faster")
    print(f"flow realizations reduced to their maps (tau = {params.tau}, {params.n_steps} steps, Heun)")
    print(f"  linear.realize          {t_maps * 1e6:9.1f} us per realization ({LANES} at a time, OU draw included)")
    print(f"  NumPy reference         {t_maps_ref * 1e6:9.1f} us per realization   x{t_maps_ref / t_maps:.0f}")
    print("flow-realization steps per second (exact OU update of the 4 complex amplitudes)")
    print(f"  numba ou_series         {1 / t_ou:12.3e} /s   ({t_ou * 1e9:7.1f} ns)")
    print(f"  NumPy ou_series_ref.    {1 / t_ou_ref:12.3e} /s   ({t_ou_ref * 1e9:7.1f} ns)   numba is x{t_ou_ref / t_ou:.0f} faster")
    print("tracer + tangent vector, Heun (2 evaluations per step)")
    print(f"  lyapunov.tangent_series {1 / t_tan:12.3e} steps/s ({t_tan * 1e9:7.1f} ns)")


if __name__ == "__main__":
    main()
