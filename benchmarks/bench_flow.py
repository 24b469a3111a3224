"""Throughput of the flow kernels: numba against the plain-NumPy reference, measured in the same run.

Prints
  * velocity + gradient evaluations per second (``flow.velocity_gradient`` in an
    njit loop along a moving point, against ``flow.velocity_gradient_reference``
    called per point and vectorized over a batch of points);
  * a variant with the angle-addition trick (sin/cos of the four phases from
    sin/cos of kx x and ky y), to size that optional optimization;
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

from lagpair.flow import FlowParams, ou_series, ou_series_reference, velocity_gradient, velocity_gradient_reference
from lagpair.lyapunov import tangent_series


@njit(cache=True)
def _loop_kernel(amps, k, n):
    x = 0.1
    y = 0.3
    acc = 0.0
    for i in range(n):
        ux, uy, g00, g01, g10, g11 = velocity_gradient(amps[i], k, x, y)
        acc += g00 + g01 + g10 + g11
        x += 0.01 * ux
        y += 0.01 * uy
    return acc


@njit(cache=True)
def _velocity_gradient_addition(A, k, x, y):
    """velocity_gradient for K = {(1,0),(1,1),(-1,1),(0,1)} 2pi/L by angle addition: 2 sin/cos pairs, not 4."""
    kk = k[0, 0]
    sa = np.sin(kk * x)
    ca = np.cos(kk * x)
    sb = np.sin(kk * y)
    cb = np.cos(kk * y)
    # phases a, a + b, -a + b, b
    s = (sa, sa * cb + ca * sb, ca * sb - sa * cb, sb)
    c = (ca, ca * cb - sa * sb, ca * cb + sa * sb, cb)
    ux = 0.0
    uy = 0.0
    g00 = 0.0
    g01 = 0.0
    g10 = 0.0
    g11 = 0.0
    for m in range(4):
        kx = k[m, 0]
        ky = k[m, 1]
        w = A[m, 0] * s[m] + A[m, 1] * c[m]
        dw = A[m, 0] * c[m] - A[m, 1] * s[m]
        ux -= ky * w
        uy += kx * w
        g00 -= ky * kx * dw
        g01 -= ky * ky * dw
        g10 += kx * kx * dw
        g11 += kx * ky * dw
    return ux, uy, g00, g01, g10, g11


@njit(cache=True)
def _loop_addition(amps, k, n):
    x = 0.1
    y = 0.3
    acc = 0.0
    for i in range(n):
        ux, uy, g00, g01, g10, g11 = _velocity_gradient_addition(amps[i], k, x, y)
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
    k = fp.k

    # warm up (compile or load from the numba cache)
    _loop_kernel(amps, k, 10)
    _loop_addition(amps, k, 10)
    tangent_series(amps[:11].copy(), k, fp.dt, 1, np.array([0.1, 0.3, 1.0, 0.0]), 0, 0, np.empty(0))

    # agreement of the angle-addition variant with the kernel
    pts = np.random.default_rng(1).uniform(-3.0, 3.0, (1000, 2))
    dev = max(max(abs(p - q) for p, q in zip(velocity_gradient(amps[i], k, *xy), _velocity_gradient_addition(amps[i], k, *xy)))
              for i, xy in enumerate(pts))

    t_kernel = _best(lambda: _loop_kernel(amps, k, n), args.repeat)
    t_add = _best(lambda: _loop_addition(amps, k, n), args.repeat)
    n_ref = 20_000
    xs = np.random.default_rng(2).uniform(0.0, 1.0, (n_ref, 2))
    t_ref_point = _best(lambda: [velocity_gradient_reference(amps[i], xs[i], k) for i in range(2000)], 1) / 2000
    t_ref_batch = _best(lambda: velocity_gradient_reference(amps[0], xs, k), args.repeat) / n_ref

    n_ou = 100_000
    t_ou = _best(lambda: ou_series(np.random.default_rng(3), n_ou, fp.sigma, fp.decay, fp.noise), args.repeat) / n_ou
    n_ou_ref = 20_000
    t_ou_ref = _best(lambda: ou_series_reference(np.random.default_rng(3), n_ou_ref, fp.sigma, fp.decay, fp.noise), 1) / n_ou_ref

    state = np.array([0.1, 0.3, 1.0, 0.0])
    t_tan = _best(lambda: tangent_series(amps, k, fp.dt, 1, state, 0, 0, np.empty(0)), args.repeat) / n

    print("velocity + gradient evaluations per second (one point per call, along a tracer path)")
    print(f"  numba kernel            {1 / (t_kernel / n):12.3e} /s   ({t_kernel / n * 1e9:7.1f} ns)")
    print(f"  numba, angle addition   {1 / (t_add / n):12.3e} /s   ({t_add / n * 1e9:7.1f} ns)"
          f"   speed-up x{t_kernel / t_add:.2f}, max |difference| {dev:.1e}")
    print(f"  NumPy reference, 1 pt   {1 / t_ref_point:12.3e} /s   ({t_ref_point * 1e9:7.1f} ns)"
          f"   numba is x{t_ref_point / (t_kernel / n):.0f} faster")
    print(f"  NumPy reference, batch  {1 / t_ref_batch:12.3e} /s   ({t_ref_batch * 1e9:7.1f} ns per point, {n_ref} points per call)"
          f"   numba is x{t_ref_batch / (t_kernel / n):.1f} faster")
    print("flow-realization steps per second (exact OU update of the 4 complex amplitudes)")
    print(f"  numba ou_series         {1 / t_ou:12.3e} /s   ({t_ou * 1e9:7.1f} ns)")
    print(f"  NumPy ou_series_ref.    {1 / t_ou_ref:12.3e} /s   ({t_ou_ref * 1e9:7.1f} ns)   numba is x{t_ou_ref / t_ou:.0f} faster")
    print("tracer + tangent vector, Heun (2 evaluations per step)")
    print(f"  lyapunov.tangent_series {1 / t_tan:12.3e} steps/s ({t_tan * 1e9:7.1f} ns)")


if __name__ == "__main__":
    main()
