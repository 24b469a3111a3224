"""Check that lagpair.study.baseline_kernels reproduces the package bit for bit -- AT ITS COMMIT ONLY.

    PYTHONPATH=. python benchmarks/verify_baseline.py

Compares ``baseline_learn`` with ``lagpair.control.learning.learn`` (Q, R_lambda, R_E)
and ``baseline_evaluate`` with ``lagpair.control.evaluation.evaluate`` (R_lambda, R_E)
with ``np.array_equal`` on small sizes, several seeds, runs and decision times.
It passed on the package of ``baseline_kernels.BASELINE_COMMIT`` (the record is
in the commit that added both files).  Once the package's kernels are rewritten
the numbers may differ at round-off, so this is a record and a tool, not a test.
Exit status 0 if everything is equal, 1 otherwise.
"""
from __future__ import annotations

import sys

import numpy as np

from lagpair.control.evaluation import evaluate
from lagpair.control.learning import learn
from lagpair.model.params import ControlParams
from lagpair.control.policies import all_heuristics, naive, passive
from lagpair.study import baseline_kernels as base
from lagpair.study.config import BETAS


def main() -> int:
    ok = True
    policies = np.vstack([all_heuristics(), naive(), passive()])
    rng = np.random.default_rng(1)
    policies = np.vstack([policies, rng.integers(0, 15, size=(20, 16))])  # and some arbitrary tables
    for tau in (0.3, 0.25, 0.4, 0.01):
        params = ControlParams(tau=tau)
        episodes = 600 if tau >= 0.1 else 40  # 600: two full blocks of 256 and a partial one
        for seed, run in ((0, 0), (0, 3), (7, 1)):
            lr = learn(list(BETAS), params, episodes=episodes, seed=seed, run=run)
            Q, R_l, R_e = base.baseline_learn(list(BETAS), params, episodes, seed=seed, run=run)
            same = (np.array_equal(lr.Q, Q) and np.array_equal(lr.R_lambda, R_l) and np.array_equal(lr.R_E, R_e))
            ok &= same
            print(f"learn    tau={tau:<5g} 12 betas x {episodes} episodes seed={seed} run={run}: "
                  f"{'bit for bit' if same else 'DIFFERENT'}")
        for seed in (0, 5):
            n_flows = 600 if tau >= 0.1 else 40
            ev = evaluate(policies, params, n_flows=n_flows, seed=seed)
            R_l, R_e = base.baseline_evaluate(policies, params, n_flows, seed=seed)
            same = np.array_equal(ev.R_lambda, R_l) and np.array_equal(ev.R_E, R_e)
            ok &= same
            print(f"evaluate tau={tau:<5g} {policies.shape[0]} policies x {n_flows} flows seed={seed}: "
                  f"{'bit for bit' if same else 'DIFFERENT'}")
    # q0 per learner and gamma, as learn accepts them
    params = ControlParams()
    lr = learn([0.0, 0.5], params, episodes=300, seed=2, run=1, q0=[0.0, 2.0], gamma=0.7)
    Q, R_l, R_e = base.baseline_learn([0.0, 0.5], params, 300, seed=2, run=1, q0=[0.0, 2.0], gamma=0.7)
    same = np.array_equal(lr.Q, Q) and np.array_equal(lr.R_lambda, R_l) and np.array_equal(lr.R_E, R_e)
    ok &= same
    print(f"learn    q0=(0, 2) gamma=0.7 2 betas x 300 episodes: {'bit for bit' if same else 'DIFFERENT'}")
    print("ALL EQUAL" if ok else "MISMATCH")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
