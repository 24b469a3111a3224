r"""The learning protocol of paper Sec. 3: many learning runs per beta, validation, best learned policy.

For each beta of a grid, K independent learning runs (seeds) of E episodes
(:func:`lagpair.learning.learn`; one simulated flow serves every beta of a
run), then every learned greedy policy is validated on V flow realizations of
stream "validation" -- the same V flows for the learned policies, the 81
heuristics, naive and passive (common random numbers, via
:func:`lagpair.evaluation.evaluate`).  The best learned policy of a beta is
the one with the highest validated <R_tot> = <R_lambda> + beta <R_E>
(Eq. totreward).

Paper scale: K = 100, E = 50,000, V = 100,000 (Sec. 3).  ``BOOK_SCALE`` is the
default of the book (chapter 7), chosen to run in about a minute on two
cores; every figure says which scale made it.  The paper-scale grid is one
command whose output the book loads if present::

    python -m lagpair.protocol --episodes 50000 --seeds 100 --validate 100000 --out results/morl_tau0.3.npz

Validation streams the flows in blocks and keeps, for every policy, the mean
of (R_lambda, R_E), its centred second moments, and its centred co-moments
with each of the 81 heuristics, so that the mean and the standard error of <R_tot> at any
beta, and of any paired difference learned - heuristic, come out of one pass
without storing V numbers per policy.  Runs and validation blocks may be
spread over processes (``n_jobs``); the numbers do not depend on it.
"""
from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .learning import SCHEDULE_EXPONENT, Q0, learn, run_seed
from .params import ControlParams
from .policies import all_heuristics, check_policies, heuristic_codes, naive, passive
from .sampling import BLOCK
from .validation import check_int, check_nonnegative, check_seed

__all__ = [
    "BETAS",
    "BOOK_SCALE",
    "PAPER_SCALE",
    "Study",
    "morl_study",
    "learn_study",
    "validate_policies",
    "ValidationMoments",
    "claims",
    "claims_report",
]

#: The beta grid: dense between 0.2 and 0.6, around beta_c = f / lambda = 0.5 and where,
#: at tau = 0.3, the best heuristic turns passive (between 0.3 and 0.5).
BETAS = (0.0, 0.1, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0)
#: Sec. 3 of the paper.
PAPER_SCALE = {"episodes": 50_000, "seeds": 100, "validate": 100_000}
#: The book's default (chapter 7): full-length runs (the default Q0 needs them, see chapter 6), but only
#: 2 per beta and 10,000 validation flows; about 40 s on two cores.
BOOK_SCALE = {"episodes": 50_000, "seeds": 2, "validate": 10_000}

_HEURISTICS = all_heuristics()
#: Rows of the 81 heuristics (order of ``policies.heuristic_codes``) that are naive and passive.
NAIVE_ROW = int(np.flatnonzero((_HEURISTICS == naive()).all(axis=1))[0])
PASSIVE_ROW = int(np.flatnonzero((_HEURISTICS == passive()).all(axis=1))[0])
#: Flows per validation chunk (a multiple of sampling.BLOCK; fixed, so sums do not depend on n_jobs).
CHUNK = 8 * BLOCK


def _n_jobs(n_jobs, tasks: int) -> int:
    import os

    if n_jobs is None or n_jobs < 1:
        n_jobs = os.cpu_count() or 1
    return max(1, min(int(n_jobs), tasks))


