"""Cost of Q-learning episodes vs plain policy-evaluation episodes, and the paper's protocol extrapolated.

    python benchmarks/bench_learning.py [--tau 0.3] [--min-time 0.5]

The figures of ``python -m lagpair bench`` (module ``lagpair.study.bench``, which
holds the timing code and also compares with the frozen baseline kernels),
printed at any decision time: the time per episode of one learner (flow +
interval maps + learning decisions), of the 12 learners of ``protocol.BETAS``
sharing each flow, of a plain evaluation of one policy and of the 81
heuristics + naive + passive, the cost of each further learner, and what
the paper's protocol (100 runs of 50,000 episodes for each beta, 100,000
validation flows) costs on this machine, on one core and on all of them.
Uses the public ``learn`` / ``evaluate`` only, so it keeps working whatever
the kernels become.  Timings are wall-clock on a machine that may be shared:
run it alone for clean figures.
"""
from __future__ import annotations

import argparse
import os

from lagpair.study import bench
from lagpair.model.params import ControlParams
from lagpair.study.config import BETAS


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tau", type=float, default=0.3)
    ap.add_argument("--min-time", type=float, default=0.5, help="seconds per timed call (best of 3)")
    args = ap.parse_args()
    params = ControlParams(tau=args.tau)
    cfg = {"min_time": args.min_time, "repeat": 3}
    J, B = params.n_decisions, len(BETAS)

    lt = bench.learning_episodes(cfg, params)
    vt = bench.validation_flows(cfg, params)
    t_learnB, t_learn1 = lt["learning"][0], lt["learning_1beta"][0]
    t_eval1, t_eval83, t_paper = vt["validation_1policy"][0], vt["validation"][0], vt["paper_validation"][0]
    learner = (t_learnB - t_learn1) / (B - 1)

    us = 1e6
    print(f"tau = {params.tau:g}: {J} decisions per episode; each timing >= {args.min_time:g} s, best of 3")
    print(f"  learning, 1 beta              : {t_learn1 * us:8.1f} us/episode  ({1 / t_learn1:,.0f} episodes/s)")
    print(f"  learning, {B} betas on 1 flow  : {t_learnB * us:8.1f} us/episode  "
          f"({t_learnB / t_learn1:.2f} x one beta, {B / t_learnB:,.0f} learner-episodes/s)")
    print(f"  each further learner          : {learner * us:8.2f} us/episode ({learner / J * 1e9:.0f} ns/decision)")
    print(f"  evaluation of 1 policy        : {t_eval1 * us:8.1f} us/episode")
    print(f"  evaluation of 83 policies     : {t_eval83 * us:8.1f} us/flow (81 heuristics, naive, passive)")
    print(f"  ratio learning / evaluation episode (1 beta): {t_learn1 / t_eval1:.2f}")

    cores = os.cpu_count() or 1
    one = bench.paper_protocol(t_learnB, t_paper, 2.0, 1)
    many = bench.paper_protocol(t_learnB, t_paper, 2.0, cores)  # perfect scaling assumed here
    P = bench.PAPER_PROTOCOL
    print(f"paper protocol at tau = {params.tau:g}: {B} betas x {P['runs']} runs x {P['episodes']:,} episodes, "
          f"{P['validate']:,} validation flows of {one['policies']} policies")
    print(f"  learning   : {one['learning_min']:6.1f} min on 1 core, {many['learning_min']:6.1f} min on {cores} cores")
    print(f"  validation : {one['validation_min']:6.1f} min on 1 core, {many['validation_min']:6.1f} min on {cores} cores")
    without = B * P["runs"] * P["episodes"] * t_learn1 / 60 / cores + many["validation_min"]
    print(f"  total      : {many['total_min']:6.1f} min on {cores} cores, perfect scaling (one flow per episode "
          f"shared by the {B} betas; without sharing: {without:.0f} min); "
          f"`python -m lagpair bench` measures the scaling")


if __name__ == "__main__":
    main()
