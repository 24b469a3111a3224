"""The command line: JSON outputs with the promised fields; one-line errors with exit status 2."""
import json
import subprocess
import sys

import pytest


def run(*args):
    proc = subprocess.run([sys.executable, "-m", "lagpair", *args], capture_output=True, text=True, timeout=600)
    return proc.returncode, proc.stdout, proc.stderr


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


@pytest.mark.slow
def test_evaluate_json_naive_vs_file(tmp_path):
    path = tmp_path / "naive.json"
    path.write_text(json.dumps([2] * 16))
    outs = []
    for policy in ("naive", str(path)):
        code, out, err = run("evaluate", "--tau", "0.3", "--policy", policy, "--episodes", "300", "--seed", "3", "--json")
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


@pytest.mark.slow
def test_lyapunov_json_small_budget():
    code, out, err = run("lyapunov", "--method", "tangent", "--time", "20", "--samples", "40", "--seed", "1", "--json")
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


@pytest.mark.slow
def test_learn_json_fields():
    code, out, err = run("learn", "--tau", "0.3", "--beta", "0.3", "--episodes", "300", "--seeds", "2",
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


def test_a_refused_scheduler_leaves_no_cache_folder(tmp_path):
    code, _, err = run("study", "--episodes", "5", "--seeds", "1", "--validate", "16", "--out",
                       str(tmp_path / "x.npz"), "--scheduler", "tcp://127.0.0.1:9")  # nothing listens
    assert code == 2 and err.startswith("lagpair: error:") and "scheduler" in err, err
    assert list(tmp_path.iterdir()) == []