# ---------------------------------------------------------------------------
# validation by moments
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class ValidationMoments:
    """Means and centred co-moments over V flows of x = (R_lambda, R_E), for P policies and the 81 heuristics.

    mean (P, 2); M2 (P, 2, 2) = sum over flows of (x - mean)(x - mean)^T;
    h_mean (81, 2), h_M2 (81, 2, 2) the same for the heuristics;
    cross (P, 81, 2, 2) = sum (x_p - mean_p)(h_q - h_mean_q)^T.  Chunks of flows are
    combined exactly (Chan et al.'s pairwise update), which keeps the round-off
    of a variance at the level of its own size.  Every statistic below follows
    for any beta.
    """

    n: int
    mean: np.ndarray
    M2: np.ndarray
    h_mean: np.ndarray
    h_M2: np.ndarray
    cross: np.ndarray

    def combine(self, other: "ValidationMoments") -> "ValidationMoments":
        """The moments of the union of two disjoint sets of flows."""
        n = self.n + other.n
        dp = other.mean - self.mean
        dh = other.h_mean - self.h_mean
        k = self.n * other.n / n
        return ValidationMoments(
            n, self.mean + dp * (other.n / n), self.M2 + other.M2 + k * dp[:, :, None] * dp[:, None, :],
            self.h_mean + dh * (other.n / n), self.h_M2 + other.h_M2 + k * dh[:, :, None] * dh[:, None, :],
            self.cross + other.cross + k * dp[:, None, :, None] * dh[None, :, None, :])

    @staticmethod
    def _stats(n, mean, M2, w):
        var = np.maximum(np.einsum("...ab,a,b->...", M2, w, w), 0.0) / (n - 1)
        return mean @ w, np.sqrt(var / n)

    def R_tot(self, beta: float):
        """(mean, stderr) of <R_tot> at ``beta`` for the P policies, (P,) each."""
        return self._stats(self.n, self.mean, self.M2, np.array([1.0, beta]))

    def heuristics_R_tot(self, beta: float):
        """(mean, stderr) of <R_tot> at ``beta`` for the 81 heuristics."""
        return self._stats(self.n, self.h_mean, self.h_M2, np.array([1.0, beta]))

    def means(self):
        """(mean, stderr) of (R_lambda, R_E), (P, 2) each."""
        var = np.maximum(np.einsum("...aa->...a", self.M2), 0.0) / (self.n - 1)
        return self.mean, np.sqrt(var / self.n)

    def heuristic_means(self):
        var = np.maximum(np.einsum("...aa->...a", self.h_M2), 0.0) / (self.n - 1)
        return self.h_mean, np.sqrt(var / self.n)

    def minus_heuristics(self, beta):
        """(mean, stderr) of the paired difference R_tot(policy p) - R_tot(heuristic q), (P, 81) each.

        ``beta`` is a number or a (P,) array (each policy at its own beta).
        """
        beta = np.broadcast_to(np.asarray(beta, dtype=float), (self.mean.shape[0],))
        w = np.stack([np.ones_like(beta), beta], axis=-1)  # (P, 2)
        mean = np.einsum("pa,pa->p", self.mean, w)[:, None] - np.einsum("qa,pa->pq", self.h_mean, w)
        vp = np.einsum("pab,pa,pb->p", self.M2, w, w)
        vq = np.einsum("qab,pa,pb->pq", self.h_M2, w, w)
        vpq = np.einsum("pqab,pa,pb->pq", self.cross, w, w)
        var = np.maximum(vp[:, None] + vq - 2.0 * vpq, 0.0) / (self.n - 1)
        return mean, np.sqrt(var / self.n)


def _chunk_moments(policies, params, first, count, seed):
    from .evaluation import evaluate

    ev = evaluate(np.vstack([policies, _HEURISTICS]), params, n_flows=count, seed=seed, stream="validation",
                  start=first)
    x = np.stack([ev.R_lambda, ev.R_E], axis=1)  # (P + 81, 2, V)
    P = len(policies)
    mean = x.mean(-1)
    dx = x - mean[..., None]
    xp, xh = dx[:P], dx[P:]
    H = xh.shape[0]
    cross = (xp.reshape(2 * P, -1) @ xh.reshape(2 * H, -1).T).reshape(P, 2, H, 2).transpose(0, 2, 1, 3)
    return ValidationMoments(count, mean[:P], np.einsum("pav,pbv->pab", xp, xp), mean[P:],
                             np.einsum("qav,qbv->qab", xh, xh), np.ascontiguousarray(cross))


def validate_policies(policies, params: ControlParams | None = None, n_flows: int = 10_000, seed: int = 0,
                      n_jobs: int | None = 1) -> ValidationMoments:
    """Validate ``policies`` (P, 16) with the 81 heuristics on flows 0..n_flows-1 of (seed, "validation")."""
    params = ControlParams() if params is None else params
    pol = check_policies(policies)
    n_flows = check_int("validate", n_flows, 2)
    seed = check_seed("seed", seed)
    starts = list(range(0, n_flows, CHUNK))
    tasks = [(s, min(CHUNK, n_flows - s)) for s in starts]
    jobs = _n_jobs(n_jobs, len(tasks))
    if jobs == 1:
        parts = [_chunk_moments(pol, params, s, c, seed) for s, c in tasks]
    else:
        from joblib import Parallel, delayed

        parts = Parallel(n_jobs=jobs)(delayed(_chunk_moments)(pol, params, s, c, seed) for s, c in tasks)
    total = parts[0]
    for part in parts[1:]:
        total = total.combine(part)
    return total


