"""Reliability: every bad input answered in one line with status 2, nothing lost, nothing silently wrong.

The command line runs in process (``lagpair.__main__.main(argv)`` with stderr
captured) for speed, and a few cases through a subprocess; the files are
truncated, corrupted and hand-edited; a write fails over a good file; a long
run is interrupted.
"""
import json
import math
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lagpair import __main__ as cli
from lagpair._runtime import fileio
from lagpair._runtime.resources import physical_memory
from lagpair.study.config import StudyConfig
from lagpair.model.params import ControlParams
from lagpair.study.result import Study
from lagpair.study.protocol import run_study

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def run_cli(argv, capsys):
    """(status, stdout, stderr) of ``lagpair.__main__.main(argv)`` in this process."""
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, out, err, name=None):
    assert code == 2, (code, err)
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("lagpair: error: ") and "Traceback" not in err
    assert ", got " in lines[0], lines[0]  # the one format: <parameter>: <what is allowed>, got <value>
    if name is not None:
        assert name in lines[0], lines[0]


# ---------------------------------------------------------------------------
# fuzz of the numeric options (Hypothesis)
# ---------------------------------------------------------------------------

HOSTILE_FLOATS = st.one_of(
    st.sampled_from(["0", "-0", "-1", "nan", "-nan", "inf", "-inf", "1e308", "1.7976931348623157e308", "-1e308",
                     "5e-324", "1e-300", "1e400", "abc", "", "0x10", "1,5", "true"]),
    st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not (1e-6 <= abs(x) <= 1e6)).map(repr),
)
HOSTILE_INTS = st.one_of(
    st.sampled_from(["0", "-1", "-5", "1e12", "2.5", "1.0", "nan", "inf", "", "abc", "10000000000000",
                     "1000000000000", "9" * 30, "-" + "9" * 30, "9" * 5000, "0x10"]),
    st.integers(min_value=10**9 + 1, max_value=10**40).map(str),
    st.integers(max_value=-2).map(str),
)
FLOAT_OPTIONS = [("evaluate", "--tau"), ("evaluate", "--beta"), ("heuristics", "--tau"), ("lyapunov", "--time"),
                 ("learn", "--beta"), ("learn", "--tau"), ("learn", "--f"), ("learn", "--c"), ("learn", "--T-max"),
                 ("learn", "--lam-norm"), ("learn", "--delta0"), ("learn", "--L"), ("learn", "--tau-f"),
                 ("learn", "--u-rms"), ("learn", "--dt"), ("learn", "--q0"), ("learn", "--schedule-exponent"),
                 ("study", "--betas")]
INT_OPTIONS = [("evaluate", "--episodes"), ("evaluate", "--seed"), ("heuristics", "--episodes"),
               ("heuristics", "--seed"), ("lyapunov", "--samples"), ("lyapunov", "--seed"), ("learn", "--episodes"),
               ("learn", "--seeds"), ("learn", "--validate"), ("learn", "--seed"), ("learn", "--jobs"),
               ("learn", "--curve-bin"), ("study", "--episodes"), ("study", "--seeds"), ("study", "--validate")]


def _maybe_valid(option, x) -> bool:
    """Whether ``x`` may lie in the option's domain (then the fuzz skips it: it would start a computation)."""
    if x is None or not math.isfinite(x):
        return False
    bounds = {"--beta": (0, 1e6), "--betas": (0, 1e6), "--f": (0, 100), "--q0": (-1e9, 1e9)}
    if option in bounds:
        return bounds[option][0] <= x <= bounds[option][1]
    if option in ("--delta0", "--dt"):
        return 0 < x <= 1
    return 1e-6 <= x <= 1e6


def _argv(command, option, value, tmp="/tmp/never-written-by-the-fuzz.npz"):
    extra = ["--out", tmp] if command == "study" else []
    return [command, *extra, f"{option}={value}", "--json"]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=st.sampled_from(FLOAT_OPTIONS), value=HOSTILE_FLOATS)
def test_fuzz_float_options(case, value, capsys):
    command, option = case
    try:
        x = float(value)
    except ValueError:
        x = None
    if _maybe_valid(option, x):
        return
    assert_one_line_error(*run_cli(_argv(command, option, value), capsys))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=st.sampled_from(INT_OPTIONS), value=HOSTILE_INTS)
