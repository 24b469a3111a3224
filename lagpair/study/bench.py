r"""The speed benchmark behind ``python -m lagpair bench --json``.

    python -m lagpair.study.bench [--json] [--quick]

One run times, on the same machine and in the same process:

* **the package's current kernels**: a learning episode of the 12 betas of
  ``config.BETAS`` sharing each flow (``learning.learn``, tau = 0.3), and a
  validation flow of the 81 heuristics + naive + passive (``evaluation.evaluate``);
* **the frozen baseline**: the same two workloads run by
  :mod:`lagpair.study.baseline_kernels`, a verbatim copy of the kernels of the
  commit before the rewrite;
* **the plain-NumPy reference** learner ``learning.learn_reference`` on a few episodes;
* **the pair episodes**: an episode of naive in the rough flow's controlled pair
  (:mod:`lagpair.extensions.rough_pair`, ``PairControl()``: 12 shells, the proportional protocol,
  T_max = 16 eddy times) and one in the smooth flow's two-particle model (``evaluate(..., model="pair")``,
  the paper's tau = 0.3 and T_max), timed as one group;
* **parallel scaling**: the same learning sweep (4 runs of 12 betas, via
  ``joblib.Parallel`` over ``learn(..., run=k)`` as the study does) on 1 and on 2 processes;

and extrapolates the paper's protocol at tau = 0.3 from these measured slices.

Method: every function is called once on a tiny size first (numba compiles or
loads its cache, joblib starts its workers), then its size is grown (in whole
blocks of ``sampling.BLOCK`` realizations) until one call lasts at least
``min_time`` (0.5 s), and the best of ``repeat`` (5) calls is kept
(``time.perf_counter``).  A workload and its baseline are timed in turn
(current, baseline, current, baseline, ...), so that a busy spell of a shared
machine slows both and their ratio holds.  Timings are wall-clock: on a shared
machine they are noisy (the 1-minute load average is recorded at start and
end); quote figures from a quiet machine.  Speed is measured here, not tested.
A full run takes about 50 s on 2 cores (the pair episodes about 8 s of it), ``quick=True`` a few seconds.

The paper's protocol (``"paper_protocol_min"``): K = 100 runs x E = 50,000
episodes of the 12 betas sharing each flow, then V = 100,000 validation flows
of P = 12 x 100 + 81 = 1281 policies (the 81 heuristics and at most one
distinct learned policy per (run, beta): the upper bound).  With n =
:func:`lagpair._runtime.resources.cpu_count` processes (the CPUs this process may use),

.. math::  T = \frac{\lceil K/n\rceil\, E\, t_{\rm ep} + (V/n)\, t_{\rm val}(P)}{\eta},
           \qquad \eta = \min(1, s_2/2)\ (n \ge 2), \quad \eta = 1\ (n = 1),

where t_ep is ``learning_episode_us``, t_val(P) the measured time per flow of
``evaluate`` on P = 1281 policies (the heuristics and 1200 fixed random
tables, which cost what learned tables cost: ``"paper_validation_flow_us"``), and
s_2 = ``parallel_scaling``, the measured throughput of 2 processes against 1,
taken to hold per process for n processes.  Not included: process start-up
and the moment reductions of ``protocol.validate_policies`` (a few seconds).
"""
from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import platform
import sys
import time

import numba
import numpy as np

import lagpair

from lagpair.control.evaluation import evaluate
from lagpair.control.learning import learn, learn_reference, learn_taus
from lagpair.model.params import ControlParams
from lagpair.control.policies import all_heuristics, naive, passive
from lagpair.study.config import BETAS, TAU_GRID
from lagpair._runtime.resources import cpu_count
from lagpair.model.sampling import BLOCK
from lagpair.study import baseline_kernels
from lagpair.study.cluster import WORKERS, dask_available, measure_task_overhead, project, validation_chunks

__all__ = ["KEYS", "PAPER_PROTOCOL", "main", "run_benchmarks"]

