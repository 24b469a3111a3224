"""A MORL study's result, held as moments: :class:`Study` and its two validations, :class:`Validated`.

A study at one tau (paper Sec. 3) is what the protocol of :mod:`lagpair.study.protocol` produced: the greedy
policies of every run and beta, the best run of each beta (chosen on the selection flows), and, on the
selection and on the independent test flows, the moments of every learned policy and of the 81 heuristics
-- means, centred co-moments, and the co-moments of the best policies with each heuristic -- so that every
figure and claim (<R_tot> at any beta, any paired difference, the selection bias, heights above the
tau -> 0 line, hypervolume inputs) is a method on it, with no new simulation.  Its file format (an .npz of
compact arrays and a JSON record, read through :func:`lagpair._runtime.fileio.read_npz`, which checks every member
from its header before anything is decompressed) is declared once, in :func:`_expected_arrays`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import json

import numpy as np

from lagpair import __version__
from lagpair.study.config import SCALES, StudyConfig
from lagpair._runtime.fileio import BadFile, atomic_write, check_output_path, read_npz, write_npz
from lagpair.control.learning import run_seed
from lagpair.model.params import ControlParams
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, heuristic_codes
from lagpair.study.validation import HEURISTICS
from lagpair.control.stats import CoMoments, CrossMoments
from lagpair._runtime.checks import check_beta, check_choice

__all__ = ["STUDY_FORMAT", "FLOWS", "Study", "Validated"]

#: Version of the layout of the .npz written by :meth:`Study.save` (2: selection and test flows, compact;
#: 3: with the best policies' co-moments, so that any paired difference at any beta needs no new simulation).
STUDY_FORMAT = 3
#: The two validations of a study: the flows that choose the best policies, and the independent flows that
#: report them (streams of :mod:`lagpair.model.sampling`).
FLOWS = {"selection": "validation", "test": "test"}


#: The arrays of a study file, each (shape in K runs, B betas, S states of the observation model (16 for
#: "paper", ``config.observation``; a format-3 file without the field is "paper"), H = 81 heuristics and
#: ``bins`` curve bins, dtype kind): the fields of :class:`Study` that are arrays, in this order.
STUDY_SCHEMA = {
    "policies": (("K", "B", "S"), "i"), "run_digest": (("K", 32), "u"), "best_run": (("B",), "i"),
    "best_Q": (("B", "S", 15), "f"), "curves": (("B", "bins", 4), "f"), "training_tail": (("K", "B"), "f"),
    "first_task_mean": (("K", "B", 2), "f"), "first_task_heuristic_mean": (("H", 2), "f"),
}
#: The arrays of each validation (:class:`Validated`), stored as ``<flows>_<name>``.
VALIDATED_SCHEMA = {
    "mean": (("K", "B", 2), "f"), "stderr": (("K", "B", 2), "f"), "R_tot": (("K", "B"), "f"),
    "R_tot_stderr": (("K", "B"), "f"), "heuristic_mean": (("H", 2), "f"), "heuristic_stderr": (("H", 2), "f"),
    "heuristic_M2": (("H", 2, 2), "f"), "minus_heuristics": (("B", "H"), "f"),
    "minus_heuristics_stderr": (("B", "H"), "f"), "best_mean": (("B", 2), "f"), "best_M2": (("B", 2, 2), "f"),
    "best_cross": (("B", "H", 2, 2), "f"),
}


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

    ARRAYS = tuple(VALIDATED_SCHEMA)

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

    @classmethod
    def from_moments(cls, flows: str, mom, inverse, betas, K: int, best_run) -> "Validated":
        """The validation on ``flows`` of a study of K runs at ``betas`` from the moments ``mom``
        (:class:`~lagpair.study.validation.ValidationMoments`) of its distinct policies: ``inverse`` (K * B,) maps
        run k and beta index b to its row k * B + b, ``best_run`` (B,) the best run of each beta."""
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
        return cls(flows=flows, n=int(mom.n), mean=mean[inverse].reshape(K, B, 2),
                   stderr=stderr[inverse].reshape(K, B, 2), R_tot=R_tot.reshape(K, B),
                   R_tot_stderr=R_tot_se.reshape(K, B), heuristic_mean=hm, heuristic_stderr=hs,
                   heuristic_M2=mom.h_M2, minus_heuristics=diff, minus_heuristics_stderr=diff_se,
                   best_mean=mom.x.mean[best_rows], best_M2=mom.x.M2[best_rows], best_cross=mom.C[best_rows])


@dataclass
class Study:
    """Everything a MORL study at one tau produced, compact, with its configuration (paper Sec. 3).

    config: the :class:`~lagpair.study.config.StudyConfig` that made it (``tau``, ``betas``, ``episodes``,
    ``seeds``, ``validate``, ``seed``, ``q0`` and ``params`` read it); curve_bin: the width in episodes
    of the stored learning-curve bins.
    policies (K, B, S): the greedy policy learned by every run k and beta b, over the S states of
    ``config.observation`` (16 for "paper");
    run_digest (K, 32): the SHA-256 of each run's full result (policies, Q, visits, curves; :func:`run_digest`),
    the proof that a recomputed run is the same bit for bit;
    best_run (B,): the run whose policy has the highest <R_tot> on the **selection** flows;
    best_Q (B, S, 15): the Q table of each best run; curves (B, bins, 4): its learning curve (per bin the
    mean R_tot, R_lambda, R_E and the std of single-episode R_tot); training_tail (K, B): every run's mean
    training R_tot over its last 10% of episodes (the behaviour policy, exploring, not the greedy one);
    selection, test: the two :class:`Validated` (config.validate flows each, independent);
    first_task_mean (K, B, 2), first_task_heuristic_mean (81, 2): means on the flows of the first selection
    task (``scoring.validation_ranges``), for checking a slice of the study bit for bit (:func:`verify_slice`);
    timings: wall times (not part of the results); provenance: command, package version, commit, machine, date.
    Objective vectors are (R_lambda, R_E) everywhere, as the Gymnasium vector reward.

    A study is made by :func:`lagpair.study.protocol.run_study` or read by :meth:`load`, not built by hand.

    Parameters
    ----------
    config : StudyConfig
        The configuration that made it.
    curve_bin : int
        Width in episodes of the learning-curve bins.
    policies, run_digest, best_run, best_Q, curves, training_tail : ndarray
        The learned tables and what the runs produced, with the shapes above.
    selection, test : Validated
        The moments of every learned policy and the 81 heuristics on the selection and the test flows.
    first_task_mean, first_task_heuristic_mean : ndarray
        Means on the first selection task's flows (:func:`verify_slice`).
    timings, provenance : dict
        Wall times, and what computed the study where and when.

    Returns
    -------
    Study
        Its answers are methods computed from the moments: :meth:`best`, :meth:`baseline`,
        :meth:`best_minus`, :meth:`best_heuristic`, :meth:`selection_bias`, :meth:`summary`; :meth:`save`
        writes it.

    Examples
    --------
    >>> import lagpair as lp
    >>> study = lp.load_study(0.3)  # the committed paper-scale study
    >>> study.seeds, study.episodes, study.validate, study.betas.size
    (100, 50000, 100000, 12)
    >>> study.best_policies.shape  # the best run's table for each beta
    (12, 16)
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

    ARRAYS = tuple(STUDY_SCHEMA)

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
        """The best learned policy of each beta (chosen on the selection flows), (B, S)."""
        return self.policies[self.best_run, np.arange(self.betas.size)]

    def best(self, b: int, flows: str = "test") -> dict:
        """JSON-ready figures of the best learned policy at beta index ``b``, on ``flows``."""
        k = int(self.best_run[b])
        return {"policy": self.policies[k, b].tolist(), "run": k, "run_seed": run_seed(self.seed, k),
                **self.run_figures(k, b, flows)}

    def run_figures(self, k: int, b: int, flows: str = "test") -> dict:
        """JSON-ready figures of the policy of run ``k`` at beta index ``b`` on ``flows``: <R_lambda>, <R_E> and
        <R_tot> at that beta (Eq. totreward), each with its standard error."""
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

        The write is atomic (:func:`lagpair._runtime.fileio.atomic_write`): a failure leaves an existing file as it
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
        (:func:`lagpair._runtime.fileio.read_npz`).

        Parameters
        ----------
        path : path-like
            The ``.npz`` file.

        Returns
        -------
        Study
            The study as it was saved.

        Raises
        ------
        ValueError
            If the file is missing, not a study file, truncated, corrupt or hand-edited (naming the file).

        Examples
        --------
        >>> import lagpair as lp
        >>> from lagpair.study.reproduce import PAPER_DATA
        >>> lp.Study.load(PAPER_DATA / "morl_tau0.3.npz").tau
        0.3
        >>> try:
        ...     lp.Study.load("no_such_study.npz")
        ... except ValueError as error:
        ...     print(error)
        study file 'no_such_study.npz': does not exist (or is not a file)
        """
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
        return _expected_arrays(config.seeds, len(config.betas), config.episodes // curve_bin,
                                config.params().n_states)

    arrays = read_npz(path, schema, what="study file")
    return arrays.pop("meta"), arrays


def _expected_arrays(K, B, bins, S=16):
    """{name: (shape, dtype kind)} of the arrays of a study of K runs, B betas, ``bins`` curve bins and S states,
    from the one schema (:data:`STUDY_SCHEMA`, :data:`VALIDATED_SCHEMA`)."""
    sizes = {"K": K, "B": B, "bins": bins, "H": len(HEURISTICS), "S": S}

    def shape(spec):
        return tuple(sizes[d] if isinstance(d, str) else d for d in spec)

    out = {name: (shape(spec), kind) for name, (spec, kind) in STUDY_SCHEMA.items()}
    for flows in FLOWS:
        out.update({f"{flows}_{name}": (shape(spec), kind) for name, (spec, kind) in VALIDATED_SCHEMA.items()})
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
    expected = _expected_arrays(config.seeds, len(config.betas), config.episodes // curve_bin,
                                config.params().n_states)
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
