"""Every array of every study file is checked when it is read: the committed results load, and a copy of one with
any array edited by hand -- another dtype or shape, a NaN, an infinity, a value out of its range, a stored value
that no longer follows from the others (<R_tot> from the means, a stderr from its sums of squares and count, the
paired differences from the co-moments), taus duplicated or out of order -- is refused with one line
``<what> '<path>': <member>: <what is wrong>``, never another exception and never a silent load.

Fuzz strategies: ``STUDY_EDITS`` and ``HEURISTIC_EDITS`` (a member of a committed file, an entry of it and an edit
that no study or validation can give), ``FREE_EDITS`` (an edit of a value no other value determines, which must load
exactly as written).
"""
import io
import json
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lagpair._runtime import fileio
from lagpair.study.config import EXTENSIONS
from lagpair.study.reproduce import PAPER_DATA, HeuristicMoments, extension_path, load_extension
from lagpair.study.result import FLOWS, STUDY_SCHEMA, VALIDATED_SCHEMA, Study

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
STUDY = PAPER_DATA / "morl_tau0.3.npz"  # the paper's tau, 100 runs x 12 betas
SMALL = PAPER_DATA / "observations" / "morl_tau0.3_paper.npz"  # 10 runs x 2 betas: quick to rewrite
#: The study files the fuzz edits: the paper's 16 states, 240 states of "prev_action", coarse coding, 20 runs at dt.
FUZZED = [SMALL, PAPER_DATA / "observations" / "morl_tau2_prev_action.npz",
          PAPER_DATA / "coarse" / "morl_tau1_vorticity.npz", PAPER_DATA / "lower_edge" / "morl_tau0.01_runs20.npz"]
HEURISTICS = PAPER_DATA / "heuristics.npz"
STUDY_FILES = sorted(PAPER_DATA.glob("**/morl_*.npz"))

pytestmark = pytest.mark.skipif(not STUDY.is_file(), reason="no committed results (an installed package)")


def _arrays(path) -> dict:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _write(path: Path, arrays: dict) -> Path:
    fileio.atomic_write(path, lambda f: fileio.write_npz(f, arrays, compress=False))
    return path


def _refused(load, path, member: str, message: str = "") -> str:
    """The one line ``load(path)`` refuses with, which must name the file and ``member``."""
    with pytest.raises(ValueError) as info:
        load(path)
    text = str(info.value)
    assert "\n" not in text, text
    head = text.split(": ")[0]
    assert head.endswith(f"{str(path)!r}") and text.startswith(head + f": {member}: "), text
    assert message in text, text
    return text


# -- the committed files ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", STUDY_FILES, ids=lambda p: str(p.relative_to(PAPER_DATA)))
def test_every_committed_study_file_loads_exactly_its_arrays(path):
    study = Study.load(path)
    raw = _arrays(path)
    for name in STUDY_SCHEMA:
        assert np.array_equal(getattr(study, name), raw[name]) and getattr(study, name).dtype == raw[name].dtype
    for flows in FLOWS:
        for name in VALIDATED_SCHEMA:
            assert np.array_equal(getattr(study.flows(flows), name), raw[f"{flows}_{name}"])


def test_the_committed_heuristics_and_extension_sets_load():
    h = HeuristicMoments.load(HEURISTICS)
    assert np.array_equal(h.taus, _arrays(HEURISTICS)["taus"]) and h.n == h.config.validate
    found = set()
    for name in EXTENSIONS:
        for variant, studies in load_extension(PAPER_DATA, name).items():
            for tau, study in studies.items():
                assert study.tau == tau
                found.add(extension_path(PAPER_DATA, name, variant, tau))
    assert found == {p for p in STUDY_FILES if p.parent != PAPER_DATA}  # every file of every set is read


# -- the defects, one by one, on copies of the committed files -------------------------------------------------
def _edited(tmp_path, source, change) -> Path:
    arrays = _arrays(source)
    change(arrays)
    return _write(tmp_path / source.name, arrays)


def _set(member, index, value):
    def change(arrays):
        arrays[member][index] = value
    return change


def test_a_negative_variance_of_the_best_policy_is_refused(tmp_path):
    """A negative diagonal of a second-moment matrix: loaded, the paired stderrs would read 0.0."""
    b = 3
    M2 = _arrays(STUDY)["test_best_M2"]
    path = _edited(tmp_path, STUDY, _set("test_best_M2", (b, 1, 1), -M2[b, 1, 1]))
    _refused(Study.load, path, "test_best_M2", "negative sum of squares (its diagonal) at [3, 1]")
    mean, se = Study.load(STUDY).test.best_minus_heuristics(b, 0.3)  # the original: every stderr positive
    assert np.isfinite(mean).all() and (se > 0).all()