#: Decision time of every workload (the paper's main tau).
TAU = 0.3
#: The paper's protocol at one tau (Sec. 3): runs per beta, episodes per run, validation flows.
PAPER_PROTOCOL = {"runs": 100, "episodes": 50_000, "validate": 100_000}
#: Keys of the result that are always present (the Dask overhead is null without the cluster extra).
KEYS = ("learning_episode_us", "validation_flow_us", "speedup_vs_baseline_learning",
        "speedup_vs_baseline_validation", "speedup_vs_numpy_learning", "parallel_scaling", "paper_protocol_min",
        "all_tau_learning_speedup", "task_overhead_ms", "cluster_efficiency_100", "rough_pair_episode_us",
        "smooth_pair_episode_us", "rough_vs_smooth_pair_episode")
#: Runs of the parallel-scaling sweep.
SWEEP_RUNS = 4

_FULL = {"min_time": 0.5, "repeat": 5, "reference_min_time": 0.5, "reference_repeat": 2, "sweep_min_time": 1.5,
         "sweep_repeat": 3}
_QUICK = {"min_time": 0.02, "repeat": 1, "reference_min_time": 0.02, "reference_repeat": 1, "sweep_min_time": 0.05,
          "sweep_repeat": 1}


# ---------------------------------------------------------------------------
# timing
# ---------------------------------------------------------------------------

def _best(fn, n: int, repeat: int) -> float:
    """Best wall time (s) of ``repeat`` calls fn(n)."""
    times = []
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        fn(n)
        times.append(time.perf_counter() - t0)
    return min(times)


def _size(fn, min_time: float, step: int = BLOCK, n0: int | None = None) -> tuple[int, float]:
    """(n, seconds): a size n (a multiple of ``step``) at which one call fn(n) lasts >= min_time, and that call's time.

    Starts from ``fn(n0)`` (default ``step``); fn must already be warm.
    """
    n = step if n0 is None else n0
    t = _best(fn, n, 1)
    while t < min_time:
        grow = 1.25 * min_time / max(t, 1e-6)
        n = max(n + step, step * math.ceil(n * grow / step))
        t = _best(fn, n, 1)
    return n, t


def _time_group(fns: dict, min_time: float, repeat: int, step: int = BLOCK, n0: int | None = None) -> dict:
    """{name: (seconds per unit, n)} for each fn(n) of ``fns``, each sized by :func:`_size`, best of ``repeat``.

    The repeats go round-robin over the group (a, b, c, a, b, c, ...), so that a busy spell of a
    shared machine slows every member, not just one: the ratios within a group are what matter.
    """
    sized = {name: _size(fn, min_time, step, n0) for name, fn in fns.items()}
    best = {name: t for name, (_, t) in sized.items()}
    for _ in range(repeat - 1):
        for name, fn in fns.items():
            best[name] = min(best[name], _best(fn, sized[name][0], 1))
    return {name: (best[name] / sized[name][0], sized[name][0]) for name in fns}


def _params() -> ControlParams:
    return ControlParams(tau=TAU)


def validation_policies() -> np.ndarray:
    """The validation workload: the 81 heuristics, naive and passive, (83, 16)."""
    return np.vstack([all_heuristics(), naive(), passive()])


def paper_validation_policies() -> np.ndarray:
    """The paper's validation set, upper bound: 12 x 100 fixed random tables and the 81 heuristics, (1281, 16)."""
    n_learned = len(BETAS) * PAPER_PROTOCOL["runs"]
    tables = np.random.default_rng(20230101).integers(0, 15, size=(n_learned, 16)).astype(np.int64)
    return np.vstack([tables, all_heuristics()])


# ---------------------------------------------------------------------------
# one function per figure
# ---------------------------------------------------------------------------

def learning_episodes(cfg, params, base=None) -> dict:
    """Seconds per learning episode, timed as one group: {name: (s, episodes timed)}.

    "learning": ``learning.learn(BETAS, params)``, the 12 betas sharing each flow;
    "learning_1beta": the same with beta = 0 alone; "baseline_learning": the frozen
    ``baseline_learn`` on the 12 betas (if ``base``, the baseline module, is given).
    """
    betas = list(BETAS)
    fns = {"learning": lambda n: learn(betas, params, episodes=n),
           "learning_1beta": lambda n: learn([0.0], params, episodes=n)}
    if base is not None:
        fns["baseline_learning"] = lambda n: base.baseline_learn(betas, params, n)
    for fn in fns.values():
        fn(2)  # compile, or load numba's cache
    return _time_group(fns, cfg["min_time"], cfg["repeat"])


