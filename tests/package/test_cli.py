"""The command line: JSON outputs with the promised fields; one-line errors with exit status 2."""
import contextlib
import io
import json
import os
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lagpair.conventions import N_OBSERVATION_STATES, OBSERVATIONS


def run(*args):
    """``python -m lagpair ARGS`` in this process: (exit status, standard output, standard error)."""
    from lagpair.__main__ import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as stop:  # --help
            code = stop.code
    return code, out.getvalue(), err.getvalue()


def run_process(*args):
    """``python -m lagpair ARGS`` in a process of its own: (exit status, standard output, standard error)."""
    proc = subprocess.run([sys.executable, "-m", "lagpair", *args], capture_output=True, text=True, timeout=600)
    return proc.returncode, proc.stdout, proc.stderr


@pytest.mark.subprocess
@pytest.mark.parametrize("args,name", [(["evaluate", "--tau", "-1"], "tau"), (["nonsense"], "command")])
def test_the_process_exits_2_with_one_line(args, name):
    # what run() reads in this process is what the shell sees: the exit status and one line on standard error
    code, out, err = run_process(*args)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("lagpair: error:") and name in lines[0]
    assert (code, out, err) == run(*args)


@pytest.mark.parametrize(
    "args,name",
    [
        (["evaluate", "--tau", "-1"], "tau"),
        (["evaluate", "--tau", "0.305"], "tau"),
        (["evaluate", "--tau", "nan"], "tau"),
        (["evaluate", "--episodes", "0"], "--episodes"),
        (["evaluate", "--policy", "/no/such/file.json"], "policy"),
        (["heuristics", "--tau", "0"], "tau"),
        (["heuristics", "--episodes", "0"], "episodes"),
        (["lyapunov", "--samples", "0"], "samples"),
        (["lyapunov", "--time", "-2"], "time"),
        (["lyapunov", "--method", "exact"], "method"),
        (["learn", "--beta", "-1"], "beta"),
        (["learn", "--episodes", "0"], "episodes"),
        (["learn", "--seeds", "0"], "seeds"),
        (["learn", "--coding", "coarse"], "coding"),
        (["learn", "--coding", "tiles", "--observation", "fine"], "coding"),
        (["nonsense"], "command"),
    ],
)
def test_bad_input_one_line_exit_2(args, name):
    code, out, err = run(*args)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("lagpair: error:") and name in lines[0]


def test_bad_policy_file(tmp_path):
    bad = tmp_path / "p.json"
    bad.write_text(json.dumps({"policy": [0] * 15 + [99]}))
    code, _, err = run("evaluate", "--policy", str(bad), "--episodes", "10")
    assert code == 2 and "unknown action 99" in err


@pytest.mark.subprocess
def test_evaluate_json_naive_vs_file(tmp_path):
    path = tmp_path / "naive.json"
    path.write_text(json.dumps([2] * 16))
    outs = []
    for policy in ("naive", str(path)):
        code, out, err = run_process("evaluate", "--tau", "0.3", "--policy", policy, "--episodes", "300", "--seed", "3",
                                     "--json")
        assert code == 0, err
        outs.append(json.loads(out))
    a, b = outs
    assert a["R_lambda"] == b["R_lambda"]  # same flows, same table: identical numbers
    assert a["R_E"] == pytest.approx(-2.8)  # naive: two swimmers all the time, -2 lam_norm
    assert a["minus_naive"]["R_tot"] == 0.0
    for key in ("R_lambda_stderr", "R_E", "R_tot", "R_tot_stderr", "minus_passive"):
        assert key in a


def test_evaluate_readable_line():
    code, out, _ = run("evaluate", "--policy", "passive", "--episodes", "50")
    assert code == 0 and out.startswith("<R_lambda> =") and len(out.strip().splitlines()) == 1


@pytest.mark.subprocess
def test_lyapunov_json_small_budget():
    code, out, err = run_process("lyapunov", "--method", "tangent", "--time", "20", "--samples", "40", "--seed", "1",
                                 "--json")
    assert code == 0, err
    d = json.loads(out)
    assert {"lambda", "stderr"} <= d.keys()
    assert abs(d["lambda"] - 1.41) < 5 * d["stderr"] + 0.05