def _beyond_cauchy_schwarz(arrays, member, i):
    M2 = arrays[member]
    M2[i + (0, 1)] = M2[i + (1, 0)] = 2 * np.sqrt(M2[i + (0, 0)] * M2[i + (1, 1)]) + 1.0


def _cross_beyond_cauchy_schwarz(arrays, member, i):
    flows = member.split("_")[0]
    bound = np.sqrt(arrays[f"{flows}_best_M2"][i[0], 0, 0] * arrays[f"{flows}_heuristic_M2"][i[1], 0, 0])
    arrays[member][i + (0, 0)] = 1.5 * bound + 1.0


def _asymmetric(arrays, member, i):
    M2 = arrays[member]
    M2[i] += 1e-6 * np.sqrt(M2[i[:-2] + (0, 0)] * M2[i[:-2] + (1, 1)])


def _scaled(factor):
    def change(arrays, member, i):
        arrays[member][i] *= factor
    return change


@pytest.mark.parametrize("member, index, change, named, message", [
    ("selection_best_M2", (2,), _beyond_cauchy_schwarz, "selection_best_M2",
     "not positive semi-definite (a covariance beyond Cauchy-Schwarz) at [2, 0, 1]"),
    ("test_heuristic_M2", (40,), _beyond_cauchy_schwarz, "test_heuristic_M2", "not positive semi-definite"),
    ("test_heuristic_M2", (40, 1, 0), _asymmetric, "test_heuristic_M2", "is not symmetric at [40, 0, 1]"),
    ("test_best_cross", (1, 7), _cross_beyond_cauchy_schwarz, "test_best_cross",
     "is not a co-moment of its two streams (a covariance beyond Cauchy-Schwarz) at [1, 7, 0, 0]"),
    ("test_best_cross", (1, 7, 0, 0), _scaled(1 + 1e-3), "test_minus_heuristics_stderr",
     "squared stderr of the paired <R_tot> difference"),
])
def test_co_moments_no_flows_give_are_refused(tmp_path, member, index, change, named, message):
    _refused(Study.load, _edited(tmp_path, STUDY, lambda arrays: change(arrays, member, index)), named, message)


@pytest.mark.parametrize("member, dtype", [("test_mean", np.float16), ("curves", np.float16),
                                           ("best_Q", np.float32), ("policies", np.int32),
                                           ("best_run", np.uint8), ("run_digest", np.int64)])
def test_another_dtype_is_refused(tmp_path, member, dtype):
    def change(arrays):
        arrays[member] = arrays[member].astype(dtype)
    _refused(Study.load, _edited(tmp_path, STUDY, change), member, "must have dtype ")


TAU_EDITS = {
    "duplicated": (lambda t: np.r_[t[:4], t[3], t[5:]], "must be strictly increasing"),
    "reordered": (lambda t: np.r_[t[:3], t[4], t[3], t[5:]], "must be strictly increasing"),
    "not a multiple of dt": (lambda t: np.r_[t[:3], t[3] + 0.004, t[4:]], "not a decision time"),
    "beyond T_max": (lambda t: np.r_[t[:-1], 6.0], "at most T_max = 5.5"),
    "zero": (lambda t: np.r_[0.0, t[1:]], "not a decision time"),
}


@pytest.mark.parametrize("how", list(TAU_EDITS))
def test_taus_duplicated_reordered_or_off_the_grid_are_refused(tmp_path, how):
    edit, message = TAU_EDITS[how]

    def change(arrays):
        arrays["taus"] = edit(arrays["taus"])
    _refused(HeuristicMoments.load, _edited(tmp_path, HEURISTICS, change), "taus", message)


def test_a_member_larger_than_its_format_is_refused_from_its_header(tmp_path):
    """600 taus claimed (the configuration allows T_max / dt = 550): refused before any data is read."""
    arrays = _arrays(HEURISTICS)
    path = tmp_path / "heuristics.npz"
    with zipfile.ZipFile(path, "w") as zf:
        for name, arr in arrays.items():
            header = {"descr": "<f8", "fortran_order": False, "shape": (600,) + arr.shape[1:]}
            if name == "meta":
                header = {"descr": arr.dtype.str, "fortran_order": False, "shape": ()}
            buf = io.BytesIO()
            np.lib.format.write_array_header_1_0(buf, header)
            zf.writestr(f"{name}.npy", buf.getvalue() + (arr.tobytes() if name == "meta" else b""))
    _refused(HeuristicMoments.load, path, "taus", "must have shape (T,) with T in [1, 550]")