def all_tau_learning(cfg) -> dict:
    """Seconds per learning episode of the whole tau grid (``config.TAU_GRID``, the 12 betas), timed as one
    group: "grid_one_pass", every tau on one flow pass (:func:`lagpair.control.learning.learn_taus`, what a
    reproduction's learning task does) and "grid_per_tau", one :func:`lagpair.control.learning.learn` per tau."""
    betas = list(BETAS)
    grid = [ControlParams(tau=t) for t in TAU_GRID]
    fns = {"grid_one_pass": lambda n: learn_taus(betas, grid, episodes=n),
           "grid_per_tau": lambda n: [learn(betas, p, episodes=n) for p in grid]}
    for fn in fns.values():
        fn(2)
    return _time_group(fns, cfg["min_time"], cfg["repeat"])


def validation_flows(cfg, params, base=None) -> dict:
    """Seconds per validation flow, timed as one group: {name: (s, flows timed)}.

    "validation": ``evaluation.evaluate`` of the 81 heuristics + naive + passive;
    "validation_1policy": naive alone (about the flow's own cost); "paper_validation":
    the paper's 1281 policies (:func:`paper_validation_policies`); "baseline_validation":
    the frozen ``baseline_evaluate`` of the 83 policies (if ``base`` is given).
    """
    pol, one, paper = validation_policies(), naive()[None, :], paper_validation_policies()
    fns = {"validation": lambda n: evaluate(pol, params, n_flows=n),
           "validation_1policy": lambda n: evaluate(one, params, n_flows=n),
           "paper_validation": lambda n: evaluate(paper, params, n_flows=n)}
    if base is not None:
        fns["baseline_validation"] = lambda n: base.baseline_evaluate(pol, params, n)
    for fn in fns.values():
        fn(2)
    return _time_group(fns, cfg["min_time"], cfg["repeat"])


def pair_episodes(cfg) -> dict:
    """Seconds per episode of naive, timed as one group: {name: (s, episodes timed)}.

    "rough_pair": :func:`lagpair.extensions.rough_pair.evaluate` with ``PairControl()`` (12 shells, the
    proportional protocol, its window of shells); "smooth_pair": ``evaluation.evaluate(..., model="pair")``,
    the smooth flow's two-particle model at the paper's tau = 0.3.  Sizes grow in steps of 8 episodes.
    """
    from lagpair.extensions import rough_pair

    one = naive()[None, :]
    control = rough_pair.PairControl()
    smooth = ControlParams(tau=TAU)
    fns = {"rough_pair": lambda n: rough_pair.evaluate(one, control, n_episodes=n),
           "smooth_pair": lambda n: evaluate(one, smooth, n_flows=n, model="pair")}
    for fn in fns.values():
        fn(2)
    return _time_group(fns, cfg["min_time"], cfg["repeat"], step=8, n0=8)


def reference_learning_episode(cfg, params) -> tuple[float, int]:
    """(s per episode, episodes timed) of the plain-NumPy ``learning.learn_reference`` on the 12 betas."""
    betas = list(BETAS)

    def fn(n):
        return learn_reference(betas, params, episodes=n, maps="numpy")

    fn(1)
    return _time_group({"reference": fn}, cfg["reference_min_time"], cfg["reference_repeat"], step=1, n0=1)[
        "reference"]


def _sweep_run(params, episodes: int, run: int):
    """One run of the sweep, as the study runs it: all betas on the flows of (seed 0, run); returns Q."""
    return learn(list(BETAS), params, episodes=episodes, seed=0, run=run).Q


def _warm_worker(params, seconds: float):
    """Load the learner in a worker (numba cache) and stay busy, so that the next task goes to another worker."""
    learn(list(BETAS), params, episodes=2)
    time.sleep(seconds)


