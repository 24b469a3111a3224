"""A study's task files are checked when read: every array's name, dtype, shape and values, the file named in
every message; a damaged file gives the same numbers or one line, never a traceback or a study file that
``Study.load`` refuses."""
import contextlib
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from lagpair._runtime.fileio import write_npz
from lagpair.study.config import StudyConfig
from lagpair.study.protocol import LearningTaskResult, ValidationTaskResult, learning_task, run_studies, run_study
from lagpair.study.result import Study

CONFIG = StudyConfig(betas=(0.0, 0.5), tau=0.3, episodes=60, seeds=2, validate=256, seed=3, jobs=1,
                     observation="fine")


def _arrays(study: Study) -> dict:
    out = {name: getattr(study, name) for name in Study.ARRAYS}
    for v in (study.selection, study.test):
        out.update({f"{v.flows}_{name}": getattr(v, name) for name in v.ARRAYS})
    return out


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A complete cache of CONFIG and the study it gives."""
    folder = tmp_path_factory.mktemp("cache") / "c"
    return folder, _arrays(run_study(CONFIG, cache=folder))


def _read(path: Path):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return json.loads(str(arrays.pop("meta"))), arrays


def _write(path: Path, meta: dict, arrays: dict) -> None:
    with open(path, "wb") as f:
        write_npz(f, {"meta": np.array(json.dumps(meta)), **arrays})


def _copy(cache, tmp_path) -> Path:
    folder = tmp_path / "c"
    shutil.copytree(cache[0], folder)
    return folder


def _task(folder: Path, prefix: str) -> Path:
    return sorted((folder / "tasks").glob(f"{prefix}*.npz"))[0]


def _refused(folder: Path, path: Path) -> str:
    """The one-line error of the study on ``folder``, which must name the file ``path``."""
    with pytest.raises(ValueError) as err:
        run_study(CONFIG, cache=folder)
    message = str(err.value)
    assert "\n" not in message and message.startswith("cache: ") and path.name in message, message
    return message


# -- the cases one by one -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("forge", [
    lambda meta: {k: v for k, v in meta.items() if k != "key"},
    lambda meta: {k: v for k, v in meta.items() if k != "code"},
    lambda meta: {**meta, "key": 7},
    lambda meta: {**meta, "code": "0" * 64},
])
def test_a_forged_record_is_refused_by_name(cache, tmp_path, forge):
    folder = _copy(cache, tmp_path)
    path = _task(folder, "learn-")
    meta, arrays = _read(path)
    _write(path, forge(meta), arrays)
    _refused(folder, path)


@pytest.mark.parametrize("prefix, name, change, words", [
    ("learn-", "policies", lambda a: a.astype(np.float64), "dtype kind"),
    ("learn-", "policies", lambda a: a.astype(np.int32), "dtype int64"),
    ("learn-", "policies", lambda a: a[..., :-1], "shape"),
    ("learn-", "policies", lambda a: np.where(np.arange(a.size).reshape(a.shape) == 5, 15, a), "outside 0..14"),
    ("learn-", "policies", lambda a: np.where(np.arange(a.size).reshape(a.shape) == 0, -1, a), "outside 0..14"),
    ("learn-", "Q", lambda a: np.where(np.arange(a.size).reshape(a.shape) == 3, np.nan, a), "non-finite"),
    ("learn-", "visits", lambda a: -a - 1, "negative"),
    ("learn-", "curves", lambda a: a[:, :, :-1], "shape"),
    ("selection-", "mean", lambda a: np.full_like(a, np.inf), "non-finite"),
    ("selection-", "h_M2", lambda a: -a, "negative sum of squares"),
    ("test-", "sizes", lambda a: a + 1, "(sizes ["),
    ("test-", "n", lambda a: a + 1, "number of flows"),
    ("test-", "C", lambda a: a[:-1], "shape"),
])
def test_a_wrong_array_is_refused_naming_the_file_and_the_array(cache, tmp_path, prefix, name, change, words):
    folder = _copy(cache, tmp_path)
    path = _task(folder, prefix)
    meta, arrays = _read(path)
    _write(path, meta, {**arrays, name: change(arrays[name])})
    message = _refused(folder, path)
    assert words in message and (f"'{name}'" in message or f"{name}:" in message or name == "sizes"), message


def test_an_edited_value_in_range_is_refused_by_the_digest_of_the_arrays(cache, tmp_path):
    folder = _copy(cache, tmp_path)
    path = _task(folder, "learn-")
    meta, arrays = _read(path)
    policies = arrays["policies"].copy()
    policies.flat[0] = (policies.flat[0] + 1) % 15  # another action: of the right type, in range
    _write(path, meta, {**arrays, "policies": policies})
    assert "its arrays are not those it was written with" in _refused(folder, path)


def test_a_large_extra_member_is_refused_from_its_header_before_it_is_read(cache, tmp_path, monkeypatch):
    from lagpair._runtime import fileio

    folder = _copy(cache, tmp_path)
    path = _task(folder, "learn-")
    meta, arrays = _read(path)
    _write(path, meta, {**arrays, "junk": np.zeros(50_000_000, dtype=np.uint8)})  # 50 MB, deflated to a few
    data = fileio._data
    monkeypatch.setattr(fileio, "_data", lambda zf, info, name, header: pytest.fail(f"{name} decompressed")
                        if name == "junk" else data(zf, info, name, header))
    assert "unexpected ['junk']" in _refused(folder, path)


def test_a_validation_file_larger_than_its_study_can_make_is_refused_before_it_is_read(cache, tmp_path):
    folder = _copy(cache, tmp_path)
    path = _task(folder, "test-")
    meta, arrays = _read(path)
    P = 10 * CONFIG.seeds * len(CONFIG.betas)  # more policies than the study's runs and betas
    big = {"sizes": np.array([P]), "mean": np.zeros((P, 2)), "M2": np.zeros((P, 2, 2)),
           "C": np.zeros((P, 81, 2, 2))}
    _write(path, meta, {**arrays, **big})
    assert "more than the" in _refused(folder, path)


def test_the_command_line_names_a_damaged_task_file_and_writes_nothing(cache, tmp_path):
    from lagpair.__main__ import main

    folder = _copy(cache, tmp_path)
    path = _task(folder, "learn-")
    meta, arrays = _read(path)
    _write(path, meta, {**arrays, "policies": arrays["policies"].astype(np.float64)})  # once accepted
    out = tmp_path / "s.npz"
    argv = ["study", "--out", str(out), "--cache", str(folder), "--tau", "0.3", "--episodes", "60", "--seeds", "2",
            "--validate", "256", "--seed", "3", "--jobs", "1", "--observation", "fine", "--betas", "0", "0.5",
            "--no-timings"]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(argv) == 2
    lines = err.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lagpair: error: --cache: ") and path.name in lines[0]
    assert not out.exists()
    path.unlink()  # as the message says: that task is computed again, the study is the same
    assert main(argv) == 0
    back = _arrays(Study.load(out))
    assert all(back[k].tobytes() == v.tobytes() for k, v in cache[1].items())


# -- any damage: the same numbers or one line ----------------------------------------------------------------------
def _mutations():
    value = st.sampled_from([-1, 0, 14, 15, 2**40, -0.0, 0.5, np.nan, np.inf, -np.inf, 1e300])
    return st.one_of(
        st.tuples(st.just("dtype"), st.sampled_from(["int64", "int32", "uint8", "float64", "float32", "bool",
                                                     "complex128", "U3"])),
        st.tuples(st.just("value"), st.integers(0, 10**6), value),
        st.tuples(st.just("reshape"), st.sampled_from(["drop", "flat", "axis", "transpose", "scalar"])),
        st.tuples(st.just("extra"), st.sampled_from(["junk", "meta2", "policies_"])),
        st.just(("remove",)),
    )


def _mutate(arr: np.ndarray, how):
    kind = how[0]
    if kind == "dtype":
        return arr.astype(how[1])
    if kind == "value":
        out = arr.astype(np.result_type(arr, np.asarray(how[2]))) if arr.size else arr
        if out.size:
            out.flat[how[1] % out.size] = how[2]
        return out
    shape = {"drop": lambda a: a[..., :-1] if a.ndim else a.reshape(1), "flat": np.ravel,
             "axis": lambda a: a[None], "transpose": np.transpose, "scalar": lambda a: np.asarray(a.flat[0])}
    return shape[how[1]](arr) if arr.size else arr[None]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["learn-", "selection-", "test-"]), member=st.integers(0, 10), how=_mutations())
def test_a_mutated_task_file_gives_the_same_study_or_one_line(cache, tmp_path_factory, which, member, how):
    folder = _copy(cache, tmp_path_factory.mktemp("m"))
    path = _task(folder, which)
    meta, arrays = _read(path)
    name = sorted(arrays)[member % len(arrays)]
    if how[0] == "remove":
        arrays.pop(name)
    elif how[0] == "extra":
        arrays[how[1]] = arrays[name]
    else:
        arrays[name] = _mutate(arrays[name], how)
    _write(path, meta, arrays)
    try:
        got = _arrays(run_study(CONFIG, cache=folder))
    except ValueError as err:
        message = str(err)
        assert "\n" not in message and message.startswith("cache: ") and path.name in message, message
        event("refused")
        return
    event("read, the same numbers")
    assert all(got[k].dtype == v.dtype and got[k].tobytes() == v.tobytes() for k, v in cache[1].items()), how


# -- the results as dataclasses ---------------------------------------------------------------------------------
def test_task_results_are_their_arrays_and_back():
    params = [CONFIG.params(), CONFIG.replace(tau=0.6).params()]
    task = learning_task(CONFIG, params, 1, CONFIG.bin_width)
    back = LearningTaskResult.from_arrays(task.to_arrays())
    for a, b in zip(task.runs, back.runs):
        assert all(getattr(a, n).tobytes() == getattr(b, n).tobytes() for n in a.ARRAYS)
        assert a.digest().tobytes() == b.digest().tobytes()
    from lagpair.study.validation import validation_task_taus

    policies = [task.runs[0].policies, np.zeros((0, params[1].n_states), dtype=np.int64)]
    moments = ValidationTaskResult(tuple(validation_task_taus(policies, params, CONFIG.seed, "test", 0, 128)))
    arrays = moments.to_arrays()
    assert not any(k.startswith("t0_") for k in arrays) and arrays["sizes"].tolist() == [len(policies[0]), 0]
    again = ValidationTaskResult.from_arrays(arrays, 128)
    for a, b in zip(moments.moments, again.moments):
        for x, y in ((a.x.mean, b.x.mean), (a.x.M2, b.x.M2), (a.y.mean, b.y.mean), (a.y.M2, b.y.M2), (a.C, b.C)):
            assert x.tobytes() == y.tobytes()


def test_several_taus_and_heuristic_taus_read_back_from_a_cache(tmp_path):
    configs = [CONFIG.replace(tau=0.3, observation="paper"), CONFIG.replace(tau=0.6, observation="paper")]
    first = run_studies(configs, cache=tmp_path / "c", heuristic_taus=(0.9,))
    again = run_studies(configs, cache=tmp_path / "c", heuristic_taus=(0.9,))
    for tau in (0.3, 0.6):
        a, b = _arrays(first[tau]), _arrays(again[tau])
        assert all(a[k].tobytes() == b[k].tobytes() for k in a)
    assert again["heuristics"][0.9]["test"].mean.tobytes() == first["heuristics"][0.9]["test"].mean.tobytes()