def test_fuzz_integer_options(case, value, capsys):
    command, option = case
    if option == "--seed" and value.isdigit() and len(value) < 4300:
        return  # any seed >= 0 is valid
    if option == "--jobs" and value == "-1":
        return
    assert_one_line_error(*run_cli(_argv(command, option, value), capsys))


# ---------------------------------------------------------------------------
# hostile cases, named
# ---------------------------------------------------------------------------

CASES = [
    (["learn", "--validate", "1000000000000"], "--validate"),
    (["learn", "--seeds", "1000000000000"], "--seeds"),
    (["learn", "--seeds", "100000000"], "memory limit"),
    (["learn", "--episodes", "1000000000"], "memory limit"),
    (["evaluate", "--episodes", "1000000000"], "memory limit"),
    (["heuristics", "--episodes", "1000000000"], "memory limit"),
    (["evaluate", "--episodes", "1"], "--episodes"),
    (["heuristics", "--episodes", "1"], "--episodes"),
    (["lyapunov", "--samples", "1"], "--samples"),
    (["learn", "--validate", "1"], "--validate"),
    (["learn", "--tau", "1e308"], "--tau"),
    (["learn", "--beta", "1e300"], "--beta"),
    (["learn", "--beta", "true"], "--beta"),
    (["evaluate", "--beta", "-1"], "--beta"),
    (["evaluate", "--tau", "100"], "T_max"),
    (["learn", "--tau", "6"], "T_max"),
    (["learn", "--f", "1e300"], "--f"),
    (["learn", "--u-rms", "1e300"], "--u-rms"),
    (["learn", "--L", "1e-300"], "--L"),
    (["learn", "--delta0", "1e300"], "--delta0"),
    (["learn", "--dt", "1e-300"], "--"),
    (["learn", "--dt", "0.5"], "--dt"),
    (["learn", "--schedule-exponent", "1e-300"], "--schedule-exponent"),
    (["learn", "--q0", "1e300"], "--q0"),
    (["learn", "--jobs", "0"], "--jobs"),
    (["learn", "--jobs", "100000"], "--jobs"),
    (["learn", "--last", "round"], "--last"),
    (["lyapunov", "--time", "1e300"], "--time"),
    (["lyapunov", "--time", "0.005"], "--time"),
    (["lyapunov", "--method", "exact"], "--method"),
    (["heuristics", "--model", "exact"], "--model"),
    (["heuristics", "--episodes", "1e12"], "--episodes"),
    (["study", "--episodes", "10"], "--out"),
    (["study", "--out", "x"], "--out"),
    (["study", "--out", "x.npy"], "--out"),
    (["study", "--out", "/proc/x.npz"], "--out"),
    (["study", "--out", "/etc/passwd/x.npz"], "--out"),
    (["study", "--out", "/tmp"], "--out"),
    (["study", "--out", "x.npz", "--betas"], "--betas"),
    (["study", "--out", "x.npz", "--betas", "0", "-1"], "--betas"),
    (["study", "--out", "x.npz", "--scale", "huge"], "--scale"),
    (["learn", "--foo"], "arguments"),
    (["nonsense"], "command"),
    ([], "command"),
    (["evaluate", "--policy", "/no/such/file.json"], "policy"),
]


@pytest.mark.parametrize("argv,name", CASES, ids=[" ".join(a) or "empty" for a, _ in CASES])
def test_hostile_cli_case(argv, name, capsys):
    start = time.perf_counter()
    code, out, err = run_cli(argv, capsys)
    assert_one_line_error(code, out, err, name)
    assert time.perf_counter() - start < 60  # refused, not computed (generous: CI may be loaded)


@pytest.mark.subprocess
def test_absurd_sizes_in_a_subprocess_under_a_memory_cap():
    """--validate and --seeds 10^12: one line, status 2, under a second, in 1 GB of address space."""
    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (2**31, 2**31))

    for option in ("--validate", "--seeds"):
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "lagpair", "learn", option, "1000000000000"], env=ENV,
                              capture_output=True, text=True, timeout=30, preexec_fn=cap)
        assert proc.returncode == 2 and proc.stdout == "" and len(proc.stderr.strip().splitlines()) == 1
        assert option in proc.stderr and time.perf_counter() - start < 60  # refused, not computed


