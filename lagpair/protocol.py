r"""The learning protocol of paper Sec. 3: many learning runs per beta, an honest selection, the best policy.

For each beta of a grid, K independent learning runs (seeds) of E episodes
(:func:`lagpair.learning.learn`; one simulated flow serves every beta of a
run).  Every learned greedy policy is then validated twice with the 81
heuristics (naive and passive are two of them), each time on flows common to
all (common random numbers, :mod:`lagpair.scoring`): on V **selection** flows
(stream "validation"), which choose the best learned policy of each beta (the
highest <R_tot> = <R_lambda> + beta <R_E>, Eq. totreward) and the best
heuristic, and on V independent **test** flows (stream "test"), on which the
chosen ones are reported.  The best of K runs looks better on the flows that
chose it than it is: :meth:`Study.selection_bias` measures by how much.

A study is defined by one :class:`lagpair.config.StudyConfig` (the named
scales ``StudyConfig.book()``, the default, and ``StudyConfig.paper()``:
K = 100, E = 50,000, V = 100,000); :func:`run_study` runs it as tasks
(:mod:`lagpair.tasks`: serially, on local processes or on a Dask cluster,
resumable from a folder of finished tasks) and returns a :class:`Study`, which
keeps its configuration and provenance and saves them with the compact results::

    python -m lagpair study --scale paper --out results/morl_tau0.3.npz

The numbers do not depend on where the tasks ran.  The paper's claims checked
on a study are in :mod:`lagpair.claims`; the file the book loads at paper
scale comes from ``python -m lagpair reproduce --scale paper``.
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .config import BETAS, SCALES, StudyConfig
from .fileio import BadFile, atomic_write, check_output_path, read_npz, write_npz
from .learning import episode_bytes, learn_taus, run_fixed_bytes, run_seed
from .params import ControlParams
from .parallel import n_processes
from .policies import NAIVE_ROW, PASSIVE_ROW, heuristic_codes
from .scoring import HEURISTICS, fold, moments_arrays, moments_from_arrays, validation_bytes, validation_ranges, \
    validation_task, validation_task_taus
from .stats import CoMoments, CrossMoments
from .tasks import connect, open_store, run_tasks
from .validation import check_beta, check_choice, check_memory

# BETAS (the default beta grid) is defined in lagpair.config; lagpair.bench and chapter 7 read it from here
__all__ = ["BETAS", "FLOWS", "Study", "Validated", "run_study", "morl_study", "learn_study", "learning_task",
           "run_digest", "verify_slice", "provenance"]

#: Version of the layout of the .npz written by :meth:`Study.save` (2: selection and test flows, compact;
#: 3: with the best policies' co-moments, so that any paired difference at any beta needs no new simulation).
STUDY_FORMAT = 3
#: The two validations of a study: the flows that choose the best policies, and the independent flows that
#: report them (streams of :mod:`lagpair.sampling`).
FLOWS = {"selection": "validation", "test": "test"}


def _bin_curve(x, width):
    n = x.shape[-1] // width
    xb = x[..., : n * width].reshape(x.shape[:-1] + (n, width))
    return xb.mean(-1), xb.std(-1)


def learning_task(config: StudyConfig, params_list, run: int, curve_bin: int) -> dict:
    """Task ``learn-<run>`` of a study: learning run ``run`` for every beta and every tau of ``params_list``, on
    one flow pass (:func:`lagpair.learning.learn_taus`).

    Returns the arrays a study keeps of it, with a leading tau axis (T): greedy ``policies`` (T, B, 16),
    ``Q`` and ``visits`` (T, B, 16, 15), and ``curves`` (T, B, bins, 4): per bin of ``curve_bin`` episodes the
    mean R_tot, R_lambda, R_E and the std of single-episode R_tot.  Slice t is the same bits as the task of
    ``params_list[t]`` alone.
    """
    runs = learn_taus(np.asarray(config.betas), list(params_list), episodes=config.episodes, seed=config.seed,
                      run=run, q0=config.q0, schedule_exponent=config.schedule_exponent)
    out = {"policies": [], "Q": [], "visits": [], "curves": []}
    for lr in runs:
        mean_l, _ = _bin_curve(lr.R_lambda, curve_bin)
        mean_e, _ = _bin_curve(lr.R_E, curve_bin)
        mean_t, std_t = _bin_curve(lr.R_tot, curve_bin)
        out["policies"].append(lr.policies)
        out["Q"].append(lr.Q)
        out["visits"].append(lr.visits)
        out["curves"].append(np.stack([mean_t, mean_l, mean_e, std_t], axis=-1).astype(np.float32))  # (B, bins, 4)
    return {name: np.stack(arrays) for name, arrays in out.items()}


def _slice(task: dict, t: int) -> dict:
    """Tau ``t`` of a learning task's arrays."""
    return {name: task[name][t] for name in ("policies", "Q", "visits", "curves")}


