"""A MORL study's result, held as moments: :class:`Study` and its two validations, :class:`Validated`.

A study at one tau (paper Sec. 3) is what the protocol of :mod:`lagpair.study.protocol` produced: the greedy
policies of every run and beta, the best run of each beta (chosen on the selection flows), and, on the
selection and on the independent test flows, the moments of every learned policy and of the 81 heuristics
-- means, centred co-moments, and the co-moments of the best policies with each heuristic -- so that every
figure and claim (<R_tot> at any beta, any paired difference, the selection bias, heights above the
tau -> 0 line, hypervolume inputs) is a method on it, with no new simulation.  Its file format (an .npz of
compact arrays and a JSON record, read through :func:`lagpair._runtime.fileio.read_npz`, which checks every member
from its header before anything is decompressed) is declared once, in :data:`STUDY_SCHEMA` and
:data:`VALIDATED_SCHEMA`; what its values must satisfy -- ranges, and every stored value that derives from
others equal to what they give -- once, in :func:`_check_values`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import json

import numpy as np

from lagpair import __version__
from lagpair.study.config import SCALES, StudyConfig
from lagpair._runtime.fileio import (ROUNDOFF, BadFile, FileError, atomic_write, check_comoments, check_derived, check_finite,
                                    check_joint_comoments, check_output_path, check_range, read_npz, write_npz)
from lagpair.control.learning import greedy_policy, run_seed
from lagpair.model.actions import N_ACTIONS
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


_INT, _BYTE, _FLOAT, _FLOAT32 = np.dtype("<i8"), np.dtype("u1"), np.dtype("<f8"), np.dtype("<f4")
#: The arrays of a study file, each (shape in K runs, B betas, S states of the observation model (16 for
#: "paper", ``config.observation``; a format-3 file without the field is "paper"), H = 81 heuristics and
#: ``bins`` curve bins, exact dtype): the fields of :class:`Study` that are arrays, in this order.
STUDY_SCHEMA = {
    "policies": (("K", "B", "S"), _INT), "run_digest": (("K", 32), _BYTE), "best_run": (("B",), _INT),
    "best_Q": (("B", "S", N_ACTIONS), _FLOAT), "curves": (("B", "bins", 4), _FLOAT32),
    "training_tail": (("K", "B"), _FLOAT), "first_task_mean": (("K", "B", 2), _FLOAT),
    "first_task_heuristic_mean": (("H", 2), _FLOAT),
}
#: The arrays of each validation (:class:`Validated`), stored as ``<flows>_<name>``.
VALIDATED_SCHEMA = {
    "mean": (("K", "B", 2), _FLOAT), "stderr": (("K", "B", 2), _FLOAT), "R_tot": (("K", "B"), _FLOAT),
    "R_tot_stderr": (("K", "B"), _FLOAT), "heuristic_mean": (("H", 2), _FLOAT),
    "heuristic_stderr": (("H", 2), _FLOAT), "heuristic_M2": (("H", 2, 2), _FLOAT),
    "minus_heuristics": (("B", "H"), _FLOAT), "minus_heuristics_stderr": (("B", "H"), _FLOAT),
    "best_mean": (("B", 2), _FLOAT), "best_M2": (("B", 2, 2), _FLOAT), "best_cross": (("B", "H", 2, 2), _FLOAT),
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
        """Read a study written by :meth:`save`, checked: one ValueError ``study file '<path>': <member>: <what is
        wrong>`` (not a study file, truncated, corrupt, hand-edited), never unpickling; every array's name,
        exact dtype and shape is checked from its header before any is decompressed
        (:func:`lagpair._runtime.fileio.read_npz`), then its values (:func:`_check_values`): finite, in range,
        and every value that derives from others equal to what they give.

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
        except BadFile as err:
            raise FileError("study file", path, str(err)) from None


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
    """{name: (shape, dtype)} of the arrays of a study of K runs, B betas, ``bins`` curve bins and S states,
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
        raise _BadFile(f"wrong arrays (missing {missing}, unexpected {unexpected})", (missing + unexpected)[0])
    for name, (shape, dtype) in expected.items():
        arr = arrays[name]
        if arr.shape != shape or arr.dtype != dtype:
            raise _BadFile(f"must have shape {shape} and dtype {dtype}, got shape {arr.shape}, dtype {arr.dtype}",
                           name)
    _check_values(arrays, config, n)
    validated = {flows: Validated(flows=flows, n=n[flows], **{k: arrays.pop(f"{flows}_{k}") for k in Validated.ARRAYS})
                 for flows in FLOWS}
    return Study(config=config, curve_bin=curve_bin, **validated, **arrays, **extra)


def _check_values(arrays, config, n) -> None:
    """Refuse (_BadFile naming the member) values no study gives: a NaN or an infinity; actions outside
    0..N_ACTIONS-1; R_tot not <R_lambda> + beta <R_E> (Eq. totreward) of the means; best runs outside 0..K-1 or
    not the run of highest <R_tot> on the selection flows; a best Q table whose greedy policy (first maximum) is
    not its run's; energy rewards R_E outside [-2 lam_norm, 0] (Eq. (rE): two agents swimming at most T_max);
    learning curves whose <R_tot> is not <R_lambda> + beta <R_E> (to float32 rounding) or with a negative spread;
    a training tail of a best run not the mean of its curve's last tenth; and for each validation the checks of
    :func:`_check_validated`."""
    K, B = config.seeds, len(config.betas)
    betas = np.asarray(config.betas, dtype=float)
    lam_norm = config.lam_norm
    for name, arr in arrays.items():
        check_finite(name, arr)
    check_range("policies", arrays["policies"], 0, N_ACTIONS - 1, "actions")
    best_run = arrays["best_run"]
    check_range("best_run", best_run, 0, K - 1, "runs")
    for name in ("first_task_mean", "first_task_heuristic_mean", *(f"{flows}_{member}" for flows in FLOWS
                                                                   for member in ("mean", "heuristic_mean", "best_mean"))):
        _check_energy(name, arrays[name][..., 1], lam_norm)
    for flows in FLOWS:
        mean = arrays[f"{flows}_mean"]
        check_derived(f"{flows}_R_tot", arrays[f"{flows}_R_tot"], mean[..., 0] + betas * mean[..., 1],
                      "<R_lambda> + beta <R_E> of the means (Eq. totreward)",
                      scale=np.abs(mean[..., 0]) + betas * np.abs(mean[..., 1]))
    selection_best = np.argmax(arrays["selection_R_tot"], axis=0)
    if (selection_best != best_run).any():
        b = int(np.argmax(selection_best != best_run))
        raise _BadFile(f"must hold the run of highest <R_tot> on the selection flows of each beta: at beta index {b} "
                       f"it holds run {best_run[b]}, selection_R_tot's highest is run {selection_best[b]}", "best_run")
    greedy = greedy_policy(arrays["best_Q"])
    differs = greedy != arrays["policies"][best_run, np.arange(B)]
    if differs.any():
        b, state = np.argwhere(differs)[0]
        raise _BadFile(f"its greedy policy (argmax_a Q, first maximum) must be the policy of its run: at beta index "
                       f"{b}, state {state} it chooses action {greedy[b, state]}, policies[{best_run[b]}, {b}] "
                       f"action {arrays['policies'][best_run[b], b, state]}", "best_Q")
    curves = arrays["curves"].astype(float)
    eps32 = 4 * float(np.finfo(np.float32).eps)
    check_range("curves", curves[..., 3], 0.0, None, "spreads of single-episode R_tot (its last column)")
    check_range("curves", curves[..., 2], -2 * lam_norm * (1 + eps32), 0.0, "energy rewards R_E (its third column)")
    relation = curves[..., 1] + betas[:, None] * curves[..., 2]
    bad = ~(np.abs(curves[..., 0] - relation) <= eps32 * (np.abs(curves[..., 0]) + np.abs(relation)))
    if bad.any():
        b, i = np.argwhere(bad)[0]
        raise _BadFile(f"its mean R_tot must be R_lambda + beta R_E (Eq. totreward; to float32 rounding): at beta "
                       f"index {b}, bin {i} it is {float(curves[b, i, 0])!r}, R_lambda + beta R_E {float(relation[b, i])!r}",
                       "curves")
    tail = curves[:, -max(1, curves.shape[1] // 10):, 0].mean(axis=1)
    check_derived("training_tail", arrays["training_tail"][best_run, np.arange(B)], tail,
                  "the mean R_tot over the last tenth of the bins of the best runs' curves")
    for flows in FLOWS:
        _check_validated(flows, {k: arrays[f"{flows}_{k}"] for k in VALIDATED_SCHEMA}, betas, n[flows], best_run,
                         lam_norm)


def _check_energy(name, R_E, lam_norm) -> None:
    """Refuse energy rewards (means) outside [-2 lam_norm, 0]: Eq. (rE) summed over an episode is -lam_norm times
    the swimmer time over T_max, and two agents swim at most T_max each."""
    check_range(name, R_E, -2 * lam_norm * (1 + ROUNDOFF), 0.0, "energy rewards <R_E> (its second component)")


def _check_validated(flows, v, betas, n, best_run, lam_norm) -> None:
    """Refuse (_BadFile naming ``<flows>_<member>``) the arrays ``v`` of one validation over ``n`` flows if no
    flows give them:

    * negative standard errors;
    * sums of products (heuristic_M2, best_M2) that are not a covariance times n - 1 (a negative diagonal,
      asymmetric, beyond Cauchy-Schwarz), or whose R_E variance exceeds n lam_norm^2 (Popoviciu's bound for a
      variable in an interval of width 2 lam_norm);
    * a stderr that is not sqrt(M2_aa / (n (n - 1))) of its sums of squares and count (the heuristics', the best
      runs'); best_mean not the mean of the best run;
    * R_tot_stderr outside the Cauchy-Schwarz bounds |se_lambda - beta se_E| .. se_lambda + beta se_E of the two components' stderrs, or, for a best run,
      not the stderr its best_M2 gives;
    * best_cross not a co-moment of the best policy and each heuristic (their joint matrix positive
      semi-definite); minus_heuristics and its stderr not the paired <R_tot> difference its means and co-moments
      give (:meth:`lagpair.control.stats.CrossMoments.difference`).

    Every comparison is to round-off (:data:`lagpair._runtime.fileio.ROUNDOFF`)."""
    def name(member):
        return f"{flows}_{member}"

    B = betas.size
    cols = np.arange(B)
    w = np.stack([np.ones(B), betas], axis=-1)  # (B, 2): R_tot = w . (R_lambda, R_E), Eq. (totreward)
    for member in ("stderr", "R_tot_stderr", "heuristic_stderr", "minus_heuristics_stderr"):
        check_range(name(member), v[member], 0.0, None, "standard errors")
    for member in ("heuristic_M2", "best_M2"):
        check_comoments(name(member), v[member])
        check_range(name(member), v[member][..., 1, 1], None, n * lam_norm ** 2 * (1 + ROUNDOFF),
                    "sums of squares of R_E (beyond n lam_norm^2: Popoviciu's bound for R_E in [-2 lam_norm, 0])")

    def stderr_of(M2):
        return np.sqrt(np.einsum("...aa->...a", M2) / ((n - 1) * n))

    check_derived(name("heuristic_stderr"), v["heuristic_stderr"], stderr_of(v["heuristic_M2"]),
                  "sqrt(diag(heuristic_M2) / (n (n - 1))), the stderr of its sums of squares and count")
    check_derived(name("best_mean"), v["best_mean"], v["mean"][best_run, cols], "the mean of the best run")
    check_derived(name("best_M2"), stderr_of(v["best_M2"]), v["stderr"][best_run, cols],
                  "the best run's stderr as sqrt(diag / (n (n - 1))), the stderr of these sums of squares")
    se = v["stderr"]
    low, high = np.abs(se[..., 0] - betas * se[..., 1]), se[..., 0] + betas * se[..., 1]
    check_range(name("R_tot_stderr"), v["R_tot_stderr"], low - ROUNDOFF * high, high * (1 + ROUNDOFF),
                "standard errors beyond Cauchy-Schwarz for the stderrs of their two components")
    best_var = np.einsum("bxy,bx,by->b", v["best_M2"], w, w)
    check_derived(name("R_tot_stderr"), v["R_tot_stderr"][best_run, cols] ** 2, best_var / ((n - 1) * n),
                  "the squared stderr of <R_tot> that best_M2 gives for the best runs",
                  scale=np.einsum("bxx,bx->b", v["best_M2"], w * w) / ((n - 1) * n))
    check_joint_comoments(name("best_cross"), v["best_M2"], v["heuristic_M2"], v["best_cross"])
    x = CoMoments(n, v["best_mean"], v["best_M2"])
    y = CoMoments(n, v["heuristic_mean"], v["heuristic_M2"])
    diff, diff_se = CrossMoments(x, y, v["best_cross"]).difference(w)
    check_derived(name("minus_heuristics"), v["minus_heuristics"], diff,
                  "the paired <R_tot> difference of best_mean and heuristic_mean",
                  scale=np.einsum("pa,pa->p", np.abs(x.mean), w)[:, None] + np.einsum("qa,pa->pq", np.abs(y.mean), w))
    scale = (np.einsum("pxx,px->p", x.M2, w * w)[:, None] + np.einsum("qxx,px->pq", y.M2, w * w)) / ((n - 1) * n)
    check_derived(name("minus_heuristics_stderr"), v["minus_heuristics_stderr"] ** 2, diff_se ** 2,
                  "the squared stderr of the paired <R_tot> difference that best_M2, heuristic_M2 and best_cross "
                  "give", scale=scale)