def _sweep(params, episodes: int, n_jobs: int, runs: int = SWEEP_RUNS):
    from joblib import Parallel, delayed

    # the importable lagpair.study.bench._sweep_run, also under ``python -m lagpair.study.bench`` (where this module is
    # __main__, whose functions joblib would ship by value: that made the 2-process sweep twice as slow)
    run_one = importlib.import_module("lagpair.study.bench")._sweep_run

    return Parallel(n_jobs=n_jobs)(delayed(run_one)(params, episodes, k) for k in range(runs))


def parallel_scaling(cfg, params, episode_s: float) -> tuple[float, int, float, float]:
    """(t_1 / t_2, episodes per run, t_1, t_2): the 4-run learning sweep on 1 and on 2 joblib processes.

    The episodes per run are chosen from ``episode_s`` so that the 1-process sweep lasts >= sweep_min_time;
    the two are timed in turn, best of ``sweep_repeat`` each.
    """
    from joblib import Parallel, delayed

    warm = importlib.import_module("lagpair.study.bench")._warm_worker  # by reference (see _sweep)
    episodes = BLOCK * max(1, math.ceil(cfg["sweep_min_time"] / (SWEEP_RUNS * episode_s * BLOCK)))
    Parallel(n_jobs=2)(delayed(warm)(params, 0.3) for _ in range(2))  # start both workers, load their caches
    t1 = t2 = math.inf
    for _ in range(cfg["sweep_repeat"]):
        t1 = min(t1, _best(lambda n: _sweep(params, n, n_jobs=1), episodes, 1))
        t2 = min(t2, _best(lambda n: _sweep(params, n, n_jobs=2), episodes, 1))
    return t1 / t2, episodes, t1, t2


def paper_protocol(episode_s: float, paper_flow_s: float, scaling: float, n: int) -> dict:
    """The paper's protocol on ``n`` processes, from the measured slices (formula: module docstring)."""
    K, E, V = PAPER_PROTOCOL["runs"], PAPER_PROTOCOL["episodes"], PAPER_PROTOCOL["validate"]
    eta = min(1.0, scaling / 2.0) if n >= 2 else 1.0
    learning_s = math.ceil(K / n) * E * episode_s / eta
    validation_s = V / n * paper_flow_s / eta
    return {"learning_min": learning_s / 60, "validation_min": validation_s / 60,
            "total_min": (learning_s + validation_s) / 60, "processes": n, "efficiency": eta,
            "runs": K, "episodes": E, "validate": V, "policies": int(paper_validation_policies().shape[0]),
            "formula": "(ceil(K/n) E t_ep + (V/n) t_val(P)) / eta, eta = min(1, parallel_scaling/2)"}