def _tail(curves) -> np.ndarray:
    """Mean training R_tot over the last 10% of the bins of a run's curves (B, bins, 4): (B,)."""
    return curves[:, -max(1, curves.shape[1] // 10):, 0].astype(float).mean(axis=1)


def run_digest(task: dict) -> np.ndarray:
    """SHA-256 (32 bytes) of a learning task's arrays (policies, Q, visits, curves, in that order)."""
    h = hashlib.sha256()
    for name in ("policies", "Q", "visits", "curves"):
        arr = np.ascontiguousarray(task[name])
        h.update(f"{name}{arr.dtype.str}{arr.shape}".encode())
        h.update(arr.tobytes())
    return np.frombuffer(h.digest(), dtype=np.uint8).copy()


@dataclass
class Validated:
    """One validation of a study's learned policies with the 81 heuristics, on the flows ``flows`` (common
    random numbers): "selection" (stream "validation", the flows that choose the best runs) or "test"
    (stream "test", independent flows that report them).

    mean, stderr (K, B, 2): (<R_lambda>, <R_E>) of every learned policy; R_tot, R_tot_stderr (K, B):
    <R_tot> at the run's beta (Eq. totreward); heuristic_mean, heuristic_stderr (81, 2), heuristic_M2
    (81, 2, 2) the centred sums of products (for <R_tot> stderrs at any beta); minus_heuristics,
    minus_heuristics_stderr (B, 81): the paired <R_tot> difference of the best learned policy of each
    beta (chosen on the selection flows) and each heuristic; best_M2 (B, 2, 2) the centred sums of products of
    the best learned policy of each beta and best_cross (B, 81, 2, 2) its co-moments with each heuristic (for
    its paired difference with any heuristic at any beta, :meth:`best_minus_heuristics`).  n: the number of flows.
    """

    flows: str
    n: int
    mean: np.ndarray
    stderr: np.ndarray
    R_tot: np.ndarray
    R_tot_stderr: np.ndarray
    heuristic_mean: np.ndarray
    heuristic_stderr: np.ndarray
    heuristic_M2: np.ndarray
    minus_heuristics: np.ndarray
    minus_heuristics_stderr: np.ndarray
    best_mean: np.ndarray
    best_M2: np.ndarray
    best_cross: np.ndarray

    ARRAYS = ("mean", "stderr", "R_tot", "R_tot_stderr", "heuristic_mean", "heuristic_stderr", "heuristic_M2",
              "minus_heuristics", "minus_heuristics_stderr", "best_mean", "best_M2", "best_cross")

    def best_minus_heuristics(self, b: int, beta: float):
        """(mean, stderr) of the paired <R_tot> difference at ``beta`` (Eq. totreward) of the best learned policy
        of beta index ``b`` and each of the 81 heuristics, (81,) each, from the stored co-moments."""
        beta = check_beta("beta", beta)
        x = CoMoments(self.n, self.best_mean[b][None], self.best_M2[b][None])
        y = CoMoments(self.n, self.heuristic_mean, self.heuristic_M2)
        mean, se = CrossMoments(x, y, self.best_cross[b][None]).difference(np.array([[1.0, beta]]))
        return mean[0], se[0]

    def heuristic_R_tot(self, beta: float):
        """(mean, stderr) of the 81 heuristics' <R_tot> at ``beta`` (Eq. totreward), (81,) each."""
        beta = check_beta("beta", beta)
        return CoMoments(self.n, self.heuristic_mean, self.heuristic_M2).weighted(np.array([1.0, beta]))


def _validated(flows, mom, inverse, betas, K, best_run) -> Validated:
    """The :class:`Validated` of one validation's moments (of the distinct policies, ``inverse`` maps runs)."""
    B = betas.size
    mean, stderr = mom.means()
    R_tot = np.empty(K * B)
    R_tot_se = np.empty(K * B)
    for b, beta in enumerate(betas):
        m, se = mom.R_tot(beta)
        rows = np.arange(b, K * B, B)
        R_tot[rows], R_tot_se[rows] = m[inverse[rows]], se[inverse[rows]]
    best_rows = inverse[best_run * B + np.arange(B)]
    diff = np.empty((B, len(HEURISTICS)))
    diff_se = np.empty_like(diff)
    for b, beta in enumerate(betas):
        db, sb = mom.minus_heuristics(beta)
        diff[b], diff_se[b] = db[best_rows[b]], sb[best_rows[b]]
    hm, hs = mom.heuristic_means()
    return Validated(flows=flows, n=int(mom.n), mean=mean[inverse].reshape(K, B, 2),
                     stderr=stderr[inverse].reshape(K, B, 2), R_tot=R_tot.reshape(K, B),
                     R_tot_stderr=R_tot_se.reshape(K, B), heuristic_mean=hm, heuristic_stderr=hs,
                     heuristic_M2=mom.h_M2, minus_heuristics=diff, minus_heuristics_stderr=diff_se,
                     best_mean=mom.x.mean[best_rows], best_M2=mom.x.M2[best_rows], best_cross=mom.C[best_rows])


@dataclass
class Study:
    """Everything a MORL study at one tau produced, compact, with its configuration (paper Sec. 3).

    config: the :class:`~lagpair.config.StudyConfig` that made it (``tau``, ``betas``, ``episodes``,
    ``seeds``, ``validate``, ``seed``, ``q0`` and ``params`` read it); curve_bin: the width in episodes
    of the stored learning-curve bins.
    policies (K, B, 16): the greedy policy learned by every run k and beta b;
    run_digest (K, 32): the SHA-256 of each run's full result (policies, Q, visits, curves; :func:`run_digest`),
    the proof that a recomputed run is the same bit for bit;
    best_run (B,): the run whose policy has the highest <R_tot> on the **selection** flows;
    best_Q (B, 16, 15): the Q table of each best run; curves (B, bins, 4): its learning curve (per bin the
    mean R_tot, R_lambda, R_E and the std of single-episode R_tot); training_tail (K, B): every run's mean
    training R_tot over its last 10% of episodes (the behaviour policy, exploring, not the greedy one);
    selection, test: the two :class:`Validated` (config.validate flows each, independent);
    first_task_mean (K, B, 2), first_task_heuristic_mean (81, 2): means on the flows of the first selection
    task (``scoring.validation_ranges``), for checking a slice of the study bit for bit (:func:`verify_slice`);
    timings: wall times (not part of the results); provenance: command, package version, commit, machine, date.
    Objective vectors are (R_lambda, R_E) everywhere, as the Gymnasium vector reward.
    """

    config: StudyConfig
    curve_bin: int
    policies: np.ndarray
    run_digest: np.ndarray
    best_run: np.ndarray
    best_Q: np.ndarray
    curves: np.ndarray
    training_tail: np.ndarray
    selection: Validated
    test: Validated
    first_task_mean: np.ndarray
    first_task_heuristic_mean: np.ndarray
    timings: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)

    ARRAYS = ("policies", "run_digest", "best_run", "best_Q", "curves", "training_tail", "first_task_mean",
              "first_task_heuristic_mean")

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

    @property
    def scale(self) -> str:
        """"paper" or "book" when the runs, episodes and flows are those of a named scale, else "custom"."""
        c = self.config
        for name, make in SCALES.items():
            ref = make()
            if (c.seeds, c.episodes, c.validate) == (ref.seeds, ref.episodes, ref.validate):
                return name
        return "custom"

    # --- derived ----------------------------------------------------------
    @property
    def heuristic_codes(self) -> np.ndarray:
        return heuristic_codes()

    def flows(self, flows: str) -> Validated:
        """The validation on ``flows``: "test" (reported figures) or "selection" (the flows that chose)."""
        check_choice("flows", flows, tuple(FLOWS))
        return self.test if flows == "test" else self.selection

    @property
    def best_policies(self) -> np.ndarray:
        """The best learned policy of each beta (chosen on the selection flows), (B, 16)."""
        return self.policies[self.best_run, np.arange(self.betas.size)]

    def best(self, b: int, flows: str = "test") -> dict:
        """JSON-ready figures of the best learned policy at beta index ``b``, on ``flows``."""
        k = int(self.best_run[b])
        return {"policy": self.policies[k, b].tolist(), "run": k, "run_seed": run_seed(self.seed, k),
                **self._learned(k, b, flows)}

    def _learned(self, k, b, flows="test"):
        v = self.flows(flows)
        return {"R_lambda": float(v.mean[k, b, 0]), "R_lambda_stderr": float(v.stderr[k, b, 0]),
                "R_E": float(v.mean[k, b, 1]), "R_E_stderr": float(v.stderr[k, b, 1]),
                "R_tot": float(v.R_tot[k, b]), "R_tot_stderr": float(v.R_tot_stderr[k, b])}

    def heuristic_R_tot(self, beta: float, flows: str = "test"):
        """(mean, stderr) of the 81 heuristics' <R_tot> at ``beta`` (Eq. totreward) on ``flows``, (81,) each."""
        return self.flows(flows).heuristic_R_tot(beta)

    def baseline(self, name: str, b: int, flows: str = "test") -> dict:
        """Figures of "naive" or "passive" at beta index ``b`` on ``flows`` (the learned policies' flows)."""
        row = {"naive": NAIVE_ROW, "passive": PASSIVE_ROW}[name]
        v = self.flows(flows)
        mt, st = v.heuristic_R_tot(self.betas[b])
        return {"policy": HEURISTICS[row].tolist(), "R_lambda": float(v.heuristic_mean[row, 0]),
                "R_lambda_stderr": float(v.heuristic_stderr[row, 0]), "R_E": float(v.heuristic_mean[row, 1]),
                "R_E_stderr": float(v.heuristic_stderr[row, 1]), "R_tot": float(mt[row]),
                "R_tot_stderr": float(st[row])}

    def best_minus(self, b: int, row: int, flows: str = "test") -> dict:
        """Paired <R_tot> difference best learned - heuristic ``row`` at beta index ``b`` on ``flows``,
        with its relative size (to |heuristic|)."""
        v = self.flows(flows)
        mt, _ = v.heuristic_R_tot(self.betas[b])
        d = float(v.minus_heuristics[b, row])
        return {"R_tot": d, "R_tot_stderr": float(v.minus_heuristics_stderr[b, row]), "relative": d / abs(float(mt[row]))}

    def best_heuristic(self, b: int) -> int:
        """Row of the heuristic with the highest <R_tot> at beta index ``b`` on the selection flows (chosen
        there like the best learned policy, reported on the test flows)."""
        mt, _ = self.selection.heuristic_R_tot(self.betas[b])
        return int(np.argmax(mt))

    def selection_bias(self, b: int) -> dict:
        """How much better the best learned policy of beta index ``b`` looks on the selection flows that chose it
        than on the test flows.

        "learned": its <R_tot> on both sets and their difference (with the stderr of independent flows);
        "offset": the same difference for passive, which no choice favours: what the two sets of flows differ
        by for every policy; "paired": the selection bias proper, the learned policy's margin over passive
        (a paired difference on each set) on the selection flows minus on the test flows, which removes that
        common offset, with its stderr.
        """
        k = int(self.best_run[b])
        beta = self.betas[b]
        sel_h, sel_hs = self.selection.heuristic_R_tot(beta)
        tst_h, tst_hs = self.test.heuristic_R_tot(beta)

        def pair(a, sa, t, st):
            return {"selection": float(a), "test": float(t), "bias": float(a - t),
                    "bias_stderr": float(np.hypot(sa, st))}

        return {"learned": pair(self.selection.R_tot[k, b], self.selection.R_tot_stderr[k, b],
                                self.test.R_tot[k, b], self.test.R_tot_stderr[k, b]),
                "offset": pair(sel_h[PASSIVE_ROW], sel_hs[PASSIVE_ROW], tst_h[PASSIVE_ROW], tst_hs[PASSIVE_ROW]),
                "paired": pair(self.selection.minus_heuristics[b, PASSIVE_ROW],
                               self.selection.minus_heuristics_stderr[b, PASSIVE_ROW],
                               self.test.minus_heuristics[b, PASSIVE_ROW],
                               self.test.minus_heuristics_stderr[b, PASSIVE_ROW])}

    def summary(self) -> dict:
        """JSON-ready summary: the configuration and, per beta, the best learned policy, naive, passive,
        the best heuristic and the paired differences, on the test flows, and the selection bias."""
        out = {"config": self.config.to_dict(), "tau": self.tau, "episodes": self.episodes, "seeds": self.seeds,
               "validate": self.validate, "seed": self.seed, "q0": self.q0, "flows": "test",
               "timings": self.timings, "provenance": self.provenance, "betas": []}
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
                "best_minus_best_heuristic": self.best_minus(b, h),
                "selection_bias": self.selection_bias(b)})
        return out

    # --- files --------------------------------------------------------------
    def save(self, path, timings: bool = True) -> Path:
        """Write the study to ``path`` (must end in .npz): the arrays, and as JSON the config, curve_bin,
        the versions, the provenance and (unless ``timings=False``) the timings and provenance.

        The write is atomic (:func:`lagpair.fileio.atomic_write`): a failure leaves an existing file as it
        was.  The same study gives the same bytes (with ``timings=False``).
        """
        path = check_output_path("path", path, ".npz")
        arrays = {name: getattr(self, name) for name in self.ARRAYS}
        for v in (self.selection, self.test):
            arrays.update({f"{v.flows}_{name}": getattr(v, name) for name in Validated.ARRAYS})
        meta = {"format": STUDY_FORMAT, "lagpair": __version__, "config": self.config.to_dict(),
                "curve_bin": self.curve_bin, "n_selection": self.selection.n, "n_test": self.test.n,
                "timings": self.timings if timings else {}, "provenance": self.provenance if timings else {}}
        return atomic_write(path, lambda f: write_npz(f, {"meta": np.array(json.dumps(meta)), **arrays}))

    @classmethod
    def load(cls, path) -> "Study":
        """Read a study written by :meth:`save`, checked: one ValueError naming the file and what is wrong
        (not a study file, truncated, corrupt, hand-edited, non-finite), never unpickling; every array's
        name, dtype and shape is checked from its header before any is decompressed
        (:func:`lagpair.fileio.read_npz`)."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"study file {str(path)!r}: does not exist (or is not a file)")
        meta, arrays = _read_npz(path)
        try:
            return _study_from(meta, arrays)
        except _BadFile as err:
            raise ValueError(f"study file {str(path)!r}: {err}") from None


class _BadFile(BadFile):
    pass


def _read_npz(path):
    """The meta (dict) and the arrays of a study file, the arrays checked against the shapes its meta implies
    before any is decompressed; one ValueError naming the file on anything but a study's .npz of arrays."""
    def schema(meta):
        config, curve_bin, _, _ = _study_meta(meta)
        return _expected_arrays(config.seeds, len(config.betas), config.episodes // curve_bin)

    arrays = read_npz(path, schema, what="study file")
    return arrays.pop("meta"), arrays


def _expected_arrays(K, B, bins):
    """{name: (shape, dtype kind)} of the arrays of a study of K runs, B betas and ``bins`` curve bins."""
    H = len(HEURISTICS)
    out = {"policies": ((K, B, 16), "i"), "run_digest": ((K, 32), "u"), "best_run": ((B,), "i"),
           "best_Q": ((B, 16, 15), "f"), "curves": ((B, bins, 4), "f"), "training_tail": ((K, B), "f"), "first_task_mean": ((K, B, 2), "f"),
           "first_task_heuristic_mean": ((H, 2), "f")}
    for flows in FLOWS:
        out.update({f"{flows}_mean": ((K, B, 2), "f"), f"{flows}_stderr": ((K, B, 2), "f"),
                    f"{flows}_R_tot": ((K, B), "f"), f"{flows}_R_tot_stderr": ((K, B), "f"),
                    f"{flows}_heuristic_mean": ((H, 2), "f"), f"{flows}_heuristic_stderr": ((H, 2), "f"),
                    f"{flows}_heuristic_M2": ((H, 2, 2), "f"), f"{flows}_minus_heuristics": ((B, H), "f"),
                    f"{flows}_minus_heuristics_stderr": ((B, H), "f"), f"{flows}_best_mean": ((B, 2), "f"),
                    f"{flows}_best_M2": ((B, 2, 2), "f"), f"{flows}_best_cross": ((B, H, 2, 2), "f")})
    return out


def _study_meta(meta: dict):
    """(config, curve_bin, {flows: n}, {"timings", "provenance"}) of a study file's meta, checked (_BadFile)."""
    if meta.get("format") != STUDY_FORMAT:
        raise _BadFile(f"has format {meta.get('format')!r}, expected {STUDY_FORMAT} (written by another "
                       "version of lagpair: run `python -m lagpair study` again)")
    try:
        config = StudyConfig.from_dict(meta.get("config"))
    except (ValueError, TypeError) as err:
        raise _BadFile(f"its configuration is invalid ({' '.join(str(err).split())[:160]})") from None
    curve_bin = meta.get("curve_bin")
    if isinstance(curve_bin, bool) or not isinstance(curve_bin, int) or not 1 <= curve_bin <= config.episodes:
        raise _BadFile(f"its curve_bin must be an integer in [1, {config.episodes}], got {curve_bin!r}")
    extra = {}
    for name in ("timings", "provenance"):
        extra[name] = meta.get(name, {})
        if not isinstance(extra[name], dict):
            raise _BadFile(f"its {name} must be a JSON object, got {str(extra[name])[:40]}")
    n = {}
    for flows in FLOWS:
        n[flows] = meta.get(f"n_{flows}")
        if isinstance(n[flows], bool) or not isinstance(n[flows], int) or n[flows] != config.validate:
            raise _BadFile(f"its n_{flows} must equal validate = {config.validate}, got {n[flows]!r}")
    return config, curve_bin, n, extra


def _study_from(meta, arrays) -> "Study":
    """The Study of a file's meta and arrays (names, shapes and dtypes already checked by :func:`_read_npz`):
    the values checked (finite, in range); _BadFile naming what is wrong."""
    config, curve_bin, n, extra = _study_meta(meta)
    expected = _expected_arrays(config.seeds, len(config.betas), config.episodes // curve_bin)
    if set(arrays) != set(expected):
        missing, unexpected = sorted(set(expected) - set(arrays)), sorted(set(arrays) - set(expected))
        raise _BadFile(f"has the wrong arrays (missing {missing}, unexpected {unexpected})")
    for name, (shape, kind) in expected.items():
        arr = arrays[name]
        if arr.shape != shape or arr.dtype.kind != kind:
            raise _BadFile(f"array {name!r} must have shape {shape} and dtype kind {kind!r}, got shape "
                           f"{arr.shape}, dtype {arr.dtype}")
        if kind == "f" and not np.isfinite(arr).all():
            raise _BadFile(f"array {name!r} holds {int(np.size(arr) - np.isfinite(arr).sum())} non-finite values")
    _check_ranges(arrays, config.seeds)
    validated = {flows: Validated(flows=flows, n=n[flows], **{k: arrays.pop(f"{flows}_{k}") for k in Validated.ARRAYS})
                 for flows in FLOWS}
    return Study(config=config, curve_bin=curve_bin, **validated, **arrays, **extra)


def _check_ranges(arrays, K):
    """Refuse (_BadFile) actions outside 0..14, best runs outside 0..K-1, negative standard errors or
    co-moments with a negative variance."""
    if ((arrays["policies"] < 0) | (arrays["policies"] > 14)).any():
        raise _BadFile("array 'policies' holds actions outside 0..14")
    if ((arrays["best_run"] < 0) | (arrays["best_run"] >= K)).any():
        raise _BadFile(f"array 'best_run' holds runs outside 0..{K - 1}")
    for flows in FLOWS:
        for name in ("stderr", "R_tot_stderr", "heuristic_stderr", "minus_heuristics_stderr"):
            if (arrays[f"{flows}_{name}"] < 0).any():
                raise _BadFile(f"array {flows + '_' + name!r} holds negative standard errors")
        if (np.diagonal(arrays[f"{flows}_heuristic_M2"], axis1=-2, axis2=-1) < 0).any():
            raise _BadFile(f"array {flows + '_heuristic_M2'!r} holds negative sums of squares (its diagonal)")


def check_study_memory(config: StudyConfig) -> None:
    """Refuse at once a study whose arrays would not fit in memory (:func:`lagpair.validation.check_memory`).

    Each process holds one learning run at a time (R_lambda, R_E per episode and beta, the schedule tables);
    the study keeps per run and beta its Q and visit tables and its curve bins until the end, its validated
    figures, and the validation holds the co-moments of every policy with the 81 heuristics.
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


def check_pass_memory(configs) -> None:
    """Refuse at once studies whose learning pass would not fit in memory: each process holds one learning run
    of every tau of a pass at a time (:func:`lagpair.learning.episode_bytes` summed over the taus)."""
    B = len(configs[0].betas)
    procs = n_processes(configs[0].jobs, configs[0].seeds)
    Js = [c.params().n_decisions for c in configs]
    check_memory("episodes", configs[0].episodes, procs * sum(episode_bytes(B, J) for J in Js),
                 procs * sum(run_fixed_bytes(B, J) for J in Js),
                 split="fewer episodes per run, fewer taus per command, or fewer jobs (each process holds one run)")


def provenance(command: str | None = None) -> dict:
    """Where and how a results file was made: the command, the package version, the git commit (if the package
    runs from a checkout; "+local changes" when tracked files differ from it), the machine (platform, cores,
    memory) and the date (UTC).  Taken when a computation starts."""
    import datetime
    import os
    import platform
    import subprocess

    root = Path(__file__).resolve().parent.parent
    commit = None
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        if out.returncode == 0:
            commit = out.stdout.strip() + ("+local changes" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        memory = None
    return {"command": command, "lagpair": __version__, "commit": commit,
            "machine": {"platform": platform.platform(), "python": platform.python_version(),
                        "cores": os.cpu_count(), "memory_GiB": None if memory is None else round(memory / 2**30, 1)},
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def _check_configs(configs) -> list:
    """A non-empty list of StudyConfig that differ in tau alone, each tau once."""
    configs = list(configs)
    if not configs or not all(isinstance(c, StudyConfig) for c in configs):
        raise ValueError("config must be a StudyConfig (or a non-empty list of them that differ in tau alone)")
    base = configs[0].replace(tau=configs[0].tau)
    for c in configs[1:]:
        if c.replace(tau=base.tau) != base:
            raise ValueError(f"configs must differ in tau alone (tau = {c.tau:g} differs from tau = {base.tau:g} "
                             "in other fields)")
    taus = [c.tau for c in configs]
    if len(set(taus)) != len(taus):
        raise ValueError(f"configs must have distinct taus, got {taus}")
    return configs


def study_record(configs) -> dict:
    """What the numbers of the studies of ``configs`` depend on (the task store's record): the configuration,
    its tau replaced by the list of taus when there are several."""
    record = configs[0].to_dict()
    if len(configs) > 1:
        record["tau"] = [c.tau for c in configs]
    return record


def study_tasks(configs, curve_bin: int) -> dict:
    """The learning tasks of the studies of ``configs``: ``learn-<k>`` (one pass, every tau) or, when the taus
    need several passes, ``learn-<k>-p<i>``; each maps to (its task function's arguments, the taus' indices)."""
    params = [c.params() for c in configs]
    groups = _passes_of([c.params() for c in configs])
    tasks = {}
    for k in range(configs[0].seeds):
        for i, group in enumerate(groups):
            key = f"learn-{k:04d}" if len(groups) == 1 else f"learn-{k:04d}-p{i}"
            tasks[key] = ((configs[0], [params[t] for t in group], k, curve_bin), group)
    return tasks


def run_study(config: StudyConfig | None = None, cache=None, scheduler=None, progress: bool = False,
              command: str | None = None, record: dict | None = None) -> Study:
    """Sec. 3's protocol at one tau, as tasks: ``config.seeds`` learning runs of ``config.episodes`` episodes for
    every beta, then the validation of every learned policy with the 81 heuristics on ``config.validate``
    selection flows, which choose the best run of each beta, and on as many independent test flows, which
    report it.  :func:`run_studies` with one configuration (the arguments are those of :func:`run_studies`).
    """
    config = StudyConfig() if config is None else config
    return run_studies([config], cache=cache, scheduler=scheduler, progress=progress, command=command,
                       record=record)[config.tau]


def run_studies(configs, cache=None, scheduler=None, progress: bool = False, command: str | None = None,
                record: dict | None = None, heuristic_taus=()) -> dict:
    """Sec. 3's protocol at every tau of ``configs`` (StudyConfigs that differ in tau alone), as one set of tasks.

    All betas and all taus of run k learn on the same flows (stream "learning" of
    ``learning.run_seed(config.seed, k)``), integrated once per run (:func:`learning_task`).  Then every tau's
    distinct learned policies are validated with the 81 heuristics on flows 0..validate-1 of (seed,
    "validation") and of (seed, "test"), all taus on one flow pass per task
    (:func:`lagpair.scoring.validation_task_taus`); ``heuristic_taus`` (taus without a study) join that pass
    with the heuristics alone.  The tasks (:mod:`lagpair.tasks`: ``learn-<k>``, then
    ``<flows>-<digest>-<first>+<count>`` over every tau's distinct policies and a range of flows) run on ``config.jobs`` local processes or,
    with ``scheduler`` (an address or a ``distributed.Client``), on a Dask cluster; with ``cache`` (a folder,
    or an opened :class:`~lagpair.tasks.TaskStore`) each finished task is stored there as it completes and a
    computation started again with the same folder recomputes only the missing ones.  The numbers do not
    depend on any of this.  ``progress``: one tqdm bar over all the tasks; ``command``: recorded in the
    provenance, which is taken now (or is ``record``).  Returns {tau: Study} and, under "heuristics",
    {tau: {flows: CoMoments}} of the heuristic taus.
    """
    configs = _check_configs(configs)
    base = configs[0]
    heuristic_taus = [float(t) for t in heuristic_taus if float(t) not in {c.tau for c in configs}]
    params = [c.params() for c in configs] + [base.replace(tau=t).params() for t in heuristic_taus]
    curve_bin = base.bin_width
    for c in configs:
        check_study_memory(c)
    check_pass_memory(configs)
    store = open_store(cache, {**study_record(configs), **({"heuristic_taus": heuristic_taus} if heuristic_taus
                                                            else {})})
    record = dict(provenance(command) if record is None else record)  # at the start: what runs is what was loaded
    client = connect(scheduler) if isinstance(scheduler, str) else scheduler  # unreachable: refused now
    where = None if client is None else str(client.scheduler.address)
    jobs = base.jobs
    learning = study_tasks(configs, curve_bin)
    ranges = validation_ranges(base.validate)
    passes = _passes_of(params)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(learning) + len(passes) * len(FLOWS) * len(ranges), desc="tasks", unit="task")
    try:
        t0 = time.perf_counter()
        run_tasks(_any_task, {key: ("learn", args) for key, (args, _) in learning.items()}, store, jobs, client, bar)
        t1 = time.perf_counter()
        runs = {t: [] for t in range(len(configs))}
        for key in sorted(learning):
            task, group = store[key], learning[key][1]
            for i, t in enumerate(group):
                runs[t].append(_slice(task, i))
        distinct = []
        for t in range(len(params)):
            if t < len(configs):
                policies = np.stack([r["policies"] for r in runs[t]])
                K, B = policies.shape[:2]
                unique, inverse = np.unique(policies.reshape(K * B, -1), axis=0, return_inverse=True)
                distinct.append((policies, unique, inverse.ravel()))
            else:
                distinct.append((None, np.zeros((0, 16), dtype=np.int64), None))
        validations = {}
        for g, group in enumerate(passes):
            uniques = [distinct[t][1] for t in group]
            digest = hashlib.sha256()
            for t, u in zip(group, uniques):
                digest.update(f"{params[t].tau!r}".encode() + np.ascontiguousarray(u, dtype=np.int64).tobytes())
            tag = digest.hexdigest()[:8] + ("" if len(passes) == 1 else f"-p{g}")
            for flows, stream in FLOWS.items():
                for first, count in ranges:
                    # the key names the flows it covers: a task of another chunking is never taken for this one
                    validations[f"{flows}-{tag}-{first:07d}+{count}"] = (g, flows, (uniques, [params[t] for t in group],
                                                                                base.seed, stream, first, count))
        run_tasks(_any_task, {key: ("validate", args) for key, (_, _, args) in validations.items()}, store, jobs,
                  client, bar)
        t2 = time.perf_counter()
    finally:
        if bar is not None:
            bar.close()
        if client is not None and client is not scheduler:
            client.close()
    moments = {t: {flows: [] for flows in FLOWS} for t in range(len(params))}
    for key in sorted(validations):
        g, flows, _ = validations[key]
        arrays = store[key]
        for i, t in enumerate(passes[g]):
            moments[t][flows].append(moments_from_arrays({k[len(f"t{i}_"):]: v for k, v in arrays.items()
                                                          if k.startswith(f"t{i}_")}))
    out = {}
    for t, c in enumerate(configs):
        policies, unique, inverse = distinct[t]
        out[c.tau] = _assemble(c, curve_bin, runs[t], policies, unique, inverse, moments[t],
                               {"learning_s": t1 - t0, "validation_s": t2 - t1, "total_s": t2 - t0,
                                "n_jobs": n_processes(jobs, c.seeds), "distinct_policies": int(unique.shape[0]),
                                "scheduler": where, "taus_in_pass": len(params)}, record)
    out["heuristics"] = {tau: {flows: fold(moments[len(configs) + h][flows]).y for flows in FLOWS}
                         for h, tau in enumerate(heuristic_taus)}
    return out


def _passes_of(params) -> list:
    """The indices of ``params`` grouped into flow passes: equal episode lengths (every one under "truncate")."""
    groups: dict = {}
    for t, p in enumerate(params):
        groups.setdefault(p.n_steps, []).append(t)
    return list(groups.values())


def _validation_task(policies_list, params_list, seed, stream, first, count) -> dict:
    """A validation task of :func:`run_studies`: the moments of every tau of a pass, keyed ``t<i>_<name>``."""
    out = {}
    for i, m in enumerate(validation_task_taus(policies_list, params_list, seed, stream, first, count)):
        out.update({f"t{i}_{k}": v for k, v in moments_arrays(m).items()})
    return out


def _any_task(kind: str, args) -> dict:
    """The one task function of :func:`run_studies`: a learning task or a validation task."""
    if kind == "learn":
        return learning_task(*args)
    if kind == "validate":
        return _validation_task(*args)
    raise ValueError(f"kind must be 'learn' or 'validate', got {kind!r}")


def _assemble(config, curve_bin, runs, policies, unique, inverse, moments, timings, record) -> Study:
    """The :class:`Study` of one tau from its learning runs and the moments of its two validations."""
    K, B = policies.shape[:2]
    betas = np.asarray(config.betas, dtype=float)
    sel_R_tot = np.empty((K, B))
    selection = fold(moments["selection"])
    for b, beta in enumerate(betas):
        sel_R_tot[:, b] = selection.R_tot(beta)[0][inverse[np.arange(b, K * B, B)]]
    best_run = np.argmax(sel_R_tot, axis=0).astype(np.int64)
    first = moments["selection"][0]
    return Study(
        config=config, curve_bin=curve_bin, policies=policies, run_digest=np.stack([run_digest(r) for r in runs]),
        best_run=best_run, best_Q=np.stack([runs[best_run[b]]["Q"][b] for b in range(B)]),
        curves=np.stack([runs[best_run[b]]["curves"][b] for b in range(B)]),
        training_tail=np.stack([_tail(r["curves"]) for r in runs]),
        selection=_validated("selection", selection, inverse, betas, K, best_run),
        test=_validated("test", fold(moments["test"]), inverse, betas, K, best_run),
        first_task_mean=first.x.mean[inverse].reshape(K, B, 2), first_task_heuristic_mean=first.y.mean,
        timings=timings, provenance=record)


def verify_slice(study: Study, runs=(0, 1), betas=(0, -1)) -> dict:
    """Recompute a slice of ``study`` and compare it bit for bit: learning runs ``runs`` (their full results,
    by :func:`run_digest`, and their policies) and, for their policies at beta indices ``betas``, the means on
    the flows of the first selection task.  Returns {"runs": [bool], "first_task": [bool], "heuristics": bool}."""
    config, params = study.config, study.params
    out = {"runs": [], "first_task": []}
    first, count = validation_ranges(config.validate)[0]
    pols = []
    for k in runs:
        task = _slice(learning_task(config, [params], int(k), study.curve_bin), 0)
        out["runs"].append(bool(np.array_equal(run_digest(task), study.run_digest[k])
                                and np.array_equal(task["policies"], study.policies[k])))
        pols += [task["policies"][b] for b in betas]
    mom = validation_task(np.array(pols), params, config.seed, FLOWS["selection"], first, count)
    i = 0
    for k in runs:
        for b in betas:
            out["first_task"].append(bool(np.array_equal(mom.x.mean[i], study.first_task_mean[k, b])))
            i += 1
    out["heuristics"] = bool(np.array_equal(mom.y.mean, study.first_task_heuristic_mean))
    return out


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
    "runs" (one object per run with its figures on the test flows, and "selection_R_tot" with its stderr,
    on the selection flows that chose the best), "naive", "passive" (same fields, on the same test flows),
    "best_minus_naive", "best_minus_passive", "best_minus_best_heuristic" (paired differences with
    stderr and relative size, test flows), "best_heuristic" (chosen on the selection flows),
    "selection_bias" (:meth:`Study.selection_bias`), the scale, and under "timings" the wall times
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
        tail = st.training_tail[k, 0]  # how the run was doing while learning (exploring)
        runs.append({"run": k, "run_seed": run_seed(st.seed, k), "policy": st.policies[k, 0].tolist(),
                     **st._learned(k, 0), "selection_R_tot": float(st.selection.R_tot[k, 0]),
                     "selection_R_tot_stderr": float(st.selection.R_tot_stderr[k, 0]),
                     "training_R_tot_last10pct": float(tail)})
    return {"config": config.to_dict(), "tau": st.tau, "beta": config.betas[0], "episodes": st.episodes,
            "seeds": st.seeds, "validate": st.validate, "seed": st.seed, "q0": st.q0,
            "gamma": config.schedule_exponent, "best": summary["best"], "runs": runs,
            "naive": summary["naive"], "passive": summary["passive"],
            "best_heuristic": summary["best_heuristic"], "best_minus_naive": summary["best_minus_naive"],
            "best_minus_passive": summary["best_minus_passive"],
            "best_minus_best_heuristic": summary["best_minus_best_heuristic"],
            "selection_bias": summary["selection_bias"], "timings": {"learning_s": st.timings["learning_s"], "validation_s": st.timings["validation_s"],
                        "elapsed_s": time.perf_counter() - t0}}
