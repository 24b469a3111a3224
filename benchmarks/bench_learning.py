"""Cost of Q-learning episodes vs plain policy-evaluation episodes, and the paper's protocol extrapolated.

    python benchmarks/bench_learning.py [--episodes 5000] [--tau 0.3]

Prints: the time per episode of one learner (flow + interval maps + 19
learning decisions), of B learners sharing each flow, of a plain evaluation
of one policy (``evaluation.evaluate``, flow + maps + 19 greedy decisions),
the learning decisions alone, and what the paper's protocol (K = 100 runs of
E = 50,000 episodes for each of the betas of ``protocol.BETAS``, V = 100,000
validation flows) costs on this machine, one core and n cores.  Timings are
wall-clock on a machine that may be shared: run it alone for clean figures.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
from numba import njit

from lagpair.actions import RELATIVE, SWIMMERS
from lagpair.evaluation import evaluate
from lagpair.learning import GAMMA, SCHEDULE_SCALE, SCHEDULE_START, learn, learn_episode
from lagpair.linear import interval_maps
from lagpair.params import ControlParams
from lagpair.policies import all_heuristics, naive
from lagpair.protocol import BETAS, PAPER_SCALE
from lagpair.sampling import block_generator, draw_realization


def best_of(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=5000)
    ap.add_argument("--tau", type=float, default=0.3)
    args = ap.parse_args()
    E = args.episodes
    params = ControlParams(tau=args.tau)
    J = params.n_decisions
    B = len(BETAS)

    # warm up (compile or load the numba caches)
    learn(0.0, params, episodes=10)
    learn(list(BETAS), params, episodes=10)
    evaluate(naive(), params, n_flows=10)

    t_learn1 = best_of(lambda: learn(0.3, params, episodes=E)) / E
    t_learnB = best_of(lambda: learn(list(BETAS), params, episodes=E)) / E
    t_eval1 = best_of(lambda: evaluate(naive(), params, n_flows=E)) / E
    t_eval81 = best_of(lambda: evaluate(all_heuristics(), params, n_flows=E)) / E

    # the learning decisions alone, on precomputed maps
    fp, steps = params.flow, params.steps
    rng = block_generator(0, "diagnostics", 0)
    amps = np.empty((params.n_steps + 1, 4, 2))
    n_maps = 200
    G, Phi, Psi = (np.empty((n_maps, J, 2, 2)) for _ in range(3))
    thetas = np.empty(n_maps)
    for i in range(n_maps):
        x0, y0, thetas[i] = draw_realization(rng, fp.L, fp.sigma, fp.decay, fp.noise, amps)
        interval_maps(amps, fp.k, fp.dt, x0, y0, steps, G[i], Phi[i], Psi[i])
    Q = np.full((16, 15), 0.0)
    visits = np.zeros((16, 15), dtype=np.int64)
    sv = np.zeros(16, dtype=np.int64)
    u = np.random.default_rng(0).random((J, 2))
    offset = SCHEDULE_START ** (1 / GAMMA)

    @njit
    def decisions(G, Phi, Psi, thetas, Q, visits, sv, u, relative, swimmers, steps, dt, f, c, lam, T, tau, gamma,
                  scale, offset, repeat):
        total = 0.0
        for _ in range(repeat):
            for i in range(G.shape[0]):
                rl, re = learn_episode(G[i], Phi[i], Psi[i], thetas[i], Q, visits, sv, u, 0.3, relative, swimmers,
                                       steps, dt, f, c, lam, T, tau, gamma, scale, offset)
                total += rl
        return total

    args = (G, Phi, Psi, thetas, Q, visits, sv, u, RELATIVE, SWIMMERS, steps, fp.dt, params.f, params.c,
            params.lam_norm, params.T_max, params.tau, GAMMA, SCHEDULE_SCALE, offset)
    decisions(*args, 1)
    repeat = 50
    t_dec = best_of(lambda: decisions(*args, repeat)) / (n_maps * repeat)  # per episode of J decisions

    us = 1e6
    print(f"tau = {params.tau:g}: {J} decisions per episode; {E} episodes per timing (best of 3)")
    print(f"  learning, 1 beta             : {t_learn1 * us:8.1f} us/episode  ({1 / t_learn1:,.0f} episodes/s)")
    print(f"  learning, {B} betas on 1 flow : {t_learnB * us:8.1f} us/episode  "
          f"({t_learnB / t_learn1:.2f} x one beta, {B / t_learnB:,.0f} learner-episodes/s)")
    print(f"  evaluation of 1 policy       : {t_eval1 * us:8.1f} us/episode")
    print(f"  evaluation of 81 heuristics  : {t_eval81 * us:8.1f} us/flow")
    print(f"  learning decisions alone     : {t_dec * us:8.2f} us/episode ({t_dec / J * 1e9:.0f} ns/decision, "
          f"inside one numba loop)")
    print(f"  ratio learning / evaluation episode (1 beta): {t_learn1 / t_eval1:.2f}")

    K, Ep, V = PAPER_SCALE["seeds"], PAPER_SCALE["episodes"], PAPER_SCALE["validate"]
    t_learning = K * Ep * t_learnB
    # validation: one flow pass with B*K learned + 81 heuristic policies
    per_policy = max(t_eval81 - t_eval1, 0.0) / 80
    t_valid = V * (t_eval1 + (B * K + 81) * per_policy)
    cores = os.cpu_count() or 1
    print(f"paper protocol at tau = {params.tau:g}: {B} betas x {K} runs x {Ep:,} episodes, {V:,} validation flows")
    print(f"  learning   : {t_learning / 60:6.1f} min on 1 core, {t_learning / 60 / cores:6.1f} min on {cores} cores")
    print(f"  validation : {t_valid / 60:6.1f} min on 1 core, {t_valid / 60 / cores:6.1f} min on {cores} cores")
    print(f"  total      : {(t_learning + t_valid) / 60 / cores:6.1f} min on {cores} cores "
          f"(one flow per episode shared by the {B} betas; without sharing: "
          f"{(B * K * Ep * t_learn1 + t_valid) / 60 / cores:.0f} min)")


if __name__ == "__main__":
    main()
