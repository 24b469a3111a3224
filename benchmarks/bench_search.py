"""Cost of one neighbourhood of the local search: all 224 single-state changes of a table on 10,000 flows.

    python benchmarks/bench_search.py [--flows 10000] [--tau 0.3] [--separate-flows 10000]

Prints the wall time of
  * one batched call, ``evaluation.evaluate`` of the 225 tables (the table and
    its 224 neighbours) on the same flows: each flow's maps computed once, the
    225 tables advanced side by side;
  * the same on flows reduced once beforehand (``search.flow_set`` +
    ``search.neighbourhood``, what ``search.local_search`` does at every step),
    with the one-off cost of reducing the flows;
  * 224 separate evaluations of one table each (every call recomputes the
    flows), timed on ``--separate-flows`` flows (default: all of them) and
    scaled to ``--flows`` if fewer;
and checks that the three give the same numbers bit for bit.

Not a test: timings depend on the machine and its load (the development machine
has 2 cores shared with other jobs).  Every kernel is called once on a few
flows beforehand so that compilation (or loading numba's cache) is not timed.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from lagpair.study.config import StudyConfig
from lagpair.control.evaluation import evaluate
from lagpair.control.policies import naive
from lagpair.analyses.search import flow_set, neighbourhood, neighbours


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t0, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flows", type=int, default=10_000)
    ap.add_argument("--tau", type=float, default=0.3)
    ap.add_argument("--separate-flows", type=int, default=None,
                    help="flows for the 224 separate evaluations (default --flows; fewer are scaled up)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    n_sep = args.separate_flows or args.flows

    params = StudyConfig(tau=args.tau).params()
    table = naive()
    cand, _, _ = neighbours(table)
    tables = np.vstack([table[None], cand])
    # warm-up: compile or load the numba cache outside the timings
    evaluate(tables[:2], params, n_flows=4, seed=args.seed)
    neighbourhood(table, flow_set(params, n_flows=4, seed=args.seed))

    print(f"tau = {params.tau}, {params.n_decisions} decisions per episode; the naive table and its "
          f"{cand.shape[0]} neighbours on {args.flows:,} flows")
    t_batch, ev = _timed(evaluate, tables, params, n_flows=args.flows, seed=args.seed)
    t_one, _ = _timed(evaluate, table, params, n_flows=args.flows, seed=args.seed)
    per_ep = (t_batch - t_one) / (tables.shape[0] - 1) / args.flows
    print(f"one batched evaluate() of 225 tables: {t_batch:.2f} s = one flow pass ({t_one:.2f} s, the table alone) "
          f"+ {1e6 * per_ep:.2f} us per extra table and flow")
    t_maps, fl = _timed(flow_set, params, n_flows=args.flows, seed=args.seed)
    t_nb, ev_nb = _timed(neighbourhood, table, fl)
    print(f"on stored maps: reduce the flows once {t_maps:.2f} s, then each neighbourhood {t_nb:.2f} s "
          f"({1e6 * t_nb / tables.shape[0] / args.flows:.2f} us per table and flow)")

    t0 = time.perf_counter()
    sep_lambda = np.empty((cand.shape[0], n_sep))
    for k, t in enumerate(cand):
        sep_lambda[k] = evaluate(t, params, n_flows=n_sep, seed=args.seed).R_lambda[0]
    t_sep = (time.perf_counter() - t0) * args.flows / n_sep
    scaled = "" if n_sep == args.flows else f" (timed on {n_sep:,} flows, scaled)"
    print(f"224 separate evaluate() calls: {t_sep:.1f} s{scaled}")
    print(f"speed-up of one neighbourhood: batched {t_sep / t_batch:.0f}x, on stored maps {t_sep / t_nb:.0f}x")

    n = min(n_sep, args.flows)
    same = (np.array_equal(ev.R_lambda, ev_nb.R_lambda) and np.array_equal(ev.R_E, ev_nb.R_E)
            and np.array_equal(sep_lambda[:, :n], ev.R_lambda[1:, :n]))
    print(f"check: the three give the same R_lambda, R_E bit for bit: {same}")


if __name__ == "__main__":
    main()