def cluster_schedule(lt: dict, vt: dict, n_tasks: int = 200, workers=WORKERS) -> dict:
    r"""The simulated schedule of ``reproduce --scale paper`` as one task graph on 10, 100, 1000 workers.

    ``lt``, ``vt``: the timings of :func:`learning_episodes` and :func:`validation_flows` (tau = 0.3);
    ``n_tasks``: trivial tasks of :func:`lagpair.study.cluster.measure_task_overhead` (without the cluster
    extra the overhead is ``None`` and the schedule is simulated without it).  The graph
    (:func:`lagpair.study.cluster.reproduction_graph`): K learning tasks, each every (tau, beta) of its run on
    one flow pass of E episodes, then 2 ceil(V/F) validation tasks of F = ``scoring.TASK_FLOWS`` flows (the
    last of the selection and of the test flows shorter), each every tau's P = 1281 policies (upper
    bound), all waiting for every learning task.  A task's
    time is the flow's share of a measured episode (or validation flow), paid once, plus the rest
    scaled by the decisions of every tau of ``config.TAU_GRID`` against those of tau = 0.3:

    .. math::  t_{\rm learn} = E\,[t_f + (t_{\rm ep} - t_f)\, r], \quad
               t_{\rm val} = F\,[t_g + (t_{\rm val}(P) - t_g)\, r], \quad
               r = \textstyle\sum_\tau n(\tau) / n(0.3),

    t_f = t_ep1 - (t_ep - t_ep1)/11 (one beta's episode less one learner), t_g = t_val1 - (t_val(P) -
    t_val83)/(P - 83) (naive's flow less one policy).  Not included: composing the maps of each tau,
    shipping policies and results.  Also given: the largest chunk (a multiple of ``scoring.CHUNK``)
    at which 100 workers reach an efficiency of 0.8 (else ``scoring.CHUNK``, with ``"reaches_0.8"`` false).
    """
    from lagpair.study.validation import CHUNK, TASK_FLOWS

    K, E, V = PAPER_PROTOCOL["runs"], PAPER_PROTOCOL["episodes"], PAPER_PROTOCOL["validate"]
    P, P83 = paper_validation_policies().shape[0], validation_policies().shape[0]
    decisions = [ControlParams(tau=tau).n_decisions for tau in TAU_GRID]
    r = sum(decisions) / _params().n_decisions
    t_ep, t_ep1 = lt["learning"][0], lt["learning_1beta"][0]
    t_flow = min(t_ep, max(0.0, t_ep1 - (t_ep - t_ep1) / (len(BETAS) - 1)))
    t_val, t_val1 = vt["paper_validation"][0], vt["validation_1policy"][0]
    t_vflow = min(t_val, max(0.0, t_val1 - (t_val - vt["validation"][0]) / (P - P83)))
    learn_s = E * (t_flow + (t_ep - t_flow) * r)
    flow_s = t_vflow + (t_val - t_vflow) * r

    overhead_ms = measure_task_overhead(n_tasks) if dask_available() else None

    def run(chunk, on):
        flows = validation_chunks(V, chunk)
        return {str(W): s for W, s in project(learn_s, K, [f * flow_s for f in flows], len(flows),
                                              (overhead_ms or 0.0) / 1e3, on).items()}

    chunks = range(TASK_FLOWS, 0, -CHUNK)
    fits = next((c for c in chunks if run(c, (100,))["100"]["efficiency"] >= 0.8), CHUNK)
    fit = {"chunk_flows": fits, "validate_tasks": len(validation_chunks(V, fits)), "workers": run(fits, workers),
           "reaches_0.8": run(fits, (100,))["100"]["efficiency"] >= 0.8}
    return {"task_overhead_ms": overhead_ms, "overhead_tasks": n_tasks, "learn_task_s": learn_s,
            "validate_task_s": TASK_FLOWS * flow_s, "learn_tasks": K,
            "validate_tasks": len(validation_chunks(V, TASK_FLOWS)), "chunk_flows": TASK_FLOWS, "policies": P,
            "taus": list(TAU_GRID), "decisions": decisions, "decision_ratio": r, "workers": run(TASK_FLOWS, workers),
            "chunk_for_0.8": fit,
            "formula": "t_learn = E (t_f + (t_ep - t_f) r), t_f = t_ep1 - (t_ep - t_ep1)/11; t_val = F (t_g + "
                       "(t_val(P) - t_g) r), t_g = t_val1 - (t_val(P) - t_val83)/(P - 83); r = sum_tau n(tau)/n(0.3); "
                       "K learning tasks, then 2 ceil(V/F) validation tasks of F flows (the last of each set V mod F) "
                       "after all of them, each + task_overhead, list-scheduled (lagpair.study.cluster.simulate)"}


# ---------------------------------------------------------------------------
# the whole run
# ---------------------------------------------------------------------------

