"""How much of a validation's work the policies share: the case for prefix-shared evaluation (issue 15).

A validation plays every distinct learned policy of a study and the 81 heuristics on the same flows.  On one
flow all of them start from the same state; those that choose the same action there follow the same
trajectory until they next disagree.  Grouping them, decision by decision, plays each distinct branch once:
this script counts the branches on the first flows of stream "validation" (seed 0) with the policies of the
committed paper-scale studies (``book/data/paper``), per tau of the grid, and prints the ratio of the
policy decisions a validation plays now (policies x decisions) to the branches a shared one would play, and
that ratio over the whole grid weighted by each tau's work.  The branches are followed with the kernel's
own step (``linear.decision``), so a shared evaluation would give the same numbers bit for bit.

Not a test, and no timing: a count.  Usage: ``python benchmarks/bench_validation_sharing.py [--flows N]``.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lagpair.config import TAU_GRID
from lagpair.linear import allocate_realizations, decision, first_observation, realize
from lagpair.policies import all_heuristics
from lagpair.reproduce import study_path
from lagpair.sampling import block_generator
from lagpair.study import Study

DATA = Path(__file__).resolve().parent.parent / "book" / "data" / "paper"


def branches(policies, params, n_flows: int, seed: int = 0) -> float:
    """Mean number of distinct (policy prefix) branches per flow over the first ``n_flows`` validation flows."""
    model = params.model()
    re = allocate_realizations(model, lanes=1)
    rng = block_generator(seed, "validation", 0)
    total = 0
    for _ in range(n_flows):
        realize(rng, model, re, 1)
        G, Phi, Psi, theta = re.G[0], re.Phi[0], re.Psi[0], re.theta[0]
        rx, ry = np.cos(theta), np.sin(theta)
        groups = [(np.arange(len(policies)), rx, ry, first_observation(model, G, rx, ry))]
        for j in range(params.n_decisions):
            total += len(groups)
            after = []
            for members, x, y, s in groups:
                actions = policies[members, s]
                for a in np.unique(actions):
                    s_next, nx, ny, _ = decision(model, G, Phi, Psi, j, x, y, int(a))
                    after.append((members[actions == a], nx, ny, s_next))
            groups = after
    return total / n_flows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flows", type=int, default=30, help="validation flows counted per tau")
    args = ap.parse_args()
    now_total = shared_total = 0.0
    for tau in TAU_GRID:
        st = Study.load(study_path(DATA, tau))
        policies = np.vstack([np.unique(st.policies.reshape(-1, st.policies.shape[-1]), axis=0), all_heuristics()])
        J = st.params.n_decisions
        shared = branches(policies, st.params, args.flows)
        now_total += len(policies) * J
        shared_total += shared
        print(f"tau = {tau:g}: {len(policies)} policies x {J} decisions = {len(policies) * J:,} per flow; "
              f"{shared:,.0f} branches: ratio {len(policies) * J / shared:.2f}")
    print(f"whole grid, weighted by the work per flow: ratio {now_total / shared_total:.2f} "
          f"({args.flows} flows per tau)")


if __name__ == "__main__":
    main()
