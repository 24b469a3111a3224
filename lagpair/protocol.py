r"""The learning protocol of paper Sec. 3: many learning runs per beta, validation, best learned policy.

For each beta of a grid, K independent learning runs (seeds) of E episodes
(:func:`lagpair.learning.learn`; one simulated flow serves every beta of a
run), then every learned greedy policy is validated on V flow realizations of
stream "validation" -- the same V flows for the learned policies, the 81
heuristics, naive and passive (common random numbers,
:func:`lagpair.scoring.validate_policies`).  The best learned policy of a beta
is the one with the highest validated <R_tot> = <R_lambda> + beta <R_E>
(Eq. totreward).

A study is defined by one :class:`lagpair.config.StudyConfig` (the named
scales ``StudyConfig.book()``, the default, and ``StudyConfig.paper()``:
K = 100, E = 50,000, V = 100,000); :func:`run_study` runs it and returns a
:class:`Study`, which keeps its configuration and saves it with the results.
The paper-scale grid is one command whose output the book loads if present::

    python -m lagpair study --scale paper --out results/morl_tau0.3.npz

Runs and validation chunks may be spread over processes (``config.jobs``);
the numbers do not depend on it.  The paper's claims checked on a study are
in :mod:`lagpair.claims`.
"""
from __future__ import annotations

import json
import time
import zipfile
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from . import __version__
from .config import BETAS, StudyConfig
from .fileio import atomic_write, check_output_path, write_npz
from .learning import episode_bytes, learn, run_fixed_bytes, run_seed
from .params import ControlParams
from .parallel import n_processes, parallel_map
from .policies import NAIVE_ROW, PASSIVE_ROW, heuristic_codes
from .scoring import HEURISTICS, validate_policies, validation_bytes
from .stats import CoMoments
from .validation import check_beta, check_memory

# BETAS (the default beta grid) is defined in lagpair.config; lagpair.bench and chapter 7 read it from here
__all__ = ["BETAS", "Study", "run_study", "morl_study", "learn_study"]

#: Version of the layout of the .npz written by :meth:`Study.save`.
STUDY_FORMAT = 1



def _bin_curve(x, width):
    n = x.shape[-1] // width
    xb = x[..., : n * width].reshape(x.shape[:-1] + (n, width))
    return xb.mean(-1), xb.std(-1)


def _one_run(config: StudyConfig, params: ControlParams, run: int, curve_bin: int):
    lr = learn(np.asarray(config.betas), params, episodes=config.episodes, seed=config.seed, run=run, q0=config.q0,
               schedule_exponent=config.schedule_exponent)
    tot = lr.R_tot
    mean_l, _ = _bin_curve(lr.R_lambda, curve_bin)
    mean_e, _ = _bin_curve(lr.R_E, curve_bin)
    mean_t, std_t = _bin_curve(tot, curve_bin)
    curves = np.stack([mean_t, mean_l, mean_e, std_t], axis=-1).astype(np.float32)  # (B, bins, 4)
    return lr.policies, lr.Q, lr.visits, curves


