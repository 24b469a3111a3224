"""How much of a validation's work the policies share, and whether sharing it pays: prefix-shared evaluation.

A validation plays every distinct learned policy of a study and the 81 heuristics on the same flows.  On one
flow all of them start from the same state; those that choose the same action there follow the same
trajectory until they next disagree.  Grouping them, decision by decision, plays each distinct branch once.
This script (1) counts the branches on the first flows of stream "validation" (seed 0) with the policies of
the committed paper-scale studies (``book/data/paper``), per tau of the grid, and prints the ratio of the
policy decisions a validation plays (policies x decisions) to the branches a shared one plays, and that
ratio over the whole grid weighted by each tau's work; (2) with ``--time``, times a prefix-shared kernel
(:func:`shared_episodes`, written here, not in the package) against the package's
``evaluation.policy_episodes`` on the same stored flows, in alternation, and prints the ratio of the best
times, after checking that both give the same bits.

Measured: the decisions fall 1.4x to 11x, yet the shared kernel is no faster, since
grouping a policy (reading its action and sorting it by action) costs about what its decision costs.  That is
why the package evaluates the policies side by side.  Usage:
``python benchmarks/bench_validation_sharing.py [--flows N] [--time] [--repeat R]``.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from lagpair._runtime.jit import jit
from lagpair.study.config import TAU_GRID
from lagpair.model.linear import allocate_realizations, decision, first_observation, log_length, realize, rescale
from lagpair.control.policies import all_heuristics
from lagpair.study.reproduce import study_path
from lagpair.model.rewards import energy_reward, separation_reward
from lagpair.model.sampling import block_generator
from lagpair.analyses.search import _episodes_on_maps, flow_set
from lagpair.study.result import Study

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


@jit
def shared_episodes(model, G, Phi, Psi, theta, policies, out_lambda, out_E, out_counts, v):
    """``evaluation.policy_episodes`` with each distinct branch played once: the prefix-shared evaluation.

    S = ``model.n_states``: the tables are over the states of the model's observation model
    (:func:`lagpair.model.linear.observe_model`, through :func:`lagpair.model.linear.decision`).

    Every policy starts from the same R = (cos theta, sin theta) and state; policies
    that choose the same action in the same state follow the same trajectory
    until they first disagree.  So the policies that have so far chosen the same
    actions are kept as a group (a contiguous range of a permutation ``order``);
    at each decision a group is split by the action its members choose (a
    counting sort over the actions) and each branch takes one
    :func:`lagpair.model.linear.decision`, :func:`lagpair.model.linear.rescale` and adds the
    interval's steps to its count of ``model.swimmers[a]`` agents swimming.  A
    branch of one policy leaves the groups for the list of policies that go
    alone, each stepped in place.  The same operations on the same numbers as
    each policy alone, so the same bits, with fewer decisions when policies
    agree (:func:`branches` counts how many).  R is
    never renormalized, so R_lambda is read off the final length (Eq.
    totalRlambda), R_E off the steps spent with 1 and 2 agents swimming (Eq. rE
    summed).  Writes out_lambda[p, v], out_E[p, v] and, if ``out_counts`` is not
    empty, the steps with 0, 1, 2 swimmers into out_counts[p, v].  Checked here
    against the package's kernel, bit for bit, on every flow it is timed on.

    The groups' arrays hold two slots, those of decision j and those after it
    (slot j % 2 and the other); no array is passed to a helper inside the loops
    (numba would count references to it at every call).
    """
    P = policies.shape[0]
    if P == 0:
        return
    A = model.relative.shape[0]
    J = model.steps.shape[0]
    order = np.arange(P)
    sorted_ = np.empty(P, dtype=np.int64)
    chosen = np.empty(P, dtype=np.int64)
    n_chose = np.empty(A, dtype=np.int64)
    place = np.empty(A, dtype=np.int64)
    # the groups: R, state, 2^200 scale, steps with 0, 1, 2 swimmers, members order[first:end]
    R = np.empty((2, 2, P))
    state = np.empty((2, P), dtype=np.int64)
    scale = np.empty((2, P), dtype=np.int64)
    counts = np.empty((2, 3, P), dtype=np.int64)
    first_m = np.empty((2, P), dtype=np.int64)
    end_m = np.empty((2, P), dtype=np.int64)
    # the policies that go alone: the same, the policy and a copy of its table (read in order, not scattered)
    alone = np.empty(P, dtype=np.int64)
    table = np.empty((P, policies.shape[1]), dtype=np.int64)
    ax = np.empty(P)
    ay = np.empty(P)
    astate = np.empty(P, dtype=np.int64)
    ascale = np.empty(P, dtype=np.int64)
    acounts = np.empty((3, P), dtype=np.int64)
    n_alone = 0
    c0 = np.cos(theta)
    s0 = np.sin(theta)
    first = first_observation(model, G, c0, s0)
    # one group of every policy (a lone policy leaves it at the first decision)
    R[0, 0, 0], R[0, 1, 0], state[0, 0], scale[0, 0] = c0, s0, first, 0
    for e in range(3):
        counts[0, e, 0] = 0
    first_m[0, 0] = 0
    end_m[0, 0] = P
    n_groups = 1
    for j in range(J):
        n_j = model.steps[j]
        for q in range(n_alone):
            a = table[q, astate[q]]
            s_next, x, y, _ = decision(model, G, Phi, Psi, j, ax[q], ay[q], a)
            x, y, shift = rescale(x, y)
            ax[q] = x
            ay[q] = y
            astate[q] = s_next
            ascale[q] += shift
            acounts[model.swimmers[a], q] += n_j
        now, nxt = j % 2, 1 - j % 2
        nn = 0
        for g in range(n_groups):
            lo, hi = first_m[now, g], end_m[now, g]
            s = state[now, g]
            for a in range(A):
                n_chose[a] = 0
            for m in range(lo, hi):
                a = policies[order[m], s]
                chosen[m] = a
                n_chose[a] += 1
            if n_chose[chosen[lo]] < hi - lo:  # the members disagree: sort them by action
                at = lo
                for a in range(A):
                    place[a] = at
                    at += n_chose[a]
                for m in range(lo, hi):
                    a = chosen[m]
                    sorted_[place[a]] = order[m]
                    place[a] += 1
                for m in range(lo, hi):
                    order[m] = sorted_[m]
            at = lo
            for a in range(A):
                size = n_chose[a]
                if size == 0:
                    continue
                s_next, x, y, _ = decision(model, G, Phi, Psi, j, R[now, 0, g], R[now, 1, g], a)
                x, y, shift = rescale(x, y)
                if size == 1:
                    alone[n_alone], ax[n_alone], ay[n_alone], astate[n_alone] = order[at], x, y, s_next
                    for e in range(policies.shape[1]):
                        table[n_alone, e] = policies[order[at], e]
                    ascale[n_alone] = scale[now, g] + shift
                    for e in range(3):
                        acounts[e, n_alone] = counts[now, e, g]
                    acounts[model.swimmers[a], n_alone] += n_j
                    n_alone += 1
                else:
                    R[nxt, 0, nn], R[nxt, 1, nn], state[nxt, nn] = x, y, s_next
                    scale[nxt, nn] = scale[now, g] + shift
                    for e in range(3):
                        counts[nxt, e, nn] = counts[now, e, g]
                    counts[nxt, model.swimmers[a], nn] += n_j
                    first_m[nxt, nn] = at
                    end_m[nxt, nn] = at + size
                    nn += 1
                at += size
        n_groups = nn
    last = J % 2
    start = 0.5 * np.log(c0 * c0 + s0 * s0)
    for q in range(n_alone):
        p = alone[q]
        out_lambda[p, v] = separation_reward(log_length(ax[q], ay[q], ascale[q]) - start, model.T_max)
        out_E[p, v] = energy_reward((acounts[1, q] + 2 * acounts[2, q]) * model.dt, model.lam_norm, model.T_max)
        if out_counts.shape[0] > 0:
            for e in range(3):
                out_counts[p, v, e] = acounts[e, q]
    for g in range(n_groups):
        r_lambda = separation_reward(log_length(R[last, 0, g], R[last, 1, g], scale[last, g]) - start, model.T_max)
        r_E = energy_reward((counts[last, 1, g] + 2 * counts[last, 2, g]) * model.dt, model.lam_norm, model.T_max)
        for m in range(first_m[last, g], end_m[last, g]):
            p = order[m]
            out_lambda[p, v] = r_lambda
            out_E[p, v] = r_E
            if out_counts.shape[0] > 0:
                for e in range(3):
                    out_counts[p, v, e] = counts[last, e, g]





@jit
def _shared_on_maps(model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    no_counts = np.zeros((0, 0, 3), dtype=np.int64)
    for v in range(theta.shape[0]):
        shared_episodes(model, G[v], Phi[v], Psi[v], theta[v], policies, out_lambda, out_E, no_counts, v)


def timed(policies, params, n_flows: int, repeat: int) -> tuple[float, float]:
    """Best seconds of (the package's kernel, the shared kernel) over ``repeat`` alternated runs on the same
    stored flows (``search.flow_set``), the first of each discarded (compilation); the same bits checked."""
    flows = flow_set(params, n_flows=n_flows, seed=0)
    model = params.model()
    P = policies.shape[0]
    best = [np.inf, np.inf]
    maps = (model, flows.G, flows.Phi, flows.Psi, flows.theta, policies)
    for r in range(repeat + 1):
        side = np.empty((P, n_flows)), np.empty((P, n_flows))
        t = time.perf_counter()
        _episodes_on_maps(*maps, *side)  # the jitted loop of search.evaluate_on, without its checks
        t_side = time.perf_counter() - t
        out_lambda, out_E = np.empty((P, n_flows)), np.empty((P, n_flows))
        t = time.perf_counter()
        _shared_on_maps(*maps, out_lambda, out_E)
        t_shared = time.perf_counter() - t
        if not (np.array_equal(out_lambda, side[0]) and np.array_equal(out_E, side[1])):
            raise SystemExit("the shared kernel does not give the package's bits")
        if r:
            best = [min(best[0], t_side), min(best[1], t_shared)]
    return best[0], best[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flows", type=int, default=30, help="validation flows counted per tau")
    ap.add_argument("--time", action="store_true", help="also time the shared kernel against the package's")
    ap.add_argument("--repeat", type=int, default=10, help="alternated timing runs per tau (with --time)")
    ap.add_argument("--time-flows", type=int, default=128, help="stored flows each timing run plays")
    args = ap.parse_args()
    now_total = shared_total = 0.0
    t_side_total = t_shared_total = 0.0
    for tau in TAU_GRID:
        st = Study.load(study_path(DATA, tau))
        policies = np.vstack([np.unique(st.policies.reshape(-1, st.policies.shape[-1]), axis=0), all_heuristics()])
        J = st.params.n_decisions
        shared = branches(policies, st.params, args.flows)
        now_total += len(policies) * J
        shared_total += shared
        line = (f"tau = {tau:g}: {len(policies)} policies x {J} decisions = {len(policies) * J:,} per flow; "
                f"{shared:,.0f} branches: ratio {len(policies) * J / shared:.2f}")
        if args.time:
            t_side, t_shared = timed(np.ascontiguousarray(policies), st.params, args.time_flows, args.repeat)
            t_side_total += t_side
            t_shared_total += t_shared
            line += (f"; time per flow side by side {t_side / args.time_flows * 1e6:.0f} us, shared "
                     f"{t_shared / args.time_flows * 1e6:.0f} us: speedup {t_side / t_shared:.2f}")
        print(line, flush=True)
    print(f"whole grid, weighted by the work per flow: ratio {now_total / shared_total:.2f} "
          f"({args.flows} flows per tau)")
    if args.time:
        print(f"whole grid, measured: speedup of the shared kernel {t_side_total / t_shared_total:.2f} "
              f"(best of {args.repeat} alternated runs of {args.time_flows} stored flows per tau)")


if __name__ == "__main__":
    main()