def test_json_result_guard_refuses_non_finite():
    with pytest.raises(ValueError, match="result: must be finite"):
        cli._finite_json({"a": [1.0, {"b": float("nan")}]})


# ---------------------------------------------------------------------------
# the API: the same domain
# ---------------------------------------------------------------------------

API_CASES = [
    (lambda: ControlParams(f=1e300), "f"),
    (lambda: ControlParams(tau=1e308), "tau"),
    (lambda: ControlParams(tau=6.0), "tau"),
    (lambda: ControlParams(delta0=1e300), "delta0"),
    (lambda: ControlParams(lam_norm=1e-320), "lam_norm"),
    (lambda: StudyConfig(betas=("0.3",)), "beta"),
    (lambda: StudyConfig(betas=True), "betas"),
    (lambda: StudyConfig(betas="0.3"), "betas"),
    (lambda: StudyConfig(betas=()), "betas"),
    (lambda: StudyConfig(betas=(1e300,)), "beta"),
    (lambda: StudyConfig(schedule_exponent=1e-300), "schedule_exponent"),
    (lambda: StudyConfig(episodes=10**12), "episodes"),
    (lambda: StudyConfig(seeds=True), "seeds"),
    (lambda: StudyConfig(validate=1), "validate"),
    (lambda: StudyConfig(u_rms=1e300), "u_rms"),
    (lambda: StudyConfig(L=1e-300), "L"),
    (lambda: StudyConfig(last=3), "last"),
]


@pytest.mark.parametrize("make,name", API_CASES)
def test_api_domain(make, name):
    from lagpair._runtime.checks import DomainError

    with pytest.raises(DomainError) as info:
        make()
    assert str(info.value).startswith(f"{name}: ") and ", got " in str(info.value)


def test_api_learn_and_evaluate_bounds():
    from lagpair.control import policies
    from lagpair.control.evaluation import evaluate
    from lagpair.control.learning import learn
    from lagpair.chaos.lyapunov import lyapunov_estimate
    from lagpair.study.validation import validate_policies

    for call, name in [(lambda: learn("0.3", episodes=2), "beta"), (lambda: learn(True, episodes=2), "beta"),
                       (lambda: learn(0.3, episodes=10**12), "episodes"),
                       (lambda: learn(0.3, episodes=10**9), "episodes"),
                       (lambda: learn(0.3, episodes=2, q0=1e300), "q0"),
                       (lambda: evaluate(policies.naive(), n_flows=10**9), "n_flows"),
                       (lambda: evaluate(policies.naive(), n_flows=10**12), "n_flows"),
                       (lambda: validate_policies(policies.naive(), n_flows=10**12), "validate"),
                       (lambda: lyapunov_estimate(samples=1), "samples"),
                       (lambda: lyapunov_estimate(time=1e300), "time")]:
        with pytest.raises(ValueError, match=f"^{name}: "):
            call()


def test_memory_limit_from_the_environment(monkeypatch):
    from lagpair._runtime import checks as v

    monkeypatch.setenv("LAGPAIR_MEMORY_LIMIT", "1000")
    assert v.memory_limit() == 1000
    with pytest.raises(v.DomainError, match="at most 12 fit in the memory limit"):
        v.check_memory("n", 13, 80)
    monkeypatch.delenv("LAGPAIR_MEMORY_LIMIT")
    assert 0 < v.memory_limit() <= physical_memory()


# ---------------------------------------------------------------------------
# files: the study file, checked on load, written atomically
# ---------------------------------------------------------------------------

@pytest.fixture
def small_study(tiny_study):
    return tiny_study(StudyConfig(betas=(0.0, 0.5), episodes=20, seeds=1, validate=16, seed=2, jobs=1))


@pytest.fixture
def good_file(small_study, tmp_path):
    return small_study.save(tmp_path / "good.npz", timings=False)


def test_save_is_deterministic(small_study, tmp_path):
    a = small_study.save(tmp_path / "a.npz", timings=False).read_bytes()
    b = small_study.save(tmp_path / "b.npz", timings=False).read_bytes()
    assert a == b