@pytest.mark.parametrize("member, index, delta, message", [
    ("test_R_tot", (5, 3), 1e-3, "<R_lambda> + beta <R_E> of the means"),
    ("selection_R_tot", (0, 0), 1e-7, "<R_lambda> + beta <R_E> of the means"),
    ("test_mean", (5, 3, 0), 1e-3, ""),  # the means no longer give the stored <R_tot>
    ("test_heuristic_stderr", (10, 0), 1e-6, "sqrt(diag(heuristic_M2) / (n (n - 1)))"),
    ("test_minus_heuristics", (4, 20), 1e-4, "paired <R_tot> difference of best_mean and heuristic_mean"),
    ("test_minus_heuristics_stderr", (4, 20), 1e-5, "squared stderr of the paired <R_tot> difference"),
    ("test_best_mean", (2, 1), -1e-4, "the mean of the best run"),
    ("test_R_tot_stderr", (0, 11), 1e-3, "beyond Cauchy-Schwarz"),
    ("training_tail", (None, 0), 1e-3, "last tenth of the bins of the best runs' curves"),
])
def test_stored_values_that_no_longer_follow_from_the_others_are_refused(tmp_path, member, index, delta, message):
    arrays = _arrays(STUDY)
    if index[0] is None:  # the best run of that beta
        index = (int(arrays["best_run"][index[1]]),) + index[1:]
    expect = {"test_mean": "test_R_tot"}.get(member, member)
    _refused(Study.load, _edited(tmp_path, STUDY, _set(member, index, arrays[member][index] + delta)), expect,
             message)


@pytest.mark.parametrize("member, index, value, message", [
    ("policies", (7, 2, 5), 15, "actions outside [0, 14]: 15 at [7, 2, 5]"),
    ("policies", (7, 2, 5), -1, "actions outside [0, 14]"),
    ("best_run", (4,), 100, "runs outside [0, 99]"),
    ("best_run", (4,), None, "run of highest <R_tot> on the selection flows"),
    ("best_Q", (6, 9, None), None, "greedy policy (argmax_a Q, first maximum) must be the policy of its run"),
    ("curves", (3, 100, 3), -0.5, "spreads of single-episode R_tot"),
    ("curves", (3, 100, 2), 0.25, "energy rewards R_E"),
    ("test_mean", (1, 1, 1), 0.1, "energy rewards <R_E>"),
    ("first_task_heuristic_mean", (3, 1), -2.9, "energy rewards <R_E> (its second component) outside [-2.8"),
    ("selection_heuristic_mean", (3, 1), 1e-9, "energy rewards <R_E>"),
    ("test_stderr", (0, 0, 0), -1e-4, "standard errors outside [0, inf]"),
    ("test_heuristic_M2", (12, 1, 1), 1e6, "Popoviciu's bound"),
])
def test_values_out_of_their_range_are_refused(tmp_path, member, index, value, message):
    arrays = _arrays(STUDY)
    if member == "best_run" and value is None:  # another run than the selection's best
        value = (arrays["best_run"][index] + 1) % 100
    if member == "best_Q":  # make the greedy action of one state another one
        b, s, _ = index
        a = int(np.argmax(arrays["best_Q"][b, s]))
        index, value = (b, s, (a + 1) % 15), arrays["best_Q"][b, s, a] + 1.0
    _refused(Study.load, _edited(tmp_path, STUDY, _set(member, index, value)), member, message)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_values_name_the_member_and_the_entry(tmp_path, value):
    path = _edited(tmp_path, STUDY, _set("selection_best_cross", (2, 5, 1, 0), value))
    _refused(Study.load, path, "selection_best_cross", "holds 1 non-finite values, at [2, 5, 1, 0]")


def test_an_extension_file_in_another_variants_place_is_refused(tmp_path):
    folder = tmp_path / "paper"
    for variant in EXTENSIONS["replications"]:
        source = extension_path(PAPER_DATA, "replications", variant, 0.3)
        target = extension_path(folder, "replications", variant, 0.3)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(extension_path(PAPER_DATA, "replications", "seed1", 0.3).read_bytes()
                           if variant == "seed2" else source.read_bytes())
    path = extension_path(folder, "replications", "seed2", 0.3)
    _refused(lambda p: load_extension(folder, "replications"), path, "meta",
             "its configuration has seed = 1, the extension replications/seed2 sets 2")


