"""The one reader of every file (lagpair._runtime.fileio): .npz members checked from their headers before any data
is decompressed, JSON bounded in size and depth, values checked; every failure one ValueError naming the file.

Fuzz strategies: ``NPY_HEADERS`` (dtype, shape, order of a hand-made .npy header over a payload that may or may
not match it), ``JSON_VALUES`` (any JSON value), ``NESTING`` (depths beyond the bound), ``CUTS`` and ``FLIPS``
(a good file truncated or with a byte changed).
"""
import io
import json
import shutil
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lagpair._runtime import fileio
from lagpair.study.config import StudyConfig
from lagpair.study.reproduce import HeuristicMoments
from lagpair.study.validation import HEURISTICS

REPO = Path(__file__).resolve().parents[2]
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _npz(path, arrays, compress=True):
    with open(path, "wb") as f:
        fileio.write_npz(f, arrays, compress=compress)
    return path


def _member(zf, name, header: dict, payload: bytes):
    """Write a member ``name``.npy of the given .npy header dict and raw payload (which need not match it)."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    zf.writestr(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), buf.getvalue() + payload,
                compress_type=zipfile.ZIP_DEFLATED)


# -- .npz: the schema, from the headers ----------------------------------------------------------------------
def test_good_archive_reads_back_exactly(tmp_path):
    arrays = {"a": np.arange(12.0).reshape(3, 4), "b": np.asfortranarray(np.arange(6).reshape(2, 3)),
              "c": np.zeros((0, 5)), "d": np.array(7, dtype=np.uint8), "e": np.arange(3, dtype=">f4")}
    path = _npz(tmp_path / "x.npz", arrays)
    back = fileio.read_npz(path, {"a": ((3, None), "f"), "b": (None, "i"), "c": ((0, 5), "f"), "d": ((), "u"),
                                  "e": ((3,), "f")})
    assert sorted(back) == sorted(arrays)
    for k, v in arrays.items():
        assert back[k].dtype == v.dtype and back[k].shape == v.shape and np.array_equal(back[k], v), k
        assert back[k].flags.writeable
    meta = {"format": 1, "x": [1, 2.5]}
    path = _npz(tmp_path / "m.npz", {"meta": np.array(json.dumps(meta)), "a": np.ones(2)}, compress=False)
    assert fileio.read_npz(path, lambda m: {"a": ((len(m["x"]),), "f")})["meta"] == meta


@pytest.mark.parametrize("schema, message", [
    ({"a": ((3, 4), "f")}, r"b: wrong arrays \(missing \[\], unexpected \['b'\]\)"),
    ({"a": ((3, 4), "f"), "b": ((2,), "i"), "z": ((1,), "f")}, r"z: wrong arrays \(missing \['z'\]"),
    ({"a": ((4, 3), "f"), "b": ((2,), "i")}, r"a: must have shape \(4, 3\)"),
    ({"a": ((3, None, 1), "f"), "b": ((2,), "i")}, r"a: must have shape \(3, n, 1\)"),
    ({"a": ((3, 4), "i"), "b": ((2,), "i")}, r"a: must have dtype kind 'i'"),
    ({"a": ((3, 4), np.dtype("f4")), "b": ((2,), "i")}, r"a: must have dtype float32 \(never Python objects\), got dtype "
                                                        "float64"),
    ({"a": ((fileio.Dim("n", 4), 4), "f"), "b": ((2,), "i")}, r"a: must have shape \(n, 4\) with n in \[4, "),
    ({"a": ((fileio.Dim("n"), 4), "f"), "b": ((fileio.Dim("n"),), "i")}, r"b: must have shape \(n,\) with the n = 3 "
                                                                         "of 'a'"),
])
def test_schema_refusals_name_the_file_and_the_array(tmp_path, schema, message):
    path = _npz(tmp_path / "x.npz", {"a": np.zeros((3, 4)), "b": np.arange(2)})
    with pytest.raises(ValueError, match=rf"^results file '{path}': .*{message}"):
        fileio.read_npz(path, schema, what="results file")


def test_object_arrays_are_refused_without_unpickling(tmp_path):
    path = tmp_path / "o.npz"
    np.savez(path, a=np.array([None, {"x": 1}], dtype=object))
    with pytest.raises(ValueError, match=r"a: must have dtype kind 'f' \(never Python objects\)"):
        fileio.read_npz(path, {"a": (None, "f")})
    with pytest.raises(ValueError, match="never Python objects"):
        fileio.read_npz(path, {"*": (None, "biufcUSOV")})  # not even when the schema would allow any kind


def test_decompression_bomb_is_refused_without_allocating(tmp_path, monkeypatch):
    """64 MB of zeros in a 64 kB file, under a 1 MB limit, and a small file claiming 8 TB: refused from the
    headers, and the reader's peak allocation stays far below the data (tracemalloc sees NumPy's buffers)."""
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zf:
        _member(zf, "x", {"descr": "|u1", "fortran_order": False, "shape": (64 << 20,)}, bytes(64 << 20))
        _member(zf, "y", {"descr": "<f8", "fortran_order": False, "shape": (2,)}, bytes(16))
    assert bomb.stat().st_size < 1 << 20
    liar = tmp_path / "liar.npz"
    with zipfile.ZipFile(liar, "w", zipfile.ZIP_DEFLATED) as zf:
        _member(zf, "x", {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}, bytes(1000))
    monkeypatch.setenv("LAGPAIR_MEMORY_LIMIT", "1e6")
    cases = [(bomb, {"x": (None, "u"), "y": (None, "f")}, r"hold 67108880 bytes, more than the 1000000"),
             (bomb, {"y": (None, "f")}, r"unexpected \['x'\]"),  # the case: an unexpected member
             (liar, {"x": (None, "f")}, r"its header says 8000000000000 bytes of data, the archive 1000")]
    for path, schema, message in cases:
        tracemalloc.start()
        try:
            with pytest.raises(ValueError, match=message):
                fileio.read_npz(path, schema)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert peak < 1 << 20, (path.name, peak)


def test_member_lying_about_its_size_in_the_directory(tmp_path):
    """A member whose data decompresses to more than the archive says is cut at the recorded size: the CRC
    (or the size check) refuses it, and no more than the recorded size is ever held."""
    path = _npz(tmp_path / "x.npz", {"a": np.arange(4.0)}, compress=False)
    data = bytearray(path.read_bytes())
    data[data.index(b"\x00" * 8) + 8] ^= 0xFF  # a byte of the array's data
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"^file .*x\.npz'.*(BadZipFile|CRC)"):
        fileio.read_npz(path, {"a": ((4,), "f")})


DESCRS = st.sampled_from(["<f8", ">f4", "<i8", "|u1", "|b1", "<c16", "|O", "<U4", "|V8", "<M8[s]", "|S3"])
SHAPES = st.lists(st.one_of(st.integers(0, 4), st.integers(0, 10**15)), max_size=4).map(tuple)
NPY_HEADERS = st.tuples(DESCRS, SHAPES, st.booleans(), st.integers(0, 256))


@FUZZ
@given(header=NPY_HEADERS)
def test_fuzz_hand_made_headers(tmp_path, header):
    """Any header over any payload: either exactly the array it declares (of an allowed kind), or one ValueError
    naming the file -- never a MemoryError, an unpickling or another exception."""
    descr, shape, fortran, extra = header
    dtype = np.dtype(descr)
    n = int(np.prod(shape, dtype=object)) * dtype.itemsize
    payload = bytes(min(n, 4096) + (extra if extra % 2 else 0))
    path = tmp_path / "h.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        _member(zf, "x", {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": fortran, "shape": shape},
                payload)
    try:
        out = fileio.read_npz(path, {"x": (None, "biufc")}, max_bytes=1 << 20)
    except ValueError as err:
        assert str(err).startswith(f"file {str(path)!r}: ") and "\n" not in str(err)
        return
    assert dtype.kind in "biufc" and len(payload) == n and out["x"].shape == shape and out["x"].dtype == dtype


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    meta = {"format": 1, "n": 3}
    return _npz(tmp_path_factory.mktemp("good") / "g.npz",
                {"meta": np.array(json.dumps(meta)), "a": np.linspace(0, 1, 300).reshape(100, 3),
                 "b": np.arange(50)}).read_bytes()


CUTS = st.integers(min_value=0, max_value=4000)
FLIPS = st.tuples(st.integers(min_value=0, max_value=4000), st.integers(min_value=1, max_value=255))


@FUZZ
@given(cut=CUTS, flip=FLIPS)
def test_fuzz_truncated_and_flipped_archives(tmp_path, good, cut, flip):
    """A good archive cut anywhere or with any one byte changed: the same arrays, or one ValueError naming it."""
    schema = lambda meta: {"a": ((100, 3), "f"), "b": ((50,), "i")}  # noqa: E731
    where, xor = flip
    for data in (good[: cut % len(good)], good[: where % len(good)] + bytes([good[where % len(good)] ^ xor])
                 + good[where % len(good) + 1:]):
        path = tmp_path / "c.npz"
        path.write_bytes(data)
        try:
            out = fileio.read_npz(path, schema, what="study file")
        except ValueError as err:
            assert str(err).startswith(f"study file {str(path)!r}: ") and "\n" not in str(err)
            continue
        assert np.array_equal(out["a"], np.linspace(0, 1, 300).reshape(100, 3)) and np.array_equal(out["b"],
                                                                                                   np.arange(50))


def test_not_a_regular_file_is_refused_without_blocking(tmp_path):
    import os

    fifo = tmp_path / "f.npz"
    os.mkfifo(fifo)  # no writer: a blocking open would wait forever
    for path in (fifo, tmp_path):
        with pytest.raises(ValueError, match="is not a regular file"):
            fileio.read_npz(path, {})
    loop = tmp_path / "loop.json"
    loop.symlink_to(loop)
    with pytest.raises(ValueError, match=r"^config.json .*loop.json': cannot be opened \(Too many levels"):
        fileio.read_json(loop, "config.json")


# -- JSON: bounded --------------------------------------------------------------------------------------------
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**30, 10**30) | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=5), children, max_size=4),
    max_leaves=30)
NESTING = st.integers(min_value=fileio.MAX_JSON_DEPTH + 1, max_value=100_000)  # the text within MAX_JSON_BYTES


@FUZZ
@given(value=JSON_VALUES)
def test_fuzz_json_round_trip(value):
    assert fileio.parse_json(json.dumps(value)) == value


@FUZZ
@given(depth=NESTING, kind=st.sampled_from(["[", '{"a":']))
def test_fuzz_deep_json_is_one_line_not_a_recursion_error(tmp_path, depth, kind):
    text = kind * depth + "1" + ("]" if kind == "[" else "}") * depth
    path = tmp_path / "deep.json"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"^policy file '{path}': nests JSON {depth} levels deep"):
        fileio.read_json(path, "policy file")


@pytest.mark.parametrize("text, message", [
    ("[NaN]", "holds NaN"), ("[-Infinity]", "holds -Infinity"), ("[1e999]", "beyond the floats"),
    ("[" + "9" * 5000 + "]", "4300 digits"), ("{", "is not valid JSON"), ('"[[[["' + "]" * 40, "is not valid JSON"),
])
def test_json_refusals(tmp_path, text, message):
    path = tmp_path / "x.json"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"^JSON file '{path}': .*{message}"):
        fileio.read_json(path)
    path.write_bytes(b"\xff\xfe[1]")
    with pytest.raises(ValueError, match="is not UTF-8 text"):
        fileio.read_json(path)
    path.write_bytes(b" " * (fileio.MAX_JSON_BYTES + 1))
    with pytest.raises(ValueError, match="larger than the"):
        fileio.read_json(path)


# -- the generic checks of values ------------------------------------------------------------------------------
def _message(check, *args) -> str:
    with pytest.raises(fileio.BadFile) as info:
        check(*args)
    return str(info.value)


def test_comoments_of_any_dimension_must_be_a_covariance():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(50, 3, 5))
    M2 = A @ np.swapaxes(A, -1, -2)
    fileio.check_comoments("M2", M2)  # sums of products of real draws
    fileio.check_comoments("M2", A[..., :1] @ np.swapaxes(A[..., :1], -1, -2))  # of rank 1: singular, still good
    fileio.check_comoments("M2", np.zeros((4, 3, 3)))  # no spread at all
    within = np.array([[1.0, 0.9, 0.9], [0.9, 1.0, -0.9], [0.9, -0.9, 1.0]])  # each pair within Cauchy-Schwarz
    assert _message(fileio.check_comoments, "M2", np.stack([M2[0], within])) == "M2: is not positive semi-definite at [1]"
    bad = M2.copy()
    bad[7, 2, 2] = -1e-300
    assert _message(fileio.check_comoments, "M2", bad) == "M2: holds a negative sum of squares (its diagonal) at [7, 2]"
    bad = M2.copy()
    bad[7, 0, 1] = bad[7, 1, 0] = 1.0001 * np.sqrt(bad[7, 0, 0] * bad[7, 1, 1])
    assert "beyond Cauchy-Schwarz) at [7, 0, 1] (and 1 more)" in _message(fileio.check_comoments, "M2", bad)
    zero_variance = np.array([[2.0, 1e-12], [1e-12, 0.0]])  # a co-moment beside a constant: no draws give it
    assert "beyond Cauchy-Schwarz" in _message(fileio.check_comoments, "M2", zero_variance)


def test_joint_comoments_must_leave_every_paired_difference_a_variance():
    rng = np.random.default_rng(4)
    x, y = rng.normal(size=(3, 2, 40)), rng.normal(size=(5, 2, 40))
    x[1] = y[2]  # a stream equal to another: its joint matrix is singular, to round-off
    dx, dy = x - x.mean(-1, keepdims=True), y - y.mean(-1, keepdims=True)
    Mx, My, C = np.einsum("pav,pbv->pab", dx, dx), np.einsum("qav,qbv->qab", dy, dy), np.einsum(
        "pav,qbv->pqab", dx, dy)
    fileio.check_joint_comoments("C", Mx, My, C)
    eye = np.broadcast_to(np.eye(2), (1, 2, 2))
    C = 0.8 * np.array([[[[1.0, 1.0], [1.0, -1.0]]]])  # every entry within Cauchy-Schwarz, the whole not
    assert "joint matrix is not positive semi-definite) at [0, 0]" in _message(fileio.check_joint_comoments, "C",
                                                                                 eye, eye, C)


def test_ranges_order_and_derived_values_name_the_member_and_entry():
    assert _message(fileio.check_range, "a", np.array([[0, 3], [15, 2]]), 0, 14, "actions") == \
        "a: holds actions outside [0, 14]: 15 at [1, 0]"
    assert _message(fileio.check_increasing, "taus", np.array([0.1, 0.3, 0.3])) == \
        "taus: must be strictly increasing (sorted, each value once): 0.3 at [1] is followed by 0.3"
    assert _message(fileio.check_derived, "s", np.array([1.0, 2.0]), np.array([1.0, 2.0 + 1e-6]), "twice x") == \
        "s: must equal twice x (to round-off): 2.0 at [1], where it gives 2.000001"
    fileio.check_derived("s", np.array([1.0, 0.0]), np.array([1.0 + 1e-12, 0.0]), "twice x")
    assert _message(fileio.check_finite, "m", np.array([1.0, np.nan, np.inf])) == \
        "m: holds 2 non-finite values, at [1] (and 1 more)"


def test_named_axes_are_one_length_within_their_bounds_before_any_data_is_read(tmp_path):
    T = fileio.Dim("T", 1, 5)
    path = _npz(tmp_path / "x.npz", {"taus": np.arange(3.0), "m": np.zeros((3, 2))})
    back = fileio.read_npz(path, {"taus": ((T,), np.dtype("f8")), "m": ((T, 2), np.dtype("f8"))})
    assert back["m"].shape == (3, 2)
    with zipfile.ZipFile(path, "w") as zf:  # a header claiming 10^9 taus over 8 bytes: refused from the header
        _member(zf, "taus", {"descr": "<f8", "fortran_order": False, "shape": (10**9,)}, b"\0" * 8)
        _member(zf, "m", {"descr": "<f8", "fortran_order": False, "shape": (3, 2)}, b"\0" * 48)
    tracemalloc.start()
    with pytest.raises(ValueError, match=r"taus: must have shape \(T,\) with T in \[1, 5\], got shape \(1000000000,\)"):
        fileio.read_npz(path, {"taus": ((T,), np.dtype("f8")), "m": ((T, 2), np.dtype("f8"))})
    assert tracemalloc.get_traced_memory()[1] < 10**7
    tracemalloc.stop()


# -- the heuristics file ----------------------------------------------------------------------------------------
def _heuristics(n=16, T=2):
    H = len(HEURISTICS)
    rng = np.random.default_rng(0)
    M2 = {f: np.einsum("thij,thkj->thik", *(2 * [rng.normal(size=(T, H, 2, 2))])) for f in ("selection", "test")}
    mean = {f: np.stack([rng.normal(size=(T, H)), -rng.uniform(0, 2.8, size=(T, H))], axis=-1)  # R_E in [-2 lam, 0]
            for f in ("selection", "test")}
    return HeuristicMoments(StudyConfig(validate=n), np.linspace(0.1, 1, T), n, mean, M2, {})


def _edit(path, change):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    change(arrays)
    _npz(path, arrays)


def _meta(key, value):
    def change(arrays):
        meta = json.loads(str(arrays["meta"]))
        meta[key] = value
        arrays["meta"] = np.array(json.dumps(meta))
    return change


HEURISTIC_DAMAGE = {
    "nan mean": lambda a: a["test_mean"].__setitem__((0, 0, 0), np.nan),
    "inf M2": lambda a: a["selection_M2"].__setitem__((0, 0, 1, 0), np.inf),
    "negative M2": lambda a: a["test_M2"].__setitem__((1, 3, 1, 1), -1.0),
    "negative count": _meta("n", -3),
    "count of another validate": _meta("n", 15),
    "count a float": _meta("n", 16.0),
    "wrong shape": lambda a: a.__setitem__("test_mean", a["test_mean"][:, :5]),
    "rows of another tau count": lambda a: a.__setitem__("test_M2", a["test_M2"][:1]),
    "missing": lambda a: a.pop("taus"),
    "negative tau": lambda a: a["taus"].__setitem__(0, -0.3),
    "betas null": lambda a: _meta("config", {**StudyConfig(validate=16).to_dict(), "betas": None})(a),
    "deep meta": lambda a: a.__setitem__("meta", np.array("[" * 50_000 + "]" * 50_000)),
    "meta not an object": lambda a: a.__setitem__("meta", np.array("[1]")),
    "other format": _meta("format", 7),
}


@pytest.mark.parametrize("how", list(HEURISTIC_DAMAGE))
def test_heuristics_file_damage_is_one_line_naming_the_file(tmp_path, how):
    path = _heuristics().save(tmp_path / "h.npz")
    back = HeuristicMoments.load(path)
    assert back.n == 16 and np.array_equal(back.M2["test"], _heuristics().M2["test"])
    _edit(path, HEURISTIC_DAMAGE[how])
    with pytest.raises(ValueError) as info:
        HeuristicMoments.load(path)
    assert str(info.value).startswith(f"heuristics file {str(path)!r}: ") and "\n" not in str(info.value)


@pytest.mark.parametrize("keep", [0.5, 0.9, 0.999])
def test_truncated_copy_of_the_committed_heuristics_file(tmp_path, keep):
    committed = REPO / "book" / "data" / "paper" / "heuristics.npz"
    if not committed.exists():
        pytest.skip("no committed heuristics file")
    HeuristicMoments.load(committed)  # the committed file itself is good
    path = tmp_path / "h.npz"
    shutil.copyfile(committed, path)
    path.write_bytes(path.read_bytes()[: int(keep * path.stat().st_size)])
    with pytest.raises(ValueError, match=rf"^heuristics file '{path}': cannot be read as a .npz archive"):
        HeuristicMoments.load(path)


# -- writes -------------------------------------------------------------------------------------------------------
def test_write_error_is_one_line_and_still_an_oserror(tmp_path):
    def full(f):
        f.write(b"half")
        raise OSError(28, "No space left on device")

    with pytest.raises(fileio.WriteError) as info:
        fileio.atomic_write(tmp_path / "x.npz", full)
    err = info.value
    assert isinstance(err, OSError) and isinstance(err, ValueError) and err.errno == 28
    assert str(err).startswith(f"file '{tmp_path / 'x.npz'}': cannot be written (No space left on device): free")
    assert not list(tmp_path.iterdir())


def test_a_path_that_is_not_a_regular_file_is_never_replaced(tmp_path):
    import os

    fifo = tmp_path / "f.npz"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match=r"^file .*f\.npz': cannot be written \(it is not a regular file\)"):
        fileio.atomic_write(fifo, lambda f: f.write(b"x"))
    assert fifo.is_fifo()


def test_temporary_names_carry_their_owner(tmp_path):
    import os

    seen = []
    fileio.atomic_write(tmp_path / ("n" * 250 + ".npz"), lambda f: seen.extend(p.name for p in tmp_path.iterdir()))
    assert fileio.temporary_owner(seen[0])[0] == os.getpid() and len(seen[0]) < 150
    assert not fileio.is_stale_temporary(seen[0])  # this process is alive
    assert fileio.temporary_owner("learn-0001.npz") is None and not fileio.is_stale_temporary(".x.npz.abc.tmp")


def test_name_too_long_is_refused_before_writing(tmp_path):
    with pytest.raises(ValueError, match=r"^out: must have file and folder names of at most \d+ bytes"):
        fileio.check_output_path("out", tmp_path / ("x" * 300 + ".npz"), ".npz")
    with pytest.raises(ValueError, match=r"^out: must have file and folder names"):
        fileio.check_output_path("out", tmp_path / ("d" * 300) / "s.npz", ".npz")
    assert not list(tmp_path.iterdir())