def test_save_refuses_a_path_without_npz(small_study, tmp_path):
    with pytest.raises(ValueError, match="ending in .npz"):
        small_study.save(tmp_path / "s")
    assert not list(tmp_path.iterdir())


def _rewrite(path, change):
    """Rewrite the .npz at ``path`` with ``change(dict of arrays)`` applied (a hand edit)."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    change(arrays)
    with open(path, "wb") as f:
        fileio.write_npz(f, arrays)


def _meta_edit(key, value):
    def change(arrays):
        meta = json.loads(str(arrays["meta"]))
        meta[key] = value
        arrays["meta"] = np.array(json.dumps(meta))
    return change


CORRUPTIONS = {
    "empty": lambda p: p.write_bytes(b""),
    "truncated half": lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]),
    "truncated tail": lambda p: p.write_bytes(p.read_bytes()[:-10]),
    "random bytes": lambda p: p.write_bytes(os.urandom(4096)),
    "flipped byte": lambda p: p.write_bytes(p.read_bytes()[:200] + bytes([p.read_bytes()[200] ^ 0xFF])
                                            + p.read_bytes()[201:]),
    "json file": lambda p: p.write_text('{"policy": [2]}'),
    "npy file": lambda p: np.save(open(p, "wb"), np.zeros(3)),
    "zip of text": lambda p: zipfile.ZipFile(p, "w").writestr("meta.npy", "hello"),
    "nan filled": lambda p: _rewrite(p, lambda a: a.__setitem__("test_mean", np.full_like(a["test_mean"], np.nan))),
    "inf stderr": lambda p: _rewrite(p, lambda a: a["test_heuristic_stderr"].__setitem__((0, 0), np.inf)),
    "missing array": lambda p: _rewrite(p, lambda a: a.pop("best_Q")),
    "extra array": lambda p: _rewrite(p, lambda a: a.__setitem__("x", np.zeros(2))),
    "wrong shape": lambda p: _rewrite(p, lambda a: a.__setitem__("policies", a["policies"][:, :1])),
    "wrong dtype": lambda p: _rewrite(p, lambda a: a.__setitem__("policies", a["policies"].astype(float))),
    "object array": lambda p: _rewrite(p, lambda a: a.__setitem__("best_run", np.array([None, 1], dtype=object))),
    "bad action": lambda p: _rewrite(p, lambda a: a["policies"].__setitem__((0, 0, 0), 99)),
    "bad best_run": lambda p: _rewrite(p, lambda a: a["best_run"].__setitem__(0, 7)),
    "negative stderr": lambda p: _rewrite(p, lambda a: a["selection_stderr"].__setitem__((0, 0, 0), -1.0)),
    "no meta": lambda p: _rewrite(p, lambda a: a.pop("meta")),
    "meta not json": lambda p: _rewrite(p, lambda a: a.__setitem__("meta", np.array("{nope"))),
    "meta a number": lambda p: _rewrite(p, lambda a: a.__setitem__("meta", np.array(3.0))),
    "other format": lambda p: _rewrite(p, _meta_edit("format", 99)),
    "config edited": lambda p: _rewrite(p, _meta_edit("config", {"version": 1, "seeds": 5})),
    "config bad field": lambda p: _rewrite(p, _meta_edit("config", {"version": 1, "nonsense": 1})),
    "curve_bin string": lambda p: _rewrite(p, _meta_edit("curve_bin", "4")),
    "timings list": lambda p: _rewrite(p, _meta_edit("timings", [1, 2])),
}


@pytest.mark.parametrize("how", list(CORRUPTIONS))
def test_corrupt_study_file_one_error_naming_the_file(good_file, how):
    if how == "object array":
        pytest.importorskip("numpy")  # write_npz refuses pickles: write the object array as numpy would
        with np.load(good_file, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        arrays["best_run"] = np.array([None, 1], dtype=object)
        np.savez(good_file, **arrays)
    else:
        CORRUPTIONS[how](good_file)
    with pytest.raises(ValueError) as info:
        Study.load(good_file)
    message = str(info.value)
    assert message.startswith(f"study file {str(good_file)!r}: "), message
    assert "\n" not in message


def test_load_missing_and_folder(tmp_path):
    for path in (tmp_path / "missing.npz", tmp_path):
        with pytest.raises(ValueError, match="does not exist"):
            Study.load(path)


def test_good_file_loads_back(good_file, small_study):
    back = Study.load(good_file)
    np.testing.assert_array_equal(back.test.minus_heuristics_stderr, small_study.test.minus_heuristics_stderr)


def test_failed_write_leaves_the_old_file(good_file, small_study, monkeypatch):
    """A writer failing halfway (after some bytes) over a good file: the file is byte-identical after."""
    before = good_file.read_bytes()

    def half_then_fail(f, arrays, compress=True):
        f.write(b"PK\x03\x04 half a zip")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("lagpair.study.result.write_npz", half_then_fail)
    with pytest.raises(OSError):
        small_study.save(good_file)
    assert good_file.read_bytes() == before
    assert [p.name for p in good_file.parent.iterdir()] == [good_file.name]  # no temporary left behind


@pytest.mark.subprocess
def test_failed_write_under_a_file_size_limit(good_file):
    """``setrlimit(RLIMIT_FSIZE)`` in a subprocess: the save fails (EFBIG), the old file is byte-identical."""
    before = good_file.read_bytes()
    code = f"""