def test_a_big_endian_copy_loads_the_same_values(tmp_path):
    arrays = {k: (v if k == "meta" else v.astype(v.dtype.newbyteorder(">"))) for k, v in _arrays(SMALL).items()}
    study = Study.load(_write(tmp_path / SMALL.name, arrays))
    assert study.test.best_M2.dtype.isnative and np.array_equal(study.test.best_M2, _arrays(SMALL)["test_best_M2"])


# -- fuzz: any hostile edit of any member is refused, in one line naming the file and the member -----------------
def _study_members():
    return sorted(k for k in _arrays(SMALL) if k != "meta")


ORIGINAL = {path: _arrays(path) for path in FUZZED + [HEURISTICS] if path.is_file()}
#: Members whose every entry follows from other members (a change of any entry breaks a relation).
TIED = ("R_tot", "best_mean", "heuristic_stderr", "minus_heuristics", "minus_heuristics_stderr")
#: Members (or their last-axis components) that cannot be negative, and the R_E components, in [-2 lam_norm, 0].
NONNEGATIVE = ("stderr", "R_tot_stderr", "heuristic_stderr", "minus_heuristics_stderr")


def _hostile_values(kind: str, member: str, arr: np.ndarray, index: tuple) -> list:
    """The (index, value) edits of ``kind`` that no study gives for ``member``."""
    base = member.split("_", 1)[1] if member.split("_", 1)[0] in FLOWS else member
    v = arr[index]
    if kind == "nonfinite":
        return [(index, x) for x in (np.nan, np.inf, -np.inf)] if arr.dtype.kind == "f" else []
    if kind == "negative":
        if base in NONNEGATIVE or base == "curves" and index[-1] == 3:
            return [(index, -abs(v) - 1e-3)]
        if base in ("heuristic_M2", "best_M2", "M2"):
            return [(index[:-2] + (index[-1], index[-1]), -1e-3 - abs(arr[index[:-2] + (index[-1], index[-1])]))]
        if base in ("policies", "best_run"):
            return [(index, -1)]
        return []
    if kind == "out of range":
        if base in ("mean", "heuristic_mean", "best_mean", "first_task_mean", "first_task_heuristic_mean"):
            return [(index[:-1] + (1,), 0.05), (index[:-1] + (1,), -2.8 - 1e-6)]
        if base == "curves":
            return [(index[:-1] + (2,), 0.05)]
        if base == "policies":
            return [(index, 15), (index, 2**40)]
        if base == "best_run":
            return [(index, 10**6)]
        if base in ("heuristic_M2", "best_M2", "M2"):  # beyond Cauchy-Schwarz
            i = index[:-2]
            bound = np.sqrt(arr[i + (0, 0)] * arr[i + (1, 1)])
            return [(i + (0, 1), 2 * bound + 1.0)] if bound > 0 else [(i + (0, 0), -1.0)]
        return []
    if kind == "perturbed":  # a value that follows from others, changed by far more than round-off
        return [(index, v * (1 + 1e-6) + 1e-6)] if base in TIED else []
    raise AssertionError(kind)


def _edit_kinds():
    return st.sampled_from(["dtype", "shape", "nonfinite", "negative", "out of range", "perturbed"])


def _apply(arrays, member, kind, data) -> bool:
    """Apply one hostile edit of ``kind`` to ``arrays[member]`` (drawn from ``data``); False if there is none."""
    arr = arrays[member]
    if kind == "dtype":
        others = [t for t in (np.float16, np.float32, np.float64, np.int64, np.int32, np.uint8, np.bool_)
                  if np.dtype(t) != arr.dtype]
        with np.errstate(over="ignore", invalid="ignore"):  # the hand edit itself may overflow a float16
            arrays[member] = arr.astype(data.draw(st.sampled_from(others)))
        return True
    if kind == "shape":
        how = data.draw(st.sampled_from(["drop", "repeat", "axis"]))
        if how == "axis" or arr.ndim == 0:
            arrays[member] = arr[..., None]
        else:
            axis = data.draw(st.integers(0, arr.ndim - 1))
            arrays[member] = np.delete(arr, 0, axis) if how == "drop" else np.concatenate(
                [arr, np.take(arr, [0], axis)], axis)
        return True
    if arr.size == 0:
        return False
    index = tuple(int(data.draw(st.integers(0, n - 1))) for n in arr.shape)
    edits = _hostile_values(kind, member, arr, index)
    if not edits:
        return False
    where, value = data.draw(st.sampled_from(edits))
    edited = arr.copy()
    edited[where] = value
    arrays[member] = edited
    return True


