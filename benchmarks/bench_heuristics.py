"""Time to evaluate the 81 heuristics (+ naive, passive) on 20,000 flows, and where the time goes.

    python benchmarks/bench_heuristics.py [--flows 20000] [--tau 0.3] [--pair-flows 1000]

Prints
  * the wall time of ``evaluation.evaluate`` for the 83 policies on the same
    flows (linear model) -- the target is under a minute;
  * the per-flow cost split between the flow realization (OU amplitudes +
    interval maps G, Phi, Psi, paid once per flow) and the per-policy episode
    (paid 83 times per flow), from timing 1 and 83 policies on the same flows
    and, independently, the realization alone;
  * the two-particle model for comparison (every policy re-integrates the pair
    in the flow, so nothing is shared but the amplitudes), on fewer flows and
    extrapolated.

Not a test: timings depend on the machine and its load (the development machine
has 2 cores shared with other jobs).  The first call of each kernel is made on a
few flows beforehand so that compilation (or loading numba's cache) is not timed.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from lagpair.control import policies as P
from lagpair.control.evaluation import evaluate
from lagpair.model.linear import LANES, allocate_realizations, realize
from lagpair.model.params import ControlParams
from lagpair.model.sampling import for_each_block


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t0, out


def realizations_only(params: ControlParams, n_flows: int, seed: int = 0) -> float:
    """Seconds to draw n_flows realizations and reduce each to its interval maps (no policy)."""
    model = params.model()
    re = allocate_realizations(model)

    def run(rng, _offset, count):
        for g in range(0, count, LANES):
            realize(rng, model, re, min(LANES, count - g))

    t0 = time.perf_counter()
    for_each_block(n_flows, seed, "validation", 0, run)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flows", type=int, default=20_000)
    ap.add_argument("--tau", type=float, default=0.3)
    ap.add_argument("--pair-flows", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    params = ControlParams(tau=args.tau)
    pols = np.concatenate([P.all_heuristics(), P.naive()[None], P.passive()[None]])
    n_pol = pols.shape[0]
    # warm-up: compile or load the numba cache outside the timings
    evaluate(pols, params, n_flows=4, seed=args.seed)
    evaluate(pols[:2], params, n_flows=2, seed=args.seed, model="pair")
    realizations_only(params, 2)

    print(f"tau = {params.tau}, T_max = {params.T_max}, {params.n_decisions} decisions, "
          f"{params.n_steps} steps of dt = {params.flow.dt}")
    t_all, ev = _timed(evaluate, pols, params, n_flows=args.flows, seed=args.seed)
    print(f"linear model: {n_pol} policies x {args.flows} flows: {t_all:.2f} s "
          f"({1e6 * t_all / args.flows:.1f} us per flow, target < 60 s)")
    t_one, _ = _timed(evaluate, pols[:1], params, n_flows=args.flows, seed=args.seed)
    per_policy = (t_all - t_one) / (n_pol - 1) / args.flows
    per_flow_fixed = t_one / args.flows - per_policy
    t_real = realizations_only(params, args.flows, args.seed)
    print(f"  1 policy on the same flows: {t_one:.2f} s")
    print(f"  per flow: realization + interval maps {1e6 * per_flow_fixed:.1f} us (from the 1- and {n_pol}-policy "
          f"runs), {1e6 * t_real / args.flows:.1f} us timed alone; "
          f"one policy episode {1e6 * per_policy:.2f} us, all {n_pol}: {1e6 * n_pol * per_policy:.1f} us")
    print(f"  share of the {n_pol}-policy run spent on the flows: {t_real / t_all:.0%}")

    t_pair, _ = _timed(evaluate, pols, params, n_flows=args.pair_flows, seed=args.seed, model="pair")
    per_ep = t_pair / (args.pair_flows * n_pol)
    print(f"two-particle model: {n_pol} policies x {args.pair_flows} flows: {t_pair:.2f} s "
          f"({1e6 * per_ep:.1f} us per episode); extrapolated to {args.flows} flows: "
          f"{per_ep * n_pol * args.flows:.0f} s, {per_ep * n_pol * args.flows / t_all:.0f}x the linear model")
    m, s = ev.mean("R_lambda")
    print(f"check: naive <R_lambda> = {m[-2]:.3f} +- {s[-2]:.3f}, passive {m[-1]:.3f} +- {s[-1]:.3f} "
          f"({args.flows} flows, seed {args.seed})")


if __name__ == "__main__":
    main()