@dataclass
class Study:
    """Everything a MORL study at one tau produced (arrays indexed [run k, beta b, ...]), with its configuration.

    config: the :class:`~lagpair.config.StudyConfig` that made it (``tau``, ``betas``,
    ``episodes``, ``seeds``, ``validate``, ``seed``, ``q0`` and ``params`` read it);
    curve_bin: the width in episodes of the stored learning-curve bins.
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
    timings: wall times of the learning and the validation (not part of the results).
    Objective vectors are (R_lambda, R_E) everywhere, as the Gymnasium vector reward.
    """

    config: StudyConfig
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

    # --- the configuration --------------------------------------------------
    @property
    def params(self) -> ControlParams:
        """The physical parameters of the study (f, c, T_max, lam_norm, the flow ...)."""
        return self.config.params()

    @property
    def tau(self) -> float:
        return self.config.tau

    @property
    def betas(self) -> np.ndarray:
        return np.asarray(self.config.betas, dtype=float)

    @property
    def episodes(self) -> int:
        return self.config.episodes

    @property
    def seeds(self) -> int:
        return self.config.seeds

    @property
    def validate(self) -> int:
        return self.config.validate

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def q0(self) -> float:
        return self.config.q0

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
        """(mean, stderr) of the 81 heuristics' <R_tot> at ``beta`` (Eq. totreward), (81,) each."""
        beta = check_beta("beta", beta)
        return CoMoments(self.validate, self.heuristic_mean, self.heuristic_M2).weighted(np.array([1.0, beta]))

    def baseline(self, name: str, b: int) -> dict:
        """Validated figures of "naive" or "passive" at beta index ``b`` (same flows as the learned ones)."""
        row = {"naive": NAIVE_ROW, "passive": PASSIVE_ROW}[name]
        mt, st = self.heuristic_R_tot(self.betas[b])
        return {"policy": HEURISTICS[row].tolist(), "R_lambda": float(self.heuristic_mean[row, 0]),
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
        """JSON-ready summary: the configuration and, per beta, the best learned policy, naive, passive,
        the best heuristic and the paired differences."""
        out = {"config": self.config.to_dict(), "tau": self.tau, "episodes": self.episodes, "seeds": self.seeds,
               "validate": self.validate, "seed": self.seed, "q0": self.q0, "timings": self.timings, "betas": []}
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
    def save(self, path, timings: bool = True) -> Path:
        """Write the study to ``path`` (must end in .npz): the arrays, and as JSON the config, curve_bin,
        the versions and (unless ``timings=False``) the timings.

        The write is atomic (:func:`lagpair.fileio.atomic_write`): a failure leaves an existing file as it
        was.  The same study gives the same bytes (with ``timings=False``).
        """
        path = check_output_path("path", path, ".npz")
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), np.ndarray)}
        meta = {"format": STUDY_FORMAT, "lagpair": __version__, "config": self.config.to_dict(),
                "curve_bin": self.curve_bin, "timings": self.timings if timings else {}}
        return atomic_write(path, lambda f: write_npz(f, {"meta": np.array(json.dumps(meta)), **arrays}))

    @classmethod
    def load(cls, path) -> "Study":
        """Read a study written by :meth:`save`, checked: one ValueError naming the file and what is wrong
        (not a study file, truncated, corrupt, hand-edited, non-finite), never unpickling."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"study file {str(path)!r}: does not exist (or is not a file)")
        try:
            meta, arrays = _read_npz(path)
            return _study_from(meta, arrays)
        except _BadFile as err:
            raise ValueError(f"study file {str(path)!r}: {err}") from None


class _BadFile(Exception):
    pass


def _read_npz(path):
    """The meta (dict) and the arrays of a study file; _BadFile on anything but a readable .npz of arrays."""
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise _BadFile("is a single .npy array, not a study (.npz)")
        with data:
            if "meta" not in data.files:
                raise _BadFile("has no 'meta' entry: not a study written by lagpair")
            meta = data["meta"]
            arrays = {k: data[k] for k in data.files if k != "meta"}
    except _BadFile:
        raise
    except (OSError, EOFError, ValueError, KeyError, TypeError, zipfile.BadZipFile, zlib.error, RuntimeError) as err:
        raise _BadFile(f"cannot be read as a .npz archive (truncated, corrupt or another format: "
                       f"{type(err).__name__}: {' '.join(str(err).split())[:120]})") from None
    bad = sorted(k for k, v in arrays.items() if not isinstance(v, np.ndarray))
    if bad:
        raise _BadFile(f"entries {bad} are not arrays")
    if not isinstance(meta, np.ndarray) or meta.shape != () or meta.dtype.kind != "U":
        raise _BadFile("its 'meta' entry is not a JSON text")
    try:
        meta = json.loads(str(meta))
    except json.JSONDecodeError as err:
        raise _BadFile(f"its 'meta' entry is not valid JSON ({err.msg})") from None
    if not isinstance(meta, dict):
        raise _BadFile("its 'meta' entry is not a JSON object")
    return meta, arrays


def _expected_arrays(K, B, bins):
    """{name: (shape, dtype kind)} of the arrays of a study of K runs, B betas and ``bins`` curve bins."""
    H = len(HEURISTICS)
    return {"policies": ((K, B, 16), "i"), "Q": ((K, B, 16, 15), "f"), "visits": ((K, B, 16, 15), "i"),
            "curves": ((K, B, bins, 4), "f"), "learned_mean": ((K, B, 2), "f"), "learned_stderr": ((K, B, 2), "f"),
            "learned_R_tot": ((K, B), "f"), "learned_R_tot_stderr": ((K, B), "f"),
            "heuristic_mean": ((H, 2), "f"), "heuristic_stderr": ((H, 2), "f"), "heuristic_M2": ((H, 2, 2), "f"),
            "minus_heuristics": ((K, B, H), "f"), "minus_heuristics_stderr": ((K, B, H), "f"),
            "best_run": ((B,), "i")}


def _study_from(meta, arrays) -> "Study":
    if meta.get("format") != STUDY_FORMAT:
        raise _BadFile(f"has format {meta.get('format')!r}, expected {STUDY_FORMAT} (written by another "
                       "version of lagpair: run `python -m lagpair study` again)")
    try:
        config = StudyConfig.from_dict(meta.get("config"))
    except ValueError as err:
        raise _BadFile(f"its configuration is invalid ({err})") from None
    curve_bin = meta.get("curve_bin")
    if isinstance(curve_bin, bool) or not isinstance(curve_bin, int) or not 1 <= curve_bin <= config.episodes:
        raise _BadFile(f"its curve_bin must be an integer in [1, {config.episodes}], got {curve_bin!r}")
    timings = meta.get("timings", {})
    if not isinstance(timings, dict):
        raise _BadFile(f"its timings must be a JSON object, got {timings!r}")
    K, B = config.seeds, len(config.betas)
    expected = _expected_arrays(K, B, config.episodes // curve_bin)
    if set(arrays) != set(expected):
        missing, extra = sorted(set(expected) - set(arrays)), sorted(set(arrays) - set(expected))
        raise _BadFile(f"has the wrong arrays (missing {missing}, unexpected {extra})")
    for name, (shape, kind) in expected.items():
        arr = arrays[name]
        if arr.shape != shape or arr.dtype.kind != kind:
            raise _BadFile(f"array {name!r} must have shape {shape} and dtype kind {kind!r} (the configuration "
                           f"says K = {K}, B = {B}), got shape {arr.shape}, dtype {arr.dtype}")
        if kind == "f" and not np.isfinite(arr).all():
            raise _BadFile(f"array {name!r} holds {int(np.size(arr) - np.isfinite(arr).sum())} non-finite values")
    _check_ranges(arrays, K)
    return Study(config=config, curve_bin=curve_bin, timings=timings, **arrays)


def _check_ranges(arrays, K):
    if ((arrays["policies"] < 0) | (arrays["policies"] > 14)).any():
        raise _BadFile("array 'policies' holds actions outside 0..14")
    if (arrays["visits"] < 0).any():
        raise _BadFile("array 'visits' holds negative counts")
    if ((arrays["best_run"] < 0) | (arrays["best_run"] >= K)).any():
        raise _BadFile(f"array 'best_run' holds runs outside 0..{K - 1}")
    for name in ("learned_stderr", "learned_R_tot_stderr", "heuristic_stderr", "minus_heuristics_stderr"):
        if (arrays[name] < 0).any():
            raise _BadFile(f"array {name!r} holds negative standard errors")


def check_study_memory(config: StudyConfig) -> None:
    """Refuse at once a study whose arrays would not fit in memory (:func:`lagpair.validation.check_memory`).

    Each process holds one learning run at a time (R_lambda, R_E per episode and beta, the schedule tables);
    the study keeps per run and beta its Q and visit tables, its curve bins, its validated figures and its
    paired differences with the 81 heuristics, and the validation holds the co-moments of every policy.
    """
    B, J = len(config.betas), config.params().n_decisions
    procs = n_processes(config.jobs, config.seeds)
    check_memory("episodes", config.episodes, procs * episode_bytes(B, J), procs * run_fixed_bytes(B, J),
                 split="fewer episodes per run, or fewer jobs (each process holds one run)")
    bins = config.episodes // config.bin_width
    # the validation's share of a run: its B policies, with the estimate validate_policies itself checks
    per_run = B * (8 * 2 * 16 * 15 + 4 * 4 * bins + 8 * 16 + 8 * 8 * len(HEURISTICS)) \
        + validation_bytes(B, procs) - validation_bytes(0, procs)
    check_memory("seeds", config.seeds, per_run, validation_bytes(0, procs),
                 split="fewer runs per study (studies of other seeds are independent runs)")


def run_study(config: StudyConfig | None = None) -> Study:
    """Sec. 3's protocol at one tau: ``config.seeds`` runs of ``config.episodes`` episodes for every beta, then
    validation of every learned policy with the 81 heuristics on ``config.validate`` common flows.

    All betas of run k learn on the same flows (stream "learning" of
    ``learning.run_seed(config.seed, k)``); all policies are validated on flows
    0..validate-1 of (seed, "validation").  ``config.jobs`` processes share the
    runs and then the validation chunks; the numbers do not depend on it.
    """
    config = StudyConfig() if config is None else config
    if not isinstance(config, StudyConfig):
        raise ValueError(f"config must be a StudyConfig, got {type(config).__name__}")
    params = config.params()
    curve_bin = config.bin_width
    check_study_memory(config)
    t0 = time.perf_counter()
    results = parallel_map(_one_run, [(config, params, k, curve_bin) for k in range(config.seeds)], config.jobs)
    policies = np.stack([r[0] for r in results])
    t1 = time.perf_counter()
    K, B = policies.shape[:2]
    betas = np.asarray(config.betas, dtype=float)
    # validate each distinct learned policy once
    flat = policies.reshape(K * B, -1)
    unique, inverse = np.unique(flat, axis=0, return_inverse=True)
    mom = validate_policies(unique, params, n_flows=config.validate, seed=config.seed, n_jobs=config.jobs)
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
        config=config, curve_bin=curve_bin, policies=policies, Q=np.stack([r[1] for r in results]),
        visits=np.stack([r[2] for r in results]), curves=np.stack([r[3] for r in results]),
        learned_mean=mean[inverse].reshape(K, B, 2), learned_stderr=stderr[inverse].reshape(K, B, 2),
        learned_R_tot=learned_R_tot, learned_R_tot_stderr=R_tot_se.reshape(K, B),
        heuristic_mean=hm, heuristic_stderr=hs, heuristic_M2=mom.h_M2,
        minus_heuristics=diff.reshape(K, B, 81), minus_heuristics_stderr=diff_se.reshape(K, B, 81),
        best_run=np.argmax(learned_R_tot, axis=0).astype(np.int64),
        timings={"learning_s": t1 - t0, "validation_s": t2 - t1, "total_s": t2 - t0,
                 "n_jobs": n_processes(config.jobs, config.seeds), "distinct_policies": int(unique.shape[0])})


def morl_study(**fields) -> Study:
    """:func:`run_study` with the configuration given as keywords: ``morl_study(tau=0.3, seeds=4)`` is
    ``run_study(StudyConfig(tau=0.3, seeds=4))`` (fields and defaults: :class:`~lagpair.config.StudyConfig`)."""
    return run_study(StudyConfig(**fields))


def learn_study(config: StudyConfig | None = None, *, beta: float | None = None, **changes) -> dict:
    """The ``learn`` command: Sec. 3's protocol at one beta, as one JSON-ready dict.

    The study is ``config`` (default: ``StudyConfig()``) with the fields
    ``changes`` replaced and, if given, ``betas = (beta,)``; it must hold one beta.
    Keys: "config" (:meth:`StudyConfig.to_dict`), "best" (the best learned policy:
    "policy" 16 ints, "R_lambda", "R_E", "R_tot" with stderrs, "run", "run_seed"),
    "runs" (one object per run with its validated figures), "naive", "passive"
    (same fields, validated on the same flows), "best_minus_naive",
    "best_minus_passive", "best_minus_best_heuristic" (paired differences with
    stderr and relative size), "best_heuristic", the scale, and under "timings" the wall times
    "learning_s", "validation_s", "elapsed_s" (the only entries that differ between two equal calls).
    """
    config = StudyConfig() if config is None else config
    if not isinstance(config, StudyConfig):
        raise ValueError(f"config must be a StudyConfig, got {type(config).__name__}")
    if beta is not None:
        changes["betas"] = (check_beta("beta", beta),)
    config = config.replace(**changes) if changes else config
    if len(config.betas) != 1:
        raise ValueError(f"betas must hold exactly one beta for learn_study, got {list(config.betas)}")
    t0 = time.perf_counter()
    st = run_study(config)
    summary = st.summary()["betas"][0]
    runs = []
    for k in range(st.seeds):
        # the last stored bins of the training curve: how the run was doing while learning
        tail = st.curves[k, 0, -max(1, st.curves.shape[2] // 10):, 0].mean()
        runs.append({"run": k, "run_seed": run_seed(st.seed, k), "policy": st.policies[k, 0].tolist(),
                     **st._learned(k, 0), "training_R_tot_last10pct": float(tail)})
    return {"config": config.to_dict(), "tau": st.tau, "beta": config.betas[0], "episodes": st.episodes,
            "seeds": st.seeds, "validate": st.validate, "seed": st.seed, "q0": st.q0,
            "gamma": config.schedule_exponent, "best": summary["best"], "runs": runs,
            "naive": summary["naive"], "passive": summary["passive"],
            "best_heuristic": summary["best_heuristic"], "best_minus_naive": summary["best_minus_naive"],
            "best_minus_passive": summary["best_minus_passive"],
            "best_minus_best_heuristic": summary["best_minus_best_heuristic"],
            "timings": {"learning_s": st.timings["learning_s"], "validation_s": st.timings["validation_s"],
                        "elapsed_s": time.perf_counter() - t0}}