def _loads_exactly_or_one_line(load, path, original, arrays):
    """``load(path)`` is either the file's unchanged arrays, or one ValueError naming the file and a member."""
    same = all(arrays[k].dtype == original[k].dtype and np.array_equal(arrays[k], original[k], equal_nan=True)
               for k in original if k != "meta")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a NumPy warning on the way is a failure too
            loaded = load(path)
    except ValueError as err:
        text = str(err)
        assert not same, f"an unchanged file refused: {text}"
        assert "\n" not in text and text.split(": ")[0].endswith(repr(str(path))), text
        member = text.split(": ")[1]
        assert member in original or member == "meta", text
        return
    except Exception as err:  # noqa: BLE001 - what the test is about: never another exception
        raise AssertionError(f"{type(err).__name__} instead of one ValueError: {err}") from None
    assert same, "a hostile edit loaded silently"
    return loaded


@FUZZ
@given(source=st.sampled_from(FUZZED), member=st.sampled_from(_study_members() if SMALL.is_file() else ["x"]),
       kind=_edit_kinds(), data=st.data())
def test_fuzz_hostile_edits_of_a_study_file(tmp_path, source, member, kind, data):
    arrays = dict(ORIGINAL[source])
    if not _apply(arrays, member, kind, data):
        return
    path = _write(tmp_path / source.name, arrays)
    _loads_exactly_or_one_line(Study.load, path, ORIGINAL[source], arrays)


@FUZZ
@given(member=st.sampled_from(["taus"] + [f"{f}_{k}" for f in FLOWS for k in ("mean", "M2")]), kind=_edit_kinds(),
       data=st.data())
def test_fuzz_hostile_edits_of_the_heuristics_file(tmp_path, member, kind, data):
    arrays = dict(ORIGINAL[HEURISTICS])
    if member == "taus" and kind in ("negative", "out of range", "perturbed"):
        taus = arrays["taus"].copy()
        i = data.draw(st.integers(0, taus.size - 2))
        edit = data.draw(st.sampled_from(["duplicate", "swap", "zero", "negative", "off the grid", "beyond T_max"]))
        if edit == "duplicate":
            taus[i + 1] = taus[i]
        elif edit == "swap":
            taus[[i, i + 1]] = taus[[i + 1, i]]
        elif edit == "beyond T_max":
            taus[-1] = 5.51
        else:
            taus[i] = {"zero": 0.0, "negative": -taus[i], "off the grid": taus[i] + 0.0037}[edit]
        arrays["taus"] = taus
    elif not _apply(arrays, member, kind, data):
        return
    path = _write(tmp_path / HEURISTICS.name, arrays)
    _loads_exactly_or_one_line(HeuristicMoments.load, path, ORIGINAL[HEURISTICS], arrays)


#: Edits of values that no other value determines, to other values a study can hold: they load as written.
FREE_EDITS = st.sampled_from([
    ("run_digest", lambda a, i: (i % a.shape[0], i % 32), lambda v: np.uint8((int(v) + 1) % 256)),
    ("first_task_mean", lambda a, i: (i % a.shape[0], i % a.shape[1], 0), lambda v: v - 0.125),
    ("first_task_heuristic_mean", lambda a, i: (i % 81, 1), lambda v: v / 2),
    ("policies", lambda a, i: (i % a.shape[0], i % a.shape[1], i % a.shape[2]), lambda v: (v + 1) % 15),
    ("training_tail", lambda a, i: (i % a.shape[0], i % a.shape[1]), lambda v: v * 1.5),
])


@FUZZ
@given(source=st.sampled_from(FUZZED), edit=FREE_EDITS, i=st.integers(0, 10**6))
def test_fuzz_free_values_load_exactly_as_written(tmp_path, source, edit, i):
    member, where, change = edit
    arrays = {k: v.copy() for k, v in ORIGINAL[source].items()}
    best = set(zip(arrays["best_run"].tolist(), range(arrays["best_run"].size)))
    index = where(arrays[member], i)
    if member in ("policies", "training_tail") and index[:2] in best:  # a best run's: tied to best_Q, curves
        return
    arrays[member][index] = change(arrays[member][index])
    study = Study.load(_write(tmp_path / source.name, arrays))
    loaded = getattr(study, member)
    assert loaded.dtype == arrays[member].dtype and np.array_equal(loaded, arrays[member])


def test_the_meta_is_named_when_it_is_wrong(tmp_path):
    arrays = _arrays(SMALL)
    meta = json.loads(str(arrays["meta"]))
    meta["n_test"] = 7
    arrays["meta"] = np.array(json.dumps(meta))
    _refused(Study.load, _write(tmp_path / SMALL.name, arrays), "meta", "its n_test must equal validate")