# ---------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------

def _bin_curve(x, width):
    n = x.shape[-1] // width
    xb = x[..., : n * width].reshape(x.shape[:-1] + (n, width))
    return xb.mean(-1), xb.std(-1)


def _one_run(betas, params, episodes, seed, run, q0, curve_bin):
    lr = learn(betas, params, episodes=episodes, seed=seed, run=run, q0=q0)
    tot = lr.R_tot
    mean_l, _ = _bin_curve(lr.R_lambda, curve_bin)
    mean_e, _ = _bin_curve(lr.R_E, curve_bin)
    mean_t, std_t = _bin_curve(tot, curve_bin)
    curves = np.stack([mean_t, mean_l, mean_e, std_t], axis=-1).astype(np.float32)  # (B, bins, 4)
    return lr.policies, lr.Q, lr.visits, curves


@dataclass
class Study:
    """Everything a MORL study at one tau produced (arrays indexed [run k, beta b, ...]).

    policies (K, B, 16) learned greedy policies; Q (K, B, 16, 15); visits (K, B, 16, 15);
    curves (K, B, bins, 4): per bin of ``curve_bin`` training episodes, the mean
    R_tot, R_lambda, R_E and the std of single-episode R_tot.
    learned_mean, learned_stderr (K, B, 2): validated (<R_lambda>, <R_E>);
    learned_R_tot, learned_R_tot_stderr (K, B): validated <R_tot> at the run's beta;
    heuristic_mean, heuristic_stderr (81, 2); heuristic_M2 (81, 2, 2) the centred sums of
    products (for <R_tot> stderrs at any beta);
    minus_heuristics, minus_heuristics_stderr (K, B, 81): paired <R_tot> difference of
    each learned policy and each heuristic at the run's beta;
    best_run (B,): the run whose policy has the highest validated <R_tot>.
    """

    tau: float
    betas: np.ndarray
    episodes: int
    seeds: int
    validate: int
    seed: int
    q0: float
    curve_bin: int
    policies: np.ndarray
    Q: np.ndarray
    visits: np.ndarray
    curves: np.ndarray
    learned_mean: np.ndarray
    learned_stderr: np.ndarray
    learned_R_tot: np.ndarray
    learned_R_tot_stderr: np.ndarray
    heuristic_mean: np.ndarray
    heuristic_stderr: np.ndarray
    heuristic_M2: np.ndarray
    minus_heuristics: np.ndarray
    minus_heuristics_stderr: np.ndarray
    best_run: np.ndarray
    timings: dict = field(default_factory=dict)

    # --- derived ----------------------------------------------------------
    @property
    def heuristic_codes(self) -> np.ndarray:
        return heuristic_codes()

    @property
    def best_policies(self) -> np.ndarray:
        """The best learned policy of each beta, (B, 16)."""
        return self.policies[self.best_run, np.arange(self.betas.size)]

    def best(self, b: int) -> dict:
        """JSON-ready figures of the best learned policy at beta index ``b``."""
        k = int(self.best_run[b])
        return {"policy": self.policies[k, b].tolist(), "run": k, "run_seed": run_seed(self.seed, k),
                **self._learned(k, b)}

    def _learned(self, k, b):
        return {"R_lambda": float(self.learned_mean[k, b, 0]), "R_lambda_stderr": float(self.learned_stderr[k, b, 0]),
                "R_E": float(self.learned_mean[k, b, 1]), "R_E_stderr": float(self.learned_stderr[k, b, 1]),
                "R_tot": float(self.learned_R_tot[k, b]), "R_tot_stderr": float(self.learned_R_tot_stderr[k, b])}

    def heuristic_R_tot(self, beta: float):
        """(mean, stderr) of the 81 heuristics' <R_tot> at ``beta``, (81,) each."""
        beta = check_nonnegative("beta", beta)
        w = np.array([1.0, beta])
        n = self.validate
        var = np.maximum(np.einsum("qab,a,b->q", self.heuristic_M2, w, w), 0.0) / (n - 1)
        return self.heuristic_mean @ w, np.sqrt(var / n)

    def baseline(self, name: str, b: int) -> dict:
        """Validated figures of "naive" or "passive" at beta index ``b`` (same flows as the learned ones)."""
        row = {"naive": NAIVE_ROW, "passive": PASSIVE_ROW}[name]
        mt, st = self.heuristic_R_tot(self.betas[b])
        return {"policy": _HEURISTICS[row].tolist(), "R_lambda": float(self.heuristic_mean[row, 0]),
                "R_lambda_stderr": float(self.heuristic_stderr[row, 0]), "R_E": float(self.heuristic_mean[row, 1]),
                "R_E_stderr": float(self.heuristic_stderr[row, 1]), "R_tot": float(mt[row]),
                "R_tot_stderr": float(st[row])}

    def best_minus(self, b: int, row: int) -> dict:
        """Paired <R_tot> difference best learned - heuristic ``row`` at beta index ``b``, with its relative size."""
        k = int(self.best_run[b])
        mt, _ = self.heuristic_R_tot(self.betas[b])
        d = float(self.minus_heuristics[k, b, row])
        return {"R_tot": d, "R_tot_stderr": float(self.minus_heuristics_stderr[k, b, row]),
                "relative": d / abs(float(mt[row]))}

    def best_heuristic(self, b: int) -> int:
        """Row of the heuristic with the highest validated <R_tot> at beta index ``b``."""
        mt, _ = self.heuristic_R_tot(self.betas[b])
        return int(np.argmax(mt))

    def summary(self) -> dict:
        """JSON-ready summary: per beta, the best learned policy, naive, passive, best heuristic, differences."""
        out = {"tau": self.tau, "episodes": self.episodes, "seeds": self.seeds, "validate": self.validate,
               "seed": self.seed, "q0": self.q0, "timings": self.timings, "betas": []}
        for b, beta in enumerate(self.betas):
            h = self.best_heuristic(b)
            mt, st = self.heuristic_R_tot(beta)
            out["betas"].append({
                "beta": float(beta), "best": self.best(b), "naive": self.baseline("naive", b),
                "passive": self.baseline("passive", b),
                "best_heuristic": {"code": heuristic_codes()[h].tolist(), "R_tot": float(mt[h]),
                                   "R_tot_stderr": float(st[h])},
                "best_minus_naive": self.best_minus(b, NAIVE_ROW),
                "best_minus_passive": self.best_minus(b, PASSIVE_ROW),
                "best_minus_best_heuristic": self.best_minus(b, h)})
        return out

    # --- files --------------------------------------------------------------
    def save(self, path) -> Path:
        """Write the study to ``path`` (.npz: arrays, plus the scalars and timings as JSON)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays, meta = {}, {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                arrays[f.name] = value
            else:
                meta[f.name] = value
        np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
        return path

    @classmethod
    def load(cls, path) -> "Study":
        """Read a study written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"study file {str(path)!r} does not exist")
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in data.files if k != "meta"}
        return cls(**meta, **arrays)