def _load_avg():
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def run_benchmarks(quick: bool = False, progress: bool = False) -> dict:
    """Run every benchmark; returns one JSON-ready dict (times in microseconds, speedups as ratios).

    ``quick=True``: tiny sizes and single timings (for a test; figures meaningless).
    ``progress``: say on stderr what is being timed.
    """
    t_start = time.perf_counter()
    cfg = _QUICK if quick else _FULL
    params = _params()
    n_cpu = cpu_count()
    notes = []
    sizes = {}
    load_start = _load_avg()

    def say(what):
        if progress:
            print(f"bench: {what} ({time.perf_counter() - t_start:.0f} s)", file=sys.stderr, flush=True)

    base = baseline_kernels
    say("learning episodes: 12 betas, 1 beta, baseline")
    lt = learning_episodes(cfg, params, base)
    say("validation flows: 83 policies, naive alone, 1281 policies, baseline")
    vt = validation_flows(cfg, params, base)
    times = {**lt, **vt}
    for name, (_, n) in times.items():
        sizes[f"{name}_{'episodes' if name in lt else 'flows'}"] = n
    t_learn, t_learn1 = lt["learning"][0], lt["learning_1beta"][0]
    t_val, t_val1, t_paper_flow = vt["validation"][0], vt["validation_1policy"][0], vt["paper_validation"][0]
    t_base_learn, t_base_val = lt["baseline_learning"][0], vt["baseline_validation"][0]
    policies = validation_policies()

    say("pair episodes: the rough flow's controlled pair and the smooth flow's two-particle model")
    pt = pair_episodes(cfg)
    sizes.update({f"{name}_episodes": n for name, (_, n) in pt.items()})
    say("the tau grid's learning: one flow pass against one per tau")
    grid = all_tau_learning(cfg)
    sizes.update({f"{name}_episodes": n for name, (_, n) in grid.items()})
    say("plain-NumPy reference learning episode")
    t_ref, sizes["reference_learning_episodes"] = reference_learning_episode(cfg, params)
    say("parallel scaling (1 and 2 processes)")
    scaling, sizes["sweep_episodes_per_run"], t_sweep1, t_sweep2 = parallel_scaling(cfg, params, t_learn)
    sizes["sweep_runs"] = SWEEP_RUNS
    paper = paper_protocol(t_learn, t_paper_flow, scaling, n_cpu)
    say("Dask task overhead (LocalCluster), simulated cluster schedule")
    cluster = cluster_schedule(lt, vt, n_tasks=20 if quick else 200)
    if cluster["task_overhead_ms"] is None:
        notes.append("task_overhead_ms is null and the cluster schedule has no scheduler overhead: measuring it "
                     "needs the cluster extra (pip install 'lagpair[cluster]')")
    if quick:
        notes.append("quick run: tiny sizes, single timings; the figures are not meaningful")

    us = 1e6
    n_extra = paper["policies"] - policies.shape[0]
    result = {
        "learning_episode_us": t_learn * us,
        "validation_flow_us": t_val * us,
        "speedup_vs_baseline_learning": t_base_learn / t_learn,
        "speedup_vs_baseline_validation": t_base_val / t_val,
        "speedup_vs_numpy_learning": t_ref / t_learn,
        "parallel_scaling": scaling,
        "paper_protocol_min": paper["total_min"],
        "all_tau_learning_speedup": grid["grid_per_tau"][0] / grid["grid_one_pass"][0],
        # more figures
        "grid_one_pass_episode_us": grid["grid_one_pass"][0] * us,
        "grid_per_tau_episode_us": grid["grid_per_tau"][0] * us,
        "baseline_learning_episode_us": t_base_learn * us,
        "baseline_validation_flow_us": t_base_val * us,
        "numpy_learning_episode_us": t_ref * us,
        "learning_episode_1beta_us": t_learn1 * us,
        "learner_episode_us": (t_learn - t_learn1) / (len(BETAS) - 1) * us,
        "validation_flow_1policy_us": t_val1 * us,
        "validation_policy_flow_us": (t_paper_flow - t_val) / n_extra * us,
        "paper_validation_flow_us": t_paper_flow * us,
        "sweep_1process_s": t_sweep1,
        "sweep_2processes_s": t_sweep2,
        "paper_protocol": paper,
        "task_overhead_ms": cluster["task_overhead_ms"],
        "cluster_efficiency_100": cluster["workers"]["100"]["efficiency"],
        "cluster_schedule": cluster,
        "rough_pair_episode_us": pt["rough_pair"][0] * us,
        "smooth_pair_episode_us": pt["smooth_pair"][0] * us,
        "rough_vs_smooth_pair_episode": pt["rough_pair"][0] / pt["smooth_pair"][0],
        # context
        "cpu_count": n_cpu,
        "tau": params.tau,
        "betas": [float(b) for b in BETAS],
        "decisions_per_episode": params.n_decisions,
        "sizes": sizes,
        "min_time_s": cfg["min_time"],
        "repeat": cfg["repeat"],
        "quick": bool(quick),
        "baseline_commit": base.BASELINE_COMMIT,
        "lagpair_version": lagpair.__version__,
        "numba_version": numba.__version__,
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
        "machine": platform.machine(),
        "load_avg_start": load_start,
        "load_avg_end": _load_avg(),
        "run_time_s": time.perf_counter() - t_start,
        "notes": notes,
    }
    return result