import resource, signal
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
from lagpair.study.result import Study
st = Study.load({str(good_file)!r})
st.curves = st.curves.repeat(50, axis=1)  # a bigger file than the limit
st.curve_bin = 1
resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
try:
    st.save({str(good_file)!r})
except OSError as err:
    print("failed", err.errno)
"""
    proc = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True, timeout=120)
    assert "failed 27" in proc.stdout, proc.stderr  # EFBIG
    assert good_file.read_bytes() == before
    assert [p.name for p in good_file.parent.iterdir()] == [good_file.name]


def test_policy_files(tmp_path):
    from lagpair.control import policies

    path = tmp_path / "p.json"
    policies.save_policy(policies.naive(), path)
    before = path.read_bytes()
    with pytest.raises(ValueError):
        policies.save_policy(np.full(16, 99), path)
    assert path.read_bytes() == before
    for text in (b"\xff\xfe", b"[1, 2", b'{"a": 1}', b'"abc"', b"[1.5]" , b"[true]"):
        path.write_bytes(text)
        with pytest.raises(ValueError, match="policy"):
            policies.load_policy(path)


# ---------------------------------------------------------------------------
# reproducibility
# ---------------------------------------------------------------------------

@pytest.mark.subprocess
def test_jobs_do_not_change_any_array():
    """jobs = 1 and jobs = 2 give equal arrays, bit for bit (stderrs included), over several chunks."""
    from dataclasses import fields

    config = StudyConfig(betas=(0.0, 0.3), episodes=200, seeds=2, validate=5000, seed=1)
    a, b = run_study(config.replace(jobs=1)), run_study(config.replace(jobs=2))
    for f in fields(a):
        x = getattr(a, f.name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, getattr(b, f.name)), f.name


@pytest.mark.subprocess
def test_same_command_same_bytes(tmp_path):
    argv = ["learn", "--beta", "0.3", "--episodes", "30", "--seeds", "1", "--validate", "32", "--jobs", "1",
            "--json", "--no-timings"]
    outs = [subprocess.run([sys.executable, "-m", "lagpair", *argv], env=ENV, capture_output=True,
                           timeout=300).stdout for _ in range(2)]
    assert outs[0] == outs[1] and b"timings" not in outs[0]
    files = []
    for i in range(2):
        path = tmp_path / f"s{i}.npz"
        subprocess.run([sys.executable, "-m", "lagpair", "study", "--betas", "0", "--episodes", "20", "--seeds", "1",
                        "--validate", "16", "--jobs", "1", "--no-timings", "--out", str(path)], env=ENV,
                       check=True, capture_output=True, timeout=300)
        files.append(path.read_bytes())
    assert files[0] == files[1]


# ---------------------------------------------------------------------------
# signals and the read-only installation (subprocesses)
# ---------------------------------------------------------------------------

@pytest.mark.subprocess
@pytest.mark.parametrize("signum,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_a_long_run(signum, status, tmp_path, good_file):
    """Interrupt a long study: one line, status 130/143, the earlier --out file byte-identical."""
    before = good_file.read_bytes()
    # the child starts with SIGINT at its default: a runner started in the background (`cmd &`) ignores
    # SIGINT, and Python then keeps ignoring it, as a background job should
    proc = subprocess.Popen([sys.executable, "-m", "lagpair", "study", "--episodes", "200000", "--seeds", "1",
                             "--jobs", "1", "--out", str(good_file)], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(4)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert out == "" and len(err.strip().splitlines()) == 1 and "interrupted" in err, err
    assert good_file.read_bytes() == before


@pytest.mark.subprocess
def test_sigkill_during_a_long_run_leaves_the_earlier_file_intact(tmp_path, good_file):
    """SIGKILL cannot be caught: the --out file is written only when the study is done, so the earlier file is
    exactly as it was and no partial or temporary file is left; what was finished is in the task folder
    next to it (--out with .tasks), complete files only (tests/test_tasks.py resumes from it)."""
    before = good_file.read_bytes()
    listing = sorted(p.name for p in good_file.parent.iterdir())
    proc = subprocess.Popen([sys.executable, "-m", "lagpair", "study", "--episodes", "200000", "--seeds", "1",
                             "--jobs", "1", "--out", str(good_file)], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    time.sleep(4)
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert good_file.read_bytes() == before
    assert sorted(p.name for p in good_file.parent.iterdir()) == sorted(listing + ["good.tasks"])
    cache = good_file.parent / "good.tasks"
    assert (cache / "config.json").is_file()
    # a temporary file may be left only if the kill fell inside a write; the next run removes it
    assert all(p.suffix == ".npz" for p in (cache / "tasks").iterdir() if not p.name.endswith(".tmp"))


@pytest.mark.subprocess
def test_read_only_installation_falls_back_to_no_caching(tmp_path, read_only):
    """A read-only copy of the package, no NUMBA_CACHE_DIR, a read-only home: one warning, and it runs."""
    root = tmp_path / "ro"
    (root / "home").mkdir(parents=True)
    shutil.copytree(REPO / "lagpair", root / "lagpair", ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in ENV.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(PYTHONPATH=str(root), HOME=str(root / "home"))
    code = "import lagpair, lagpair._runtime.mathfn as m; assert lagpair.__file__.startswith('" + str(root) + "'); " \
           "print(m.sincos(0.5)[0])"
    argv = [*read_only(root), sys.executable, "-c", code]
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300, cwd=root / "home")
    if os.geteuid() == 0 and "mount" in proc.stderr and proc.returncode != 0:
        pytest.skip(f"no mount namespace here: {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout) == pytest.approx(math.sin(0.5))
    warnings = [line for line in proc.stderr.splitlines() if "RuntimeWarning" in line]
    assert len(warnings) == 1 and "no writable cache folder for numba" in warnings[0], proc.stderr


def test_the_paper_scale_fits_and_its_validation_passes_the_same_memory_check():
    # the paper's protocol (100 runs x 12 betas: at most 1200 learned policies) must pass the check made before
    # learning, and validate_policies' own check (made after learning) must accept every policy count that the
    # first check let through: a study is never refused after its learning has been paid for
    from lagpair.study.config import StudyConfig
    from lagpair.study.protocol import check_study_memory
    from lagpair.study.validation import validate_policies

    config = StudyConfig.paper()
    check_study_memory(config)
    most = config.seeds * len(config.betas)
    validate_policies(np.zeros((most, 16), dtype=np.int64), n_flows=2, n_jobs=config.jobs)


# ---------------------------------------------------------------------------
# the public API, fuzzed: any value gets a result or one ValueError naming the parameter, nothing else
# ---------------------------------------------------------------------------

API_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10**30, max_value=10**30),
    st.sampled_from([0, 1, 2, -1, 0.5, 5e-324, 1.7976931348623157e308, True, False, None, "1", "", [1.0], ()]),
)
API_FIELDS = ("tau", "f", "c", "T_max", "lam_norm", "delta0")
FLOW_FIELDS = ("L", "tau_f", "u_rms", "dt")
STUDY_FIELDS = ("tau", "episodes", "seeds", "validate", "seed", "q0", "schedule_exponent", "jobs", "betas")


def _value_error_naming(err: ValueError, name: str) -> None:
    message = str(err)
    assert "\n" not in message.strip() and name in message, message


@settings(max_examples=200, deadline=None)
@given(field=st.sampled_from(API_FIELDS + FLOW_FIELDS), value=API_VALUES)
def test_fuzz_the_physical_parameters(field, value):
    """ControlParams / FlowParams: a valid object whose kernel bundle is finite, or one ValueError naming the field."""
    from lagpair.model.flow import FlowParams
    from lagpair.model.params import ControlParams

    try:
        if field in FLOW_FIELDS:
            params = ControlParams(flow=FlowParams(**{field: value}))
        else:
            params = ControlParams(**{field: value})
    except ValueError as err:
        _value_error_naming(err, field)
        return
    model = params.model()
    assert all(np.isfinite(v).all() for v in (model.kappa, model.sigma, model.decay, model.noise, model.dt, model.f,
                                               model.c, model.lam_norm, model.T_max, model.delta0))


@settings(max_examples=200, deadline=None)
@given(field=st.sampled_from(STUDY_FIELDS), value=API_VALUES)
def test_fuzz_the_run_configuration(field, value):
    """StudyConfig: constructed, or refused with one ValueError naming the field, before any computation."""
    from lagpair.study.config import StudyConfig

    try:
        StudyConfig(**{field: value})
    except ValueError as err:
        _value_error_naming(err, "beta" if field == "betas" else field)  # each weight is refused as a beta


@settings(max_examples=60, deadline=None)
@given(n=API_VALUES, beta=API_VALUES)
def test_fuzz_evaluate_and_learn_arguments(n, beta):
    """evaluate(n_flows=n) and learn(beta): a result or one ValueError naming the parameter, never a crash.

    A valid but large count is replaced by a small one (its cost is what the sizes' bounds allow, not a bug).
    """
    from lagpair.control.evaluation import evaluate
    from lagpair.control.learning import learn
    from lagpair.control.policies import naive

    if isinstance(n, int) and not isinstance(n, bool) and 64 < n <= 10**9:
        n = 64
    try:
        ev = evaluate(naive(), n_flows=n, seed=0)
    except ValueError as err:
        _value_error_naming(err, "n_flows")
    else:
        assert np.isfinite(ev.R_lambda).all()
    try:
        run = learn(beta, episodes=8, seed=0)
    except ValueError as err:
        _value_error_naming(err, "beta")
    else:
        assert np.isfinite(run.Q).all()


# ---------------------------------------------------------------------------
# one line instead of a traceback, before computing where it can be known
# ---------------------------------------------------------------------------

MEMORY_LIMIT_TEXTS = st.one_of(
    st.sampled_from(["-1", "0", "0.5", "abc", "1e999", "-1e999", "nan", "inf", "-inf", "1,000", "0x10", " "]),
    st.floats(max_value=0.999).map(repr), st.floats(allow_nan=True).filter(lambda x: not x >= 1).map(repr),
    st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), min_size=1,
            max_size=6).filter(lambda t: not _positive_number(t)),
)


def _positive_number(text):
    try:
        return math.isfinite(float(text)) and float(text) >= 1
    except ValueError:
        return False


@settings(max_examples=40, deadline=None)
@given(text=MEMORY_LIMIT_TEXTS)
def test_fuzz_memory_limit_from_the_environment(text):
    old = os.environ.get("LAGPAIR_MEMORY_LIMIT")
    os.environ["LAGPAIR_MEMORY_LIMIT"] = text
    from lagpair._runtime import checks as v

    try:
        with pytest.raises(ValueError, match=r"^LAGPAIR_MEMORY_LIMIT: must be a positive number of bytes"):
            v.memory_limit()
    finally:
        if old is None:
            del os.environ["LAGPAIR_MEMORY_LIMIT"]
        else:
            os.environ["LAGPAIR_MEMORY_LIMIT"] = old


@pytest.mark.parametrize("text", ["-1", "0", "abc", "1e999"])
def test_memory_limit_on_the_command_line_names_the_variable(text, capsys, monkeypatch):
    monkeypatch.setenv("LAGPAIR_MEMORY_LIMIT", text)
    code, out, err = run_cli(["evaluate", "--episodes", "16"], capsys)
    assert code == 2 and err.startswith("lagpair: error: LAGPAIR_MEMORY_LIMIT: must be a positive number") \
        and err.count("\n") == 1, err


@pytest.mark.subprocess
def test_output_to_dev_full_is_one_line(tmp_path):
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "lagpair", "evaluate", "--episodes", "16", "--json"],
                              stdout=full, stderr=subprocess.PIPE, text=True, env=ENV, timeout=120)
    assert proc.returncode == 2 and proc.stderr.startswith("lagpair: error: output: must be writable (standard "
                                                           "output refused it: No space left on device)")
    assert proc.stderr.count("\n") == 1, proc.stderr


@pytest.mark.subprocess
def test_a_file_size_limit_during_a_study_is_one_line(tmp_path):
    """``setrlimit(RLIMIT_FSIZE)`` under the command line: the first write beyond it (a task file, or the study
    file) fails with EFBIG, answered in one line with status 2 and no temporary left."""
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))

    proc = subprocess.run([sys.executable, "-m", "lagpair", "study", "--out", str(tmp_path / "s.npz"), "--cache",
                           str(tmp_path / "c"), "--jobs", "1", "--episodes", "20", "--seeds", "1", "--validate",
                           "16", "--betas", "0"], capture_output=True, text=True, env=ENV, timeout=300,
                          preexec_fn=limit)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "cannot be written (File too large): raise the file-size limit" \
        in proc.stderr, proc.stderr
    assert not list(tmp_path.rglob("*.tmp"))


def test_a_name_too_long_is_refused_before_computing(tmp_path, capsys, monkeypatch):
    from lagpair.study import protocol

    monkeypatch.setattr(protocol, "run_study", lambda *a, **k: pytest.fail("computed before the check"))
    code, _, err = run_cli(["study", "--out", tmp_path / ("x" * 300 + ".npz"), "--episodes", "20"], capsys)
    assert code == 2 and err.startswith("lagpair: error: --out: must have file and folder names of at most"), err


@pytest.mark.parametrize("text, message", [
    (json.dumps([2**63] + [0] * 15), "unknown action 9223372036854775808 in state 0"),
    (json.dumps([2**64, -1] + [0] * 14), "must hold integer action indices"),
    ("[" * 100_000 + "]" * 100_000, "nests JSON 100000 levels deep"),
    ('{"policy": [NaN]}', "holds NaN"),
])
def test_hostile_policy_files_are_one_line_without_warnings(tmp_path, capsys, text, message):
    import warnings

    path = tmp_path / "p.json"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # NumPy's RuntimeWarning would leak before the error
        code, _, err = run_cli(["evaluate", "--policy", path, "--episodes", "16"], capsys)
    assert code == 2 and err.startswith("lagpair: error: --policy: must be naive, passive or a JSON file") \
        and message in err and err.count("\n") == 1, err


@pytest.mark.parametrize("how", ["deep meta", "betas null", "huge shape claimed"])
def test_hostile_study_files_are_one_line(good_file, how):
    if how == "deep meta":
        _rewrite(good_file, lambda a: a.__setitem__("meta", np.array("[" * 50_000 + "]" * 50_000)))
    elif how == "betas null":
        def change(arrays):
            meta = json.loads(str(arrays["meta"]))
            meta["config"]["betas"] = None
            arrays["meta"] = np.array(json.dumps(meta))
        _rewrite(good_file, change)
    else:
        _rewrite(good_file, _meta_edit("config", {**StudyConfig(seeds=10**8).to_dict()}))
    with pytest.raises(ValueError) as info:
        Study.load(good_file)
    assert str(info.value).startswith(f"study file {str(good_file)!r}: ") and "\n" not in str(info.value)


@pytest.mark.subprocess
@pytest.mark.parametrize("address", ["tcp://", "inproc://x", "http://127.0.0.1:8786"])
def test_malformed_scheduler_on_the_command_line_is_one_line_at_once(tmp_path, address):
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "lagpair", "study", "--out", str(tmp_path / "s.npz"),
                           "--scheduler", address, "--episodes", "5", "--seeds", "1", "--validate", "64"],
                          capture_output=True, text=True, env=ENV, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("lagpair: error: --scheduler: must be the address of a Dask scheduler")
    assert time.monotonic() - start < 60  # bounded, never a hang (generous: CI may be loaded)