def _check_scale(episodes, seeds, validate, seed):
    return (check_int("episodes", episodes, 1), check_int("seeds", seeds, 1), check_int("validate", validate, 2),
            check_seed("seed", seed))


def morl_study(tau: float = 0.3, betas=BETAS, episodes: int = BOOK_SCALE["episodes"],
               seeds: int = BOOK_SCALE["seeds"], validate: int = BOOK_SCALE["validate"], seed: int = 0,
               q0: float = Q0, curve_bin: int | None = None, n_jobs: int | None = -1,
               params: ControlParams | None = None) -> Study:
    """Sec. 3's protocol at one tau: ``seeds`` runs of ``episodes`` episodes for every beta, then validation.

    All betas of run k learn on the same flows (stream "learning" of
    ``learning.run_seed(seed, k)``); all policies are validated on flows
    0..validate-1 of (seed, "validation") with the 81 heuristics.
    ``curve_bin`` (default: episodes // 500, at least 1) is the width of the
    stored learning-curve bins.  ``n_jobs`` processes (-1: all cores) share
    the runs and then the validation chunks; the numbers do not depend on it.
    """
    episodes, seeds, validate, seed = _check_scale(episodes, seeds, validate, seed)
    params = ControlParams(tau=tau) if params is None else params.replace(tau=tau)
    from .learning import check_betas as _check_betas

    betas = _check_betas(betas)
    curve_bin = max(1, episodes // 500) if curve_bin is None else check_int("curve_bin", curve_bin, 1)
    if curve_bin > episodes:
        raise ValueError(f"curve_bin must be <= episodes = {episodes}, got {curve_bin}")
    t0 = time.perf_counter()
    jobs = _n_jobs(n_jobs, seeds)
    if jobs == 1:
        results = [_one_run(betas, params, episodes, seed, k, q0, curve_bin) for k in range(seeds)]
    else:
        from joblib import Parallel, delayed

        results = Parallel(n_jobs=jobs)(delayed(_one_run)(betas, params, episodes, seed, k, q0, curve_bin)
                                        for k in range(seeds))
    policies = np.stack([r[0] for r in results])
    t1 = time.perf_counter()
    K, B = policies.shape[:2]
    # validate each distinct learned policy once
    flat = policies.reshape(K * B, -1)
    unique, inverse = np.unique(flat, axis=0, return_inverse=True)
    mom = validate_policies(unique, params, n_flows=validate, seed=seed, n_jobs=n_jobs)
    t2 = time.perf_counter()
    inverse = inverse.ravel()
    beta_of = np.tile(betas, K)
    mean, stderr = mom.means()
    R_tot = np.empty(K * B)
    R_tot_se = np.empty(K * B)
    for i in range(K * B):
        m, s = mom.R_tot(beta_of[i])
        R_tot[i], R_tot_se[i] = m[inverse[i]], s[inverse[i]]
    diff = np.empty((K * B, 81))
    diff_se = np.empty((K * B, 81))
    for b, beta in enumerate(betas):
        d, s = mom.minus_heuristics(beta)
        rows = np.arange(b, K * B, B)
        diff[rows], diff_se[rows] = d[inverse[rows]], s[inverse[rows]]
    hm, hs = mom.heuristic_means()
    learned_R_tot = R_tot.reshape(K, B)
    return Study(
        tau=float(params.tau), betas=betas, episodes=episodes, seeds=seeds, validate=validate, seed=seed,
        q0=float(q0), curve_bin=curve_bin, policies=policies, Q=np.stack([r[1] for r in results]),
        visits=np.stack([r[2] for r in results]), curves=np.stack([r[3] for r in results]),
        learned_mean=mean[inverse].reshape(K, B, 2), learned_stderr=stderr[inverse].reshape(K, B, 2),
        learned_R_tot=learned_R_tot, learned_R_tot_stderr=R_tot_se.reshape(K, B),
        heuristic_mean=hm, heuristic_stderr=hs, heuristic_M2=mom.h_M2,
        minus_heuristics=diff.reshape(K, B, 81), minus_heuristics_stderr=diff_se.reshape(K, B, 81),
        best_run=np.argmax(learned_R_tot, axis=0).astype(np.int64),
        timings={"learning_s": t1 - t0, "validation_s": t2 - t1, "total_s": t2 - t0, "n_jobs": jobs,
                 "distinct_policies": int(unique.shape[0])})


def learn_study(tau: float = 0.3, beta: float = 0.0, episodes: int = 50_000, seeds: int = 4,
                validate: int = 20_000, seed: int = 0, n_jobs: int | None = -1, q0: float = Q0) -> dict:
    """The ``learn`` command: Sec. 3's protocol at one beta, as one JSON-ready dict.

    Keys: "best" (the best learned policy: "policy" 16 ints, "R_lambda", "R_E",
    "R_tot" with stderrs, "run", "run_seed"), "runs" (one object per run with
    its validated figures), "naive", "passive" (same fields, validated on the
    same flows), "best_minus_naive", "best_minus_passive",
    "best_minus_best_heuristic" (paired differences with stderr and relative
    size), "best_heuristic", the scale, and the run time "elapsed_s".
    """
    beta = check_nonnegative("beta", beta)
    t0 = time.perf_counter()
    st = morl_study(tau=tau, betas=[beta], episodes=episodes, seeds=seeds, validate=validate, seed=seed,
                    q0=q0, n_jobs=n_jobs)
    summary = st.summary()["betas"][0]
    runs = []
    for k in range(st.seeds):
        # the last stored bins of the training curve: how the run was doing while learning
        tail = st.curves[k, 0, -max(1, st.curves.shape[2] // 10):, 0].mean()
        runs.append({"run": k, "run_seed": run_seed(seed, k), "policy": st.policies[k, 0].tolist(),
                     **st._learned(k, 0), "training_R_tot_last10pct": float(tail)})
    return {"tau": st.tau, "beta": beta, "episodes": st.episodes, "seeds": st.seeds, "validate": st.validate,
            "seed": st.seed, "q0": st.q0, "schedule_exponent": SCHEDULE_EXPONENT, "best": summary["best"], "runs": runs,
            "naive": summary["naive"], "passive": summary["passive"],
            "best_heuristic": summary["best_heuristic"], "best_minus_naive": summary["best_minus_naive"],
            "best_minus_passive": summary["best_minus_passive"],
            "best_minus_best_heuristic": summary["best_minus_best_heuristic"],
            "learning_s": st.timings["learning_s"], "validation_s": st.timings["validation_s"],
            "elapsed_s": time.perf_counter() - t0}


def main(argv=None) -> int:
    """``python -m lagpair.protocol``: run a whole beta grid and save the study (the book loads it)."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m lagpair.protocol", description=main.__doc__)
    p.add_argument("--tau", type=float, default=0.3)
    p.add_argument("--betas", type=float, nargs="+", default=list(BETAS))
    p.add_argument("--episodes", type=int, default=PAPER_SCALE["episodes"])
    p.add_argument("--seeds", type=int, default=PAPER_SCALE["seeds"])
    p.add_argument("--validate", type=int, default=PAPER_SCALE["validate"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=int, default=-1)
    p.add_argument("--out", default="results/morl_tau0.3.npz")
    args = p.parse_args(argv)
    try:
        st = morl_study(tau=args.tau, betas=args.betas, episodes=args.episodes, seeds=args.seeds,
                        validate=args.validate, seed=args.seed, n_jobs=args.jobs)
    except ValueError as err:
        print(f"lagpair.protocol: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    path = st.save(args.out)
    print(json.dumps({"out": str(path), **st.timings}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


# ---------------------------------------------------------------------------
# the paper's claims (Sec. 4.1), checked on a study
# ---------------------------------------------------------------------------

#: States with strong contraction or weak contraction and a strong rotation: (level_par, level_perp) =
#: (0, 0), (0, 3), (1, 0), (1, 3), where the paper reports counter-rotation.
CONTRACTING_ROTATING = (0, 3, 4, 7)


def _verdict(diff, se, z):
    if se == 0.0:
        return "identical" if diff == 0.0 else ("better" if diff > 0 else "worse")
    if diff > z * se:
        return "better"
    if diff < -z * se:
        return "worse"
    return "equal within error"


def claims(study: Study, z: float = 3.0) -> dict:
    """The paper's claims about the learned policies (Sec. 4.1), measured on ``study``, with verdicts.

    A difference counts when it exceeds ``z`` paired standard errors.
    Keys: "beta0_vs_naive" (paper: about 12% better), "vs_best_heuristic" (one row per beta;
    paper: learned policies match or beat every heuristic), "dominance" (point estimates on
    the (<R_E>, <R_lambda>) plane), "large_beta" (rows for beta >= f/lambda; paper: passive),
    "counter_rotation" (rows per beta; paper: counter-rotation where the flow contracts and
    rotates strongly).
    """
    from . import conventions as cv
    from .learning import counter_rotation
    from .pareto import dominates

    out = {"z": z, "scale": {"tau": study.tau, "seeds": study.seeds, "episodes": study.episodes,
                             "validate": study.validate}}
    betas = study.betas
    zero = np.flatnonzero(betas == 0.0)
    if zero.size:
        d = study.best_minus(int(zero[0]), NAIVE_ROW)
        out["beta0_vs_naive"] = {**d, "z_score": d["R_tot"] / d["R_tot_stderr"],
                                 "verdict": _verdict(d["R_tot"], d["R_tot_stderr"], z), "paper_relative": 0.12}
    rows = []
    for b, beta in enumerate(betas):
        h = study.best_heuristic(b)
        d = study.best_minus(b, h)
        rows.append({"beta": float(beta), "best_heuristic": heuristic_codes()[h].tolist(), **d,
                     "verdict": _verdict(d["R_tot"], d["R_tot_stderr"], z)})
    out["vs_best_heuristic"] = rows
    best = study.learned_mean[study.best_run, np.arange(betas.size)][:, ::-1]  # (R_E, R_lambda)
    heur = study.heuristic_mean[:, ::-1]
    dominated_h = [q for q in range(heur.shape[0]) if any(dominates(p, heur[q]) for p in best)]
    dominated_l = [b for b in range(best.shape[0]) if any(dominates(hq, best[b]) for hq in heur)]
    out["dominance"] = {"heuristics_dominated_by_best_learned": len(dominated_h),
                        "best_learned_dominated_by_a_heuristic": [float(betas[b]) for b in dominated_l]}
    beta_c = cv.F_SWIM / cv.LAMBDA_NORM
    large = []
    for b in np.flatnonzero(betas >= beta_c):
        pol = study.best_policies[b]
        d = study.best_minus(int(b), PASSIVE_ROW)
        large.append({"beta": float(betas[b]), "is_passive": bool(np.all(pol == 0)),
                      "swimming_states": int(np.count_nonzero(pol)), **d,
                      "verdict": _verdict(d["R_tot"], d["R_tot_stderr"], z)})
    out["large_beta"] = large
    cr_rows = []
    for b, beta in enumerate(betas):
        cr = counter_rotation(study.best_policies[b])
        all_cr = np.array([counter_rotation(p) for p in study.policies[:, b]])  # (K, 16)
        others = [s for s in range(16) if s not in CONTRACTING_ROTATING]
        cr_rows.append({"beta": float(beta), "best": {int(s): int(cr[s]) for s in CONTRACTING_ROTATING},
                        "share_all_runs_contracting_rotating": float(np.mean(all_cr[:, CONTRACTING_ROTATING] != 0)),
                        "share_all_runs_other_states": float(np.mean(all_cr[:, others] != 0))})
    out["counter_rotation"] = cr_rows
    return out


def claims_report(study: Study, z: float = 3.0) -> str:
    """:func:`claims` as a short text table (the numbers printed by chapter 7)."""
    from .states import state_label

    c = claims(study, z)
    s = c["scale"]
    lines = [f"scale: tau = {s['tau']:g}, {s['seeds']} runs x {s['episodes']:,} episodes per beta, "
             f"{s['validate']:,} validation flows; a difference counts beyond {z:g} paired stderr"]
    if "beta0_vs_naive" in c:
        d = c["beta0_vs_naive"]
        lines.append(f"1. beta = 0, best learned - naive: {d['R_tot']:+.4f} +- {d['R_tot_stderr']:.4f} "
                     f"({100 * d['relative']:+.1f}% of |naive|, {d['z_score']:.1f} stderr; paper ~ +12%): {d['verdict']}")
    lines.append("2. best learned - best heuristic, per beta:")
    for r in c["vs_best_heuristic"]:
        lines.append(f"   beta = {r['beta']:<5g} {r['R_tot']:+.4f} +- {r['R_tot_stderr']:.4f}  "
                     f"(heuristic {tuple(r['best_heuristic'])})  {r['verdict']}")
    dm = c["dominance"]
    lines.append(f"   heuristics dominated by a best learned policy: {dm['heuristics_dominated_by_best_learned']} of 81; "
                 f"best learned policies dominated by a heuristic: {dm['best_learned_dominated_by_a_heuristic'] or 'none'}")
    lines.append("3. beta >= f/lambda: is the best learned policy passive?")
    for r in c["large_beta"]:
        lines.append(f"   beta = {r['beta']:<5g} passive: {str(r['is_passive']):5s} (swims in {r['swimming_states']:2d} "
                     f"states); minus passive {r['R_tot']:+.4f} +- {r['R_tot_stderr']:.4f}  {r['verdict']}")
    names = ", ".join(f"{s_} = {state_label(s_, short=True)}" for s_ in CONTRACTING_ROTATING)
    lines.append(f"4. counter-rotation (+1 ACW against CW flow, -1 CW against ACW flow) in states {names}:")
    for r in c["counter_rotation"]:
        lines.append(f"   beta = {r['beta']:<5g} best: {list(r['best'].values())}; all runs: "
                     f"{100 * r['share_all_runs_contracting_rotating']:3.0f}% of these states vs "
                     f"{100 * r['share_all_runs_other_states']:3.0f}% of the others")
    return "\n".join(lines)