def _report(r: dict) -> str:
    """The result as a short table."""
    def f(key, unit="", fmt="{:.1f}"):
        v = r[key]
        return "n/a" if v is None else fmt.format(v) + unit

    p, sz = r["paper_protocol"], r["sizes"]
    rows = [
        ("learning episode, 12 betas on one flow", f("learning_episode_us", " us"),
         (f"baseline {f('baseline_learning_episode_us', ' us')}: x{f('speedup_vs_baseline_learning', '', '{:.2f}')}; "
          f"NumPy reference {f('numpy_learning_episode_us', ' us', '{:.0f}')}: "
          f"x{f('speedup_vs_numpy_learning', '', '{:.0f}')}")),
        ("learning episode, 1 beta", f("learning_episode_1beta_us", " us"),
         f"each further learner {f('learner_episode_us', ' us', '{:.2f}')}"),
        ("validation flow, 83 policies", f("validation_flow_us", " us"),
         f"baseline {f('baseline_validation_flow_us', ' us')}: x{f('speedup_vs_baseline_validation', '', '{:.2f}')}"),
        ("validation flow, naive alone", f("validation_flow_1policy_us", " us"),
         f"each further policy {f('validation_policy_flow_us', ' us', '{:.3f}')}"),
        ("pair episode, rough flow (12 shells)", f("rough_pair_episode_us", " us", "{:.0f}"),
         (f"smooth flow's two-particle model {f('smooth_pair_episode_us', ' us', '{:.0f}')}: "
          f"x{f('rough_vs_smooth_pair_episode', '', '{:.1f}')}")),
        ("parallel scaling, 2 processes vs 1", f("parallel_scaling", "", "x{:.2f}"),
         f"{sz['sweep_runs']} runs x {sz['sweep_episodes_per_run']} episodes x 12 betas"),
        (f"paper protocol on {p['processes']} processes", f"{p['total_min']:.1f} min",
         f"learning {p['learning_min']:.1f} min, validation {p['validation_min']:.1f} min ({p['policies']} policies)"),
    ]
    quick = " (quick: figures not meaningful)" if r["quick"] else ""
    head = (f"lagpair bench{quick}: tau = {r['tau']:g}, {len(r['betas'])} betas, {r['cpu_count']} cpus, "
            f"load {r['load_avg_start']} -> {r['load_avg_end']}")
    lines = [head]
    lines += [f"  {name:<40} {value:>10}   ({detail})" for name, value, detail in rows]
    lines.append(f"  baseline commit {r['baseline_commit']}; run time {r['run_time_s']:.0f} s")
    lines += [f"  note: {n}" for n in r["notes"] if not n.startswith("quick run")]
    return "\n".join(lines)


def _finite(obj):
    """The result with floats rounded for printing (4 significant figures are more than the noise allows)."""
    if isinstance(obj, float):
        return float(f"{obj:.4g}") if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The options of the bench command (on ``parser`` if given, e.g. a CLI subparser)."""
    p = parser or argparse.ArgumentParser(prog="python -m lagpair.study.bench", description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--quick", action="store_true", help="tiny sizes (seconds): checks that everything runs")
    return p


def main(argv=None) -> int:
    """``python -m lagpair.study.bench [--json] [--quick]``: progress on stderr, the result on stdout."""
    args = build_parser().parse_args(argv)
    result = _finite(run_benchmarks(quick=args.quick, progress=True))
    print(json.dumps(result, indent=2) if args.json else _report(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
