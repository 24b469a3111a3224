r"""The rough flow's laws and the paper's heuristics pipeline on its controlled pair, in one compact file.

:func:`rough_book_data` measures, each with its error:

* the flow's laws (:mod:`lagpair.extensions.rough`): the energy spectrum E(k) (Eq. rough-shells, slope
  -5/3), the structure function S2(r) (exponent 2/3), the FSLE lambda(delta) (Eq. fsle, slope -2/3, and
  the Lyapunov exponent of the exponential regime below 1/k_{N-1}), the pair dispersion <r^2(t)>
  (Richardson: 3);
* the paper's heuristics pipeline (Sec. 3, Fig. 3) on the controlled rough pair
  (:mod:`lagpair.extensions.rough_pair`, Eqs. rough-control, rough-states, rough-rlambda, rough-rE), for
  each decision protocol of ``conventions.ROUGH_PAIR_PROTOCOLS``: <R_lambda> and <R_E> of the 81 heuristics
  (passive and naive among them, :func:`lagpair.control.policies.all_heuristics`) with their stderrs, their
  non-dominated front and its supported points (:mod:`lagpair.control.pareto`), the log-growth
  ln(r(T)/delta0) of every episode of passive, naive and the best heuristic at beta = 0, and their visits of
  the 16 states;

and saves them as one .npz (about 100 kB) with its provenance (command, commit, date, wall time).
:func:`load_rough_book_data` reads it back as a dict.  ``python -m lagpair.extensions.rough_study --out
FILE`` makes it.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from lagpair import conventions as cv
from lagpair._runtime.checks import check_int, check_seed, fail
from lagpair.control.pareto import nondominated, supported
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW
from lagpair.extensions import rough as R
from lagpair.extensions import rough_pair as RP

__all__ = ["rough_book_data", "save_rough_book_data", "load_rough_book_data", "LAW_NAMES"]

#: The laws stored, in order: name -> the key prefix of their arrays.
LAW_NAMES = ("spectrum", "s2", "fsle", "dispersion")


def _law_arrays(prefix: str, law: R.LawFit) -> dict:
    inside = (law.x >= law.x_min * (1 - 1e-12)) & (law.x <= law.x_max * (1 + 1e-12))
    return {f"{prefix}_x": law.x, f"{prefix}_y": law.y, f"{prefix}_y_err": law.y_err, f"{prefix}_fitted": inside,
            f"{prefix}_exponent": law.exponent, f"{prefix}_exponent_err": law.exponent_err,
            f"{prefix}_expected": law.expected, f"{prefix}_intercept": law.fit.intercept,
            f"{prefix}_x_min": law.x_min, f"{prefix}_x_max": law.x_max}


def rough_book_data(n_episodes: int = 512, seed: int = 0, n_pairs: int = 400, n_samples: int = 4000) -> dict:
    """The laws and the heuristics pipeline (module docstring) as a dict of arrays, with ``wall_s`` per part.

    ``n_episodes`` per heuristic and protocol (>= 8), ``n_pairs`` for the FSLE and the dispersion (>= 40),
    ``n_samples`` field samples for the spectrum and S2 (>= 100); ``seed`` the seed of every part (the
    laws' pairs and the episodes use stream ``ROUGH_STREAM``, the field samples ``ROUGH_FIELD_STREAM``).
    """
    n_episodes = check_int("n_episodes", n_episodes, 8, 10**7)
    n_pairs = check_int("n_pairs", n_pairs, 40, 10**7)
    n_samples = check_int("n_samples", n_samples, 100, 10**8)
    seed = check_seed("seed", seed)
    flow = R.RoughParams()
    out, wall = {}, {}

    t = time.perf_counter()
    out |= _law_arrays("spectrum", R.energy_spectrum(flow, n_samples, seed))
    out |= _law_arrays("s2", R.structure_function(flow, n_samples=n_samples, seed=seed))
    wall["field"] = time.perf_counter() - t
    t = time.perf_counter()
    fs = R.fsle(flow, n_pairs, seed, window=cv.ROUGH_WINDOW)
    out |= _law_arrays("fsle", fs.inertial)
    out |= {"fsle_lyapunov": fs.lyapunov, "fsle_lyapunov_err": fs.lyapunov_err, "fsle_smooth_max": fs.smooth_max,
            "fsle_unreached": fs.unreached, "fsle_pairs": fs.n_pairs}
    wall["fsle"] = time.perf_counter() - t
    t = time.perf_counter()
    out |= _law_arrays("dispersion", R.pair_dispersion(flow, n_pairs, seed, window=cv.ROUGH_WINDOW).law)
    wall["dispersion"] = time.perf_counter() - t
    out |= {"k_shell": flow.k_shell, "eddy_time": flow.eddy_time, "tau_shell": flow.tau_shell, "L": flow.L}

    for protocol in cv.ROUGH_PAIR_PROTOCOLS:
        t = time.perf_counter()
        control = RP.PairControl(protocol=protocol)
        res = RP.heuristics(control, n_episodes, seed)
        ev = res.evaluation
        ml, sl = ev.mean("R_lambda")
        me, se = ev.mean("R_E")
        points = np.stack([ml, me], axis=1)
        best = res.best(0.0)
        rows = np.array([PASSIVE_ROW, NAIVE_ROW, best])
        p = f"{protocol}_"
        out |= {p + "R_lambda": ml, p + "R_lambda_err": sl, p + "R_E": me, p + "R_E_err": se,
                p + "front": nondominated(points), p + "supported": supported(points), p + "rows": rows,
                p + "log_growth": np.log(ev.r_final[rows] / control.delta0), p + "visits": ev.visits[rows],
                p + "cut": int(ev.cut.sum()), p + "mean_steps": float(ev.steps.mean()),
                p + "delta0": control.delta0, p + "T_max": control.T_max, p + "tau": control.tau,
                p + "episodes": n_episodes}
        wall[protocol] = time.perf_counter() - t
    out["codes"] = res.codes
    out["constants"] = json.dumps({"f": control.f, "c": control.c, "lam": control.lam, "window": control.window,
                                   "n_shells": flow.n_shells, "r_min": control.r_min, "r_max": control.r_max,
                                   "seed": seed, "n_pairs": n_pairs, "n_samples": n_samples})
    out["wall"] = json.dumps(wall)
    return out


def save_rough_book_data(path, command: str | None = None, **kwargs) -> Path:
    """:func:`rough_book_data` (``kwargs``) saved to ``path`` (.npz) with its provenance (command, commit, date,
    machine, wall time in s)."""
    from lagpair._runtime.codeid import git_state
    import datetime

    path = Path(path)
    if path.suffix != ".npz":
        fail("path", "must end in .npz", str(path))
    commit, dirty = git_state()
    t = time.perf_counter()
    data = rough_book_data(**kwargs)
    record = {"command": command, "commit": None if commit is None else commit + ("+local changes" if dirty else ""),
              "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
              "wall_s": round(time.perf_counter() - t, 1)}
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, provenance=json.dumps(record), **data)
    return path


def load_rough_book_data(path) -> dict:
    """The file of :func:`save_rough_book_data` as a dict: arrays, scalars as floats or ints, and the JSON
    entries (``provenance``, ``constants``, ``wall``) as dicts."""
    with np.load(Path(path), allow_pickle=False) as f:
        out = {}
        for key in f.files:
            v = f[key]
            if key in ("provenance", "constants", "wall"):
                out[key] = json.loads(str(v))
            elif v.ndim == 0:
                out[key] = v.item()
            else:
                out[key] = v
    return out


def main(argv=None) -> None:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m lagpair.extensions.rough_study", description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, help="the .npz to write")
    parser.add_argument("--episodes", type=int, default=512, help="episodes per heuristic and protocol")
    parser.add_argument("--pairs", type=int, default=400, help="pairs of the FSLE and the dispersion")
    parser.add_argument("--samples", type=int, default=4000, help="field samples of the spectrum and S2")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    command = ("python -m lagpair.extensions.rough_study --out " + Path(args.out).name + f" --episodes {args.episodes}"
               f" --pairs {args.pairs} --samples {args.samples} --seed {args.seed}")
    path = save_rough_book_data(args.out, command, n_episodes=args.episodes, seed=args.seed, n_pairs=args.pairs,
                                n_samples=args.samples)
    print(path, load_rough_book_data(path)["provenance"])


if __name__ == "__main__":
    main()