def test_heuristics_json_fields():
    code, out, err = run("heuristics", "--tau", "0.3", "--episodes", "300", "--seed", "2", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert len(d["policies"]) == 81
    for p in d["policies"] + [d["naive"], d["passive"]]:
        assert {"policy", "R_lambda", "R_E", "R_lambda_stderr"} <= p.keys()
    assert all(len(p["policy"]) == 4 for p in d["policies"])
    assert d["pareto"] and all(0 <= i < 81 for i in d["pareto"])


@pytest.mark.subprocess
def test_learn_json_fields():
    code, out, err = run_process("learn", "--tau", "0.3", "--beta", "0.3", "--episodes", "300", "--seeds", "2",
                                 "--validate", "300", "--seed", "4", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert {"policy", "R_lambda", "R_E", "R_tot", "R_tot_stderr"} <= d["best"].keys()
    assert len(d["best"]["policy"]) == 16 and len(d["runs"]) == 2
    for name in ("naive", "passive"):
        assert {"R_lambda", "R_E", "R_tot", "R_tot_stderr"} <= d[name].keys()


@pytest.mark.parametrize(
    "args,name",
    [
        (["study", "--out", "x.npz", "--tau", "0.305"], "tau"),
        (["study", "--out", "x.npz", "--betas", "0", "-1"], "beta"),
        (["study", "--out", "x.npz", "--scale", "huge"], "scale"),
        (["study", "--episodes", "10"], "--out"),
        (["learn", "--lam-norm", "0"], "--lam-norm"),
        (["learn", "--jobs", "0"], "jobs"),
    ],
)
def test_study_and_config_options_bad_input(args, name):
    code, out, err = run(*args)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lagpair: error:") and name in lines[0], err


def test_study_writes_a_loadable_study(tmp_path):
    from lagpair.study.result import Study

    path = tmp_path / "s.npz"
    code, out, err = run("study", "--betas", "0", "0.5", "--episodes", "40", "--seeds", "1", "--validate", "64",
                         "--seed", "2", "--jobs", "1", "--out", str(path))
    assert code == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1
    d = json.loads(lines[0])
    assert d["out"] == str(path) and {"learning_s", "validation_s", "total_s"} <= d["timings"].keys()
    st = Study.load(path)
    assert st.config.betas == (0.0, 0.5) and st.config.episodes == 40 and st.config.seed == 2
    assert st.policies.shape == (1, 2, 16)


def test_learn_json_carries_the_config():
    code, out, err = run("learn", "--beta", "0.2", "--episodes", "30", "--seeds", "1", "--validate", "32",
                         "--jobs", "1", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["config"]["betas"] == [0.2] and d["config"]["episodes"] == 30 and d["beta"] == 0.2


def test_help_of_study_and_bench():
    code, out, _ = run("study", "--help")
    text = " ".join(out.split())
    assert code == 0 and "--schedule-exponent" in text and "--T-max" in text and "not a discount factor" in text
    assert "--scale paper: 100" in text
    code, out, _ = run("bench", "--help")
    assert code == 0 and "--quick" in out


def test_every_option_is_a_field_of_a_config_dataclass():
    # every subcommand builds its options from dataclasses of lagpair.study.config (the field's help in its metadata):
    # no option is written by hand, and each one's dest is the field it fills
    import dataclasses

    from lagpair.study import config
    from lagpair.__main__ import build_parser

    records = [config.StudyConfig, config.LyapunovOptions, config.HeuristicsOptions, config.EvaluateOptions,
               config.LearnOptions, config.StudyOptions, config.ReproduceOptions, config.TaskOptions,
               config.BenchOptions, config.OutputOptions]
    helps = {}
    for cls in records:
        for f in dataclasses.fields(cls):
            helps.setdefault(f.name, set()).add(f.metadata["help"].replace("%", "%%"))
    sub = build_parser()._subparsers._group_actions[0].choices
    assert set(sub) == {"lyapunov", "heuristics", "evaluate", "learn", "study", "reproduce", "bench"}
    for name, parser in sub.items():
        options = [a for a in parser._actions if a.option_strings and a.dest != "help"]
        assert options, name
        for action in options:
            assert action.dest in helps, (name, action.option_strings)
            assert any(action.help.startswith(h) for h in helps[action.dest]), (name, action.dest)


def test_options_defaults_and_choices_are_the_packages():
    # the options left out take the dataclass's defaults, which are the package's (e.g. ControlParams().tau),
    # and the choices are those the package's functions accept
    from lagpair.study import config
    from lagpair.__main__ import _options, build_parser
    from lagpair.control.evaluation import MODELS
    from lagpair.chaos.lyapunov import METHODS
    from lagpair.model.params import ControlParams

    parser = build_parser()
    assert _options(parser.parse_args(["evaluate"]), config.EvaluateOptions) == config.EvaluateOptions()
    assert config.EvaluateOptions().tau == config.HeuristicsOptions().tau == ControlParams().tau
    given = _options(parser.parse_args(["heuristics", "--tau", "0.5", "--model", "pair"]), config.HeuristicsOptions)
    assert (given.tau, given.model, given.episodes) == (0.5, "pair", config.CLI_FLOWS)
    tasks = _options(parser.parse_args(["reproduce", "--progress"]), config.TaskOptions)
    assert tasks == config.TaskOptions(progress=True)
    assert _options(parser.parse_args(["reproduce"]), config.TaskOptions).progress is False
    for cls in (config.EvaluateOptions, config.HeuristicsOptions):
        assert cls.__dataclass_fields__["model"].metadata["choices"] == MODELS
    assert config.LyapunovOptions.__dataclass_fields__["method"].metadata["choices"] == METHODS
    for cls in (config.StudyOptions, config.ReproduceOptions):
        assert cls.__dataclass_fields__["scale"].metadata["choices"] == tuple(config.SCALES)


def test_study_refuses_a_cache_that_is_its_output_before_computing(tmp_path):
    out = tmp_path / "x.npz"
    code, _, err = run("study", "--episodes", "5", "--seeds", "1", "--validate", "16", "--out", str(out),
                       "--cache", str(out))
    assert code == 2 and err.startswith("lagpair: error: --cache: must be a folder apart from the --out file"), err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


@pytest.mark.subprocess
def test_a_refused_scheduler_leaves_no_cache_folder(tmp_path):
    code, _, err = run_process("study", "--episodes", "5", "--seeds", "1", "--validate", "16", "--out",
                               str(tmp_path / "x.npz"), "--scheduler", "tcp://127.0.0.1:9")  # nothing listens
    assert code == 2 and err.startswith("lagpair: error:") and "scheduler" in err, err
    assert list(tmp_path.iterdir()) == []


# -- numbers as values: negative, subnormal, with exponents -------------------------------------------------------

def test_negative_numbers_with_exponents_are_values():
    # -1e9 is the lower bound of q0: argparse alone would take it for an unknown option
    code, out, err = run("learn", "--q0", "-1e9", "--episodes", "20", "--seeds", "1", "--validate", "16", "--jobs", "1",
                         "--no-timings", "--json")
    assert code == 0, err
    assert json.loads(out)["config"]["q0"] == -1e9


@pytest.mark.parametrize(
    "args,line",
    [
        (["evaluate", "--tau", "-1e-320"], "lagpair: error: --tau: must be > 0, got -1e-320"),
        (["evaluate", "--beta", "-inf"], "lagpair: error: --beta:"),
        (["heuristics", "--tau", "-4.9e-324"], "lagpair: error: --tau: must be > 0, got -5e-324"),
        (["lyapunov", "--time", "-1E+2"], "lagpair: error: --time:"),
        (["study", "--out", "x.npz", "--betas", "0", "-1e-9", "0.5"], "lagpair: error: --betas: must be in [0, "),
    ],
)
def test_a_negative_number_reaches_its_option(args, line):
    code, out, err = run(*args)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith(line), err


def test_an_option_that_breaks_a_default_is_the_one_named(tmp_path):
    # dt = 4.9e-324 makes the default tau = 0.3 far more than 10^8 steps: the wrong option is --dt, not --tau
    code, out, err = run("learn", "--dt", "4.9e-324")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert err.startswith("lagpair: error: --dt: must agree with --tau at its default"), err
    code, _, err = run("learn", "--u-rms", "1e5")  # the strain rate 2 pi u_rms dt / L bounds dt
    assert code == 2 and err.startswith("lagpair: error: --u-rms: must agree with --dt at its default"), err
    code, _, err = run("study", "--out", str(tmp_path / "x.npz"), "--dt", "4.9e-324")  # --out alone does not fix it
    assert code == 2 and err.startswith("lagpair: error: --dt: must agree with --tau at its default"), err
    assert list(tmp_path.iterdir()) == []
    code, _, err = run("learn", "--dt", "1e-9", "--tau", "1")  # both given: the option whose check fails
    assert code == 2 and err.startswith("lagpair: error: --tau: must be a positive whole multiple of dt"), err


# -- file names too long for the file system ---------------------------------------------------------------------

def test_an_out_name_too_long_for_its_task_folder_names_out(tmp_path):
    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    out = tmp_path / ("a" * (name_max - 4) + ".npz")  # a valid name; OUT.tasks is 2 bytes too long
    code, stdout, err = run("study", "--episodes", "5", "--seeds", "1", "--validate", "16", "--out", str(out))
    assert code == 2 and stdout == "" and len(err.strip().splitlines()) == 1
    assert err.startswith(f"lagpair: error: --out: must have a file name of at most {name_max - 2} bytes"), err
    assert "too long for this file system" in err
    code, _, err = run("study", "--episodes", "5", "--seeds", "1", "--validate", "16", "--out", str(tmp_path / "x.npz"),
                       "--cache", str(tmp_path / ("c" * (name_max + 1))))
    assert code == 2 and err.startswith(f"lagpair: error: --cache: must have folder names of at most {name_max}"), err
    assert list(tmp_path.iterdir()) == []


# -- evaluate: the tables of every observation model -------------------------------------------------------------

@pytest.mark.subprocess
@pytest.mark.parametrize("observation,coding", [(o, "table") for o in OBSERVATIONS] + [("fine", "coarse")])
def test_learn_then_evaluate_round_trip(tmp_path, observation, coding):
    # evaluate on the selection flows of learn (flows 0..V-1 of the study's seed, stream "validation") gives the
    # learned run's selection figure: the same table on the same flows
    code, out, err = run_process("learn", "--observation", observation, "--coding", coding, "--beta", "0.3",
                                 "--episodes", "40", "--seeds", "1", "--validate", "64", "--seed", "5", "--jobs", "1",
                         "--no-timings", "--json")
    assert code == 0, err
    learned = json.loads(out)["runs"][0]
    assert len(learned["policy"]) == N_OBSERVATION_STATES[observation]
    path = tmp_path / "policy.json"
    path.write_text(json.dumps({"policy": learned["policy"]}))
    code, out, err = run_process("evaluate", "--observation", observation, "--coding", coding, "--policy", str(path),
                                 "--beta", "0.3", "--episodes", "64", "--seed", "5", "--no-timings", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert (d["observation"], d["coding"], d["policy"]) == (observation, coding, learned["policy"])
    assert d["R_tot"] == pytest.approx(learned["selection_R_tot"], rel=1e-12, abs=1e-12)
    assert d["R_tot_stderr"] == pytest.approx(learned["selection_R_tot_stderr"], rel=1e-9)


@pytest.mark.subprocess
def test_evaluate_naive_is_the_same_on_every_observation():
    # the 16-state naive table lifted to a richer observation acts as itself on every flow
    outs = []
    for observation in OBSERVATIONS:
        code, out, err = run_process("evaluate", "--observation", observation, "--episodes", "32", "--no-timings",
                                     "--json")
        assert code == 0, err
        outs.append(json.loads(out))
    assert all(d["R_lambda"] == outs[0]["R_lambda"] and d["R_E"] == outs[0]["R_E"] for d in outs)
    assert all(d["minus_naive"]["R_tot"] == 0.0 for d in outs)


@pytest.mark.parametrize(
    "args,start",
    [
        (["--coding", "coarse"], "lagpair: error: --coding: must be 'table' with observation 'paper'"),
        (["--observation", "coarse"], "lagpair: error: --observation: must be one of"),
        (["--observation", "fine", "--model", "pair"], "lagpair: error: --observation: must be paper with --model"),
        (["--observation", "fine", "--policy", "SIXTEEN"], "lagpair: error: --policy: must be naive, passive or a "
                                                           "JSON file of 64 actions"),
    ],
)
def test_evaluate_observation_and_coding_bad_input(tmp_path, args, start):
    sixteen = tmp_path / "p.json"
    sixteen.write_text(json.dumps([2] * 16))
    code, out, err = run("evaluate", *[str(sixteen) if a == "SIXTEEN" else a for a in args])
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert err.startswith(start), err


# -- standard error closed or refusing ---------------------------------------------------------------------------

@pytest.mark.subprocess  # the shell closes the process's standard error
@pytest.mark.parametrize("redirect", ["2>&-", "2>/dev/full"])
def test_progress_with_standard_error_closed_still_writes_the_study(tmp_path, redirect):
    from lagpair.study.result import Study

    if redirect.endswith("full") and not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    path = tmp_path / "s.npz"
    proc = subprocess.run(["sh", "-c", f'"$0" "$@" {redirect}', sys.executable, "-m", "lagpair", "study",
                           "--progress", "--episodes", "20", "--seeds", "1", "--validate", "16", "--jobs", "1",
                           "--no-timings", "--out", str(path)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0
    assert json.loads(proc.stdout) == {"out": str(path)}
    assert Study.load(path).config.episodes == 20


# -- every numeric option, fuzzed: a value, or one line naming the option ----------------------------------------

def _numeric_options():
    from lagpair.__main__ import _OPTION_TYPES, build_parser

    sub = build_parser()._subparsers._group_actions[0].choices
    return [(name, action.option_strings[0]) for name in ("learn", "evaluate", "heuristics", "lyapunov")
            for action in sub[name]._actions if action.type in _OPTION_TYPES.values()]


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


NUMERIC_OPTIONS = _numeric_options()
EDGE_TOKENS = ["-1e9", "-1e-320", "4.9e-324", "-4.9e-324", "2.2250738585072014e-308", "1e400", "-1e400", "1e308",
               "-0", "-0.0", "+5", "1_000", "-1_0", "1e3", "-1E-5", "inf", "-inf", "Infinity", "-Infinity", "nan",
               "-nan", "NaN", "9" * 5000, "-" + "9" * 5000, "1" * 400, "2" * 20, "-" + "3" * 20, "0x10", "1e", "--1"]
TOKENS = st.one_of(
    st.sampled_from(EDGE_TOKENS),
    st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True).map(repr),
    st.floats(allow_nan=False, allow_subnormal=True).map(lambda x: f"{x:.3e}"),
    st.floats(min_value=-1e-300, max_value=1e-300, allow_subnormal=True).map(repr),
    st.integers(min_value=-10**40, max_value=10**40).map(str),
    st.integers(min_value=-3, max_value=70_000).map(str),
)


def test_the_fuzzed_options_cover_every_numeric_option():
    options = dict.fromkeys(o for _, o in NUMERIC_OPTIONS)
    assert {"--q0", "--tau", "--dt", "--beta", "--T-max", "--time", "--samples", "--episodes"} <= options.keys()
    assert {name for name, _ in NUMERIC_OPTIONS} == {"learn", "evaluate", "heuristics", "lyapunov"}


def _takes_a_value_or_names_itself(command, option, token):
    # parse and check only (no computation): exit status 0, or 2 with one line naming the option, never a traceback;
    # a token that is a number (even -1e-320 or -inf) is the option's value, never taken for another option
    from lagpair.__main__ import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([command, option, token], compute=False)
    assert out.getvalue() == ""
    if code == 0:
        assert err.getvalue() == ""
    else:
        assert code == 2
        lines = err.getvalue().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"lagpair: error: {option}: "), (token, err.getvalue())
        if _is_number(token):  # read as the option's value ("--1" is not a number: an option without its value)
            assert "must be followed by" not in lines[0], (token, lines[0])


@pytest.mark.parametrize("command,option", NUMERIC_OPTIONS)
def test_every_numeric_option_takes_the_edge_tokens(command, option):
    for token in EDGE_TOKENS:
        _takes_a_value_or_names_itself(command, option, token)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(command_option=st.sampled_from(NUMERIC_OPTIONS), token=TOKENS)
def test_every_numeric_option_takes_a_value_or_names_itself(command_option, token):
    # the options and the tokens drawn together: each parse builds the whole parser (most of its time), so the
    # examples go where hypothesis finds them most useful rather than 30 to every option
    _takes_a_value_or_names_itself(*command_option, token)
