"""The command line: ``python -m lagpair {lyapunov,heuristics,evaluate,learn,study,reproduce,bench} ...``.

Each subcommand calls one function of the package and prints either one JSON
object (``--json``) or a readable summary.  Every option is a field of a
dataclass of :mod:`lagpair.study.config`, with its help: those of ``learn`` and
``study`` are :class:`lagpair.study.config.StudyConfig`'s, so the command line, the
defaults and the saved record of a run are one object; the other subcommands
have theirs (:class:`~lagpair.study.config.EvaluateOptions`, ...).  Bad input -- from argparse or from the package's validation
layer (a ValueError) -- prints one line
``lagpair: error: <parameter>: <what is allowed>, got <value>`` on stderr and
exits with status 2; the parameter is named by its option where it has one, and an option that makes
another one left at its default wrong is the one named (``--dt 4.9e-324`` breaks tau = 0.3: ``--dt``).
Every option is checked before anything is computed (``main(argv, compute=False)`` stops there); a token
that is a number (``-1e9``, ``-1e-320``, ``-inf``) is always a value, never an option.
Ctrl-C (SIGINT) and SIGTERM end with one line and status 130 or 143; a results
file is written atomically at the end, so an interrupted run leaves any earlier
file at ``--out`` as it was.  Wall times go under one key, "timings", which
``--no-timings`` leaves out: then the same command prints the same bytes.
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import json
import math
import os
import re
import signal
import sys
import time

from lagpair.study.config import (SCALE_CHANGES, SCALES, BenchOptions, EvaluateOptions, HeuristicsOptions, LearnOptions,
                     LyapunovOptions, OutputOptions, ReproduceOptions, StudyConfig, StudyOptions, TaskOptions)
from lagpair._runtime.checks import MIN_FLOWS, DomainError, check_beta, check_count, fail

EXIT_USAGE = 2
#: Exit statuses of an interrupted run: 128 + the signal number, as a shell reports it.
EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}
# The subcommands import the package lazily: ``--help`` and bad input answer at once, without loading numba
# (lagpair.study.config and lagpair._runtime.checks import no kernel; tests/test_imports.py checks it).


def _is_number(text: str) -> bool:
    """Whether ``text`` is a number in any syntax the numeric options read (-1e9, -4.9e-324, -inf, nan, -1_000)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message in the package's format and exit status 2.

    A token that is a number is a value, never an option: argparse alone takes ``-1e9``, ``-1e-320`` or
    ``-inf`` for an unknown option (its negative-number pattern knows only ``-1`` and ``-.5``), so that
    ``--q0 -1e9`` would lack its value.  No option of lagpair looks like a number.
    """

    def error(self, message):  # noqa: D401 - argparse API
        raise _UsageError(_usage_message(message))

    def _parse_optional(self, arg_string):
        if arg_string.startswith("-") and _is_number(arg_string):
            return None
        return super()._parse_optional(arg_string)


class _UsageError(Exception):
    pass


class _Signalled(Exception):
    def __init__(self, signum):
        self.signum = signum


_ARGPARSE_FORMS = [
    (re.compile(r"argument (?P<p>[^:]+): invalid choice: (?P<v>'.*?') \(choose from (?P<c>.*)\)"),
     lambda m: f"{m['p']}: must be one of {m['c'].replace(chr(39), '')}, got {m['v']}"),
    (re.compile(r"argument (?P<p>[^:]+): expected (?P<n>.*) arguments?"),
     lambda m: f"{m['p']}: must be followed by {m['n']} value(s), got none"),
    (re.compile(r"argument (?P<p>[^:]+): (?P<rest>.*)"), lambda m: f"{m['p']}: {m['rest']}"),
    (re.compile(r"the following arguments are required: (?P<p>.*)"),
     lambda m: f"{m['p']}: required, got nothing"),
    (re.compile(r"unrecognized arguments: (?P<v>.*)"),
     lambda m: f"arguments: must be options of this subcommand (see --help), got {m['v']!r}"),
]


def _usage_message(message: str) -> str:
    """argparse's message in the one format ``<parameter>: <what is allowed>, got <value>``."""
    for pattern, form in _ARGPARSE_FORMS:
        m = pattern.fullmatch(message)
        if m:
            return form(m)
    return f"arguments: {message}"


def _number(text: str) -> float:
    """The type of the real options: any float syntax (the validation layer judges the value)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None


def _integer(text: str) -> int:
    """The type of the integer options: digits only (no 1e3, no 2.0)."""
    try:
        return int(text)
    except ValueError:
        if text.strip().lstrip("+-").isdigit():  # Python reads at most 4300 digits
            raise argparse.ArgumentTypeError(f"must be an integer of at most 4300 digits, got {text[:20]}...") from None
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None


def _finite_json(value):
    """``value`` with every float finite, else DomainError (a guard: sizes and bounds keep results finite)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise DomainError("result", "must be finite (a size or a parameter at the edge of its domain)", value)
    if isinstance(value, dict):
        for v in value.values():
            _finite_json(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            _finite_json(v)
    return value


def _timings(out: dict, args) -> dict:
    if getattr(args, "no_timings", None):
        out.pop("timings", None)
    return out


def _check_lyapunov(args) -> None:
    """The options of ``lyapunov`` checked as :func:`lagpair.chaos.lyapunov.lyapunov_samples` checks them."""
    from lagpair import conventions as cv
    from lagpair._runtime.checks import check_memory, check_multiple, check_seed

    o = _options(args, LyapunovOptions)
    if o.time is not None:
        check_multiple("time", o.time, cv.DT)
    if o.samples is not None:
        check_count("samples", o.samples, MIN_FLOWS)
        check_memory("samples", o.samples, 16, split="fewer samples")
    check_seed("seed", o.seed)


def _lyapunov(args):
    from lagpair.chaos.lyapunov import lyapunov_estimate

    o = _options(args, LyapunovOptions)
    out = lyapunov_estimate(method=o.method, time=o.time, samples=o.samples, seed=o.seed)
    text = (f"lambda = {out['lambda']:.4f} +- {out['stderr']:.4f} "
            f"({out['method']} method, {out['samples']} samples of time {out['time']:g}, dt = {out['dt']:g}, seed {out['seed']})")
    return out, text


def _check_heuristics(args) -> None:
    """The options of ``heuristics`` checked as :func:`lagpair.control.heuristics.heuristics_summary` checks them."""
    from lagpair._runtime.checks import check_seed
    from lagpair.model.params import ControlParams

    o = _options(args, HeuristicsOptions)
    ControlParams(tau=o.tau)
    check_count("episodes", o.episodes, MIN_FLOWS)
    check_seed("seed", o.seed)


def _heuristics(args):
    from lagpair.control.heuristics import heuristics_summary

    o = _options(args, HeuristicsOptions)
    out = heuristics_summary(tau=o.tau, episodes=o.episodes, seed=o.seed, model=o.model)
    lines = [f"81 heuristics at tau = {o.tau:g} on {o.episodes} flows ({o.model} model, seed {o.seed})",
             "policy        <R_lambda>            <R_E>"]
    for name in ("naive", "passive"):
        d = out[name]
        lines.append(f"{name:<12}  {d['R_lambda']:+.4f} +- {d['R_lambda_stderr']:.4f}   {d['R_E']:+.4f}")
    lines.append("Pareto front:")
    for i in out["pareto"]:
        d = out["policies"][i]
        lines.append(f"{str(tuple(d['policy'])):<12}  {d['R_lambda']:+.4f} +- {d['R_lambda_stderr']:.4f}   {d['R_E']:+.4f}")
    return out, "\n".join(lines)


def _evaluate_inputs(args):
    """The options of ``evaluate``, checked: (options, the policy table, its ControlParams).

    The table has one action per state of ``--observation`` (16 for the paper's, 64 or 240 for a richer one,
    as ``learn --observation`` prints it); naive and passive are the 16-state tables.  ``--coding`` is the way
    the table's learner held Q(s, a), checked against the observation as ``learn`` checks it.
    """
    from lagpair import conventions as cv
    from lagpair._runtime.checks import check_seed
    from lagpair.control import policies
    from lagpair.model.params import ControlParams
    from lagpair.extensions.observations import lift

    o = _options(args, EvaluateOptions)
    cv.check_coding(o.coding, o.observation)
    params = ControlParams(tau=o.tau, observation=o.observation)
    check_count("--episodes", o.episodes, MIN_FLOWS)
    check_seed("seed", o.seed)
    check_beta("--beta", o.beta)
    if o.model == "pair" and o.observation != "paper":
        fail("observation", "must be paper with --model pair (the two-particle model sees the paper's 16 states)",
             o.observation)
    if o.policy in ("naive", "passive"):
        return o, lift(getattr(policies, o.policy)(), o.observation), params
    try:
        table = policies.load_policy(o.policy, n_states=params.n_states)
    except ValueError as err:
        raise DomainError("--policy", f"must be naive, passive or a JSON file of {params.n_states} actions, one "
                                      f"per state of --observation {o.observation} ({err})", o.policy) from None
    return o, table, params


def _evaluate(args):
    import numpy as np

    from lagpair.control import policies
    from lagpair.extensions import evaluate
    from lagpair.extensions.observations import lift

    o, table, params = _evaluate_inputs(args)
    start = time.perf_counter()
    baselines = lift(np.vstack([policies.naive(), policies.passive()]), o.observation)
    ev = evaluate(np.vstack([table, baselines]), params, n_flows=o.episodes, seed=o.seed, model=o.model)
    out = {"tau": params.tau, "episodes": o.episodes, "seed": o.seed, "model": o.model,
           "observation": o.observation, "coding": o.coding, "beta": o.beta, "policy": table.tolist(),
           **ev.summary(0, beta=o.beta)}
    for j, name in ((1, "naive"), (2, "passive")):
        diff, se = ev.paired_difference(0, j, beta=o.beta)
        out[f"minus_{name}"] = {"R_tot": diff, "R_tot_stderr": se}
    out = _timings({**out, "timings": {"elapsed_s": time.perf_counter() - start}}, args)
    text = (f"<R_lambda> = {out['R_lambda']:+.4f} +- {out['R_lambda_stderr']:.4f}, <R_E> = {out['R_E']:+.4f} +- "
            f"{out['R_E_stderr']:.4f}, <R_tot>(beta={o.beta:g}) = {out['R_tot']:+.4f} +- {out['R_tot_stderr']:.4f} "
            f"(tau = {params.tau:g}, {o.episodes} flows, {o.model} model, {o.observation} observation, "
            f"seed {o.seed})")
    return out, text


def _changes(args, cls, skip=()) -> dict:
    """The fields of the dataclass ``cls`` given on the command line (options left out are None)."""
    return {f.name: getattr(args, f.name) for f in dataclasses.fields(cls)
            if f.name not in skip and getattr(args, f.name, None) is not None}


def _options(args, cls):
    """The options of dataclass ``cls``: the fields given on the command line, the defaults for the others."""
    return cls(**_changes(args, cls))


def _shown(value) -> str:
    if value is None:
        return "auto"
    return " ".join(f"{v:g}" for v in value) if isinstance(value, tuple) else str(value)


_OPTION_TYPES = {float: _number, int: _integer}


def _add_options(parser, cls, skip=(), shown=None, scales: bool = False):
    """One option per field of the dataclass ``cls`` (``--T-max`` for T_max), with the field's help and default.

    Every option defaults to None, so that :func:`_options` knows what was given; a bool field is a switch.
    The field's metadata (``config._option``) gives the help, and where needed the type, the choices, the
    metavar, "required" and the default as shown; ``shown`` overrides the last per field.  With ``scales``
    (StudyConfig), the defaults are those of the book scale, and the paper's where it differs.
    """
    shown = shown or {}
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        meta, option = f.metadata, "--" + f.name.replace("_", "-")
        default = SCALE_CHANGES["book"].get(f.name, f.default) if scales else f.default
        kind = meta.get("type", type(default))
        if kind is bool:
            parser.add_argument(option, dest=f.name, action="store_true", default=None,
                                help=meta["help"].replace("%", "%%"))
            continue
        extra = {"nargs": "+", "type": _number} if kind is tuple else {"type": _OPTION_TYPES.get(kind, kind)}
        if "choices" in meta:
            extra["choices"] = meta["choices"]
        else:
            extra["metavar"] = meta.get("metavar", f.name.upper())
        if meta.get("required"):
            extra["required"] = True
            text = meta["help"]
        else:
            text = shown.get(f.name, meta.get("shown", _shown(default)))
            paper = SCALE_CHANGES["paper"].get(f.name, default)
            if scales and paper != default:
                text = f"{text}; --scale paper: {_shown(paper)}"
            text = f"{meta['help']} (default: {text})"
        parser.add_argument(option, dest=f.name, default=None, help=text.replace("%", "%%"), **extra)


def _check_learn(args) -> None:
    """The options of ``learn``: its StudyConfig (one beta), and its arrays within memory."""
    from lagpair.study.protocol import check_study_memory

    beta = _options(args, LearnOptions).beta
    check_study_memory(StudyConfig(**_changes(args, StudyConfig), betas=(beta,)))


def _learn(args):
    from lagpair.study.protocol import learn_study

    beta = _options(args, LearnOptions).beta
    start = time.perf_counter()
    st = learn_study(StudyConfig(**_changes(args, StudyConfig), betas=(beta,)))
    out = _timings(_learn_output(st, elapsed=time.perf_counter() - start), args)
    b, n = out["best"], out["naive"]
    text = (f"best learned policy at tau = {out['tau']:g}, beta = {out['beta']:g} ({out['seeds']} runs of "
            f"{out['episodes']} episodes, validated on {out['validate']} flows): <R_tot> = {b['R_tot']:+.4f} +- "
            f"{b['R_tot_stderr']:.4f}; naive {n['R_tot']:+.4f} +- {n['R_tot_stderr']:.4f}; policy {b['policy']}")
    return out, text


def _learn_output(st, elapsed: float) -> dict:
    """The JSON of ``learn`` from its one-beta Study: the configuration, "best" (the best learned policy:
    "policy", "R_lambda", "R_E", "R_tot" with stderrs, "run", "run_seed"), "runs" (every run's figures on
    the test flows, and its "selection_R_tot" with stderr on the selection flows that chose the best), "naive",
    "passive" (on the same test flows), "best_heuristic" (chosen on the selection flows), the paired
    differences "best_minus_naive", "best_minus_passive", "best_minus_best_heuristic", "selection_bias", and
    under "timings" the wall times "learning_s", "validation_s", "elapsed_s"."""
    from lagpair.control.learning import run_seed

    summary = st.summary()["betas"][0]
    runs = [{"run": k, "run_seed": run_seed(st.seed, k), "policy": st.policies[k, 0].tolist(), **st.run_figures(k, 0),
             "selection_R_tot": float(st.selection.R_tot[k, 0]),
             "selection_R_tot_stderr": float(st.selection.R_tot_stderr[k, 0]),
             "training_R_tot_last10pct": float(st.training_tail[k, 0])}  # the run while learning (exploring)
            for k in range(st.seeds)]
    return {"config": st.config.to_dict(), "tau": st.tau, "beta": st.config.betas[0], "episodes": st.episodes,
            "seeds": st.seeds, "validate": st.validate, "seed": st.seed, "q0": st.q0,
            "gamma": st.config.schedule_exponent, "best": summary["best"], "runs": runs,
            **{key: summary[key] for key in ("naive", "passive", "best_heuristic", "best_minus_naive",
                                             "best_minus_passive", "best_minus_best_heuristic", "selection_bias")},
            "timings": {"learning_s": st.timings["learning_s"], "validation_s": st.timings["validation_s"],
                        "elapsed_s": elapsed}}


def _command(argv=None) -> str:
    return "python -m lagpair " + " ".join(sys.argv[1:] if argv is None else argv)


def _study_inputs(args):
    """The options of ``study``, checked before any computation: (its StudyConfig, the --out path, the cache)."""
    from pathlib import Path

    from lagpair._runtime.fileio import check_output_path
    from lagpair.study.protocol import check_study_memory

    o, tasks = _options(args, StudyOptions), _options(args, TaskOptions)
    config = SCALES[o.scale](**_changes(args, StudyConfig))
    path = check_output_path("--out", o.out, ".npz")
    check_study_memory(config)
    cache = Path(tasks.cache) if tasks.cache else path.with_suffix(".tasks")
    _check_folder_names(cache, "--cache" if tasks.cache else "--out", path)
    if cache.resolve() == path.resolve() or path.resolve().is_relative_to(cache.resolve()):
        fail("--cache", "must be a folder apart from the --out file (the study's tasks are kept there)", str(cache))
    return config, path, cache


def _check_folder_names(cache, option: str, out) -> None:
    """Refuse a task folder whose name the file system would refuse for its length, naming ``option``: --cache,
    or --out when the folder is named after the --out file (OUT with .tasks for .npz)."""
    name_max = 255
    for folder in cache.absolute().parents:
        try:
            name_max = int(os.pathconf(folder, "PC_NAME_MAX"))
            break
        except (OSError, ValueError):
            continue
    for part in cache.absolute().parts:
        size = len(os.fsencode(part))
        if size <= name_max:
            continue
        if option == "--out":
            fail("--out", f"must have a file name of at most {name_max - 2} bytes: the study keeps its tasks in a "
                          f"folder named after it (.tasks for .npz), whose {size}-byte name is too long for this "
                          f"file system ({name_max} bytes at most; or give --cache)", str(out))
        fail("--cache", f"must have folder names of at most {name_max} bytes (this file system's limit; one "
                        f"has {size})", str(cache))


def _study(args):
    tasks = _options(args, TaskOptions)
    config, path, cache = _study_inputs(args)  # before any computation
    from lagpair.study.protocol import run_study

    st = run_study(config, cache=cache, scheduler=tasks.scheduler, progress=tasks.progress, command=_command())
    st.save(path, timings=not _options(args, OutputOptions).no_timings)
    out = _timings({"out": str(path), "timings": st.timings}, args)
    return out, json.dumps(out, allow_nan=False)


def _reproduce(args):
    from lagpair.study.reproduce import reproduce, reproduce_extension

    o, tasks = _options(args, ReproduceOptions), _options(args, TaskOptions)
    # --no-timings: files of the same bytes on every run (the wall times, the date and the machine's speed are
    # in the cache's run log only, and the speed is not measured)
    timed = not _options(args, OutputOptions).no_timings
    common = dict(out=o.out, cache=tasks.cache, jobs=o.jobs, scheduler=tasks.scheduler, progress=tasks.progress,
                  command=_command(), measure_speed=timed, timings=timed)
    if o.variant is not None and o.extension is None:
        raise ValueError("--variant: needs --extension (a set of studies whose variants it names)")
    if o.extension is not None:
        chosen = None if o.variant is None else [v.strip() for v in o.variant.split(",")]
        out = reproduce_extension(o.extension, o.scale, variants=chosen, **common)
    else:
        out = reproduce(o.scale, **common)
    out = _timings(out, args)
    return out, "\n".join(["wrote " + f for f in out["files"]] + [json.dumps(out.get("timings", {}))])


def _bench(args):
    try:
        from lagpair.study import bench
    except ModuleNotFoundError as err:
        if err.name != f"{__package__}.bench":
            raise
        raise ValueError("bench: lagpair.study.bench is not available in this installation") from None
    out = bench.run_benchmarks(quick=_options(args, BenchOptions).quick)
    return out, "\n".join(f"{key}: {value}" for key, value in out.items())


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m lagpair", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("lyapunov", help="Lyapunov exponent of the uncontrolled flow")
    _add_options(p, LyapunovOptions)
    p.set_defaults(run=_lyapunov, check=_check_lyapunov)

    p = sub.add_parser("heuristics", help="the 81 reduced heuristics, naive and passive, and their Pareto front")
    _add_options(p, HeuristicsOptions)
    p.set_defaults(run=_heuristics, check=_check_heuristics, aliases={"n_flows": "--episodes"})

    p = sub.add_parser("evaluate", help="evaluate one policy table (with naive and passive on the same flows)")
    _add_options(p, EvaluateOptions)
    p.set_defaults(run=_evaluate, check=_evaluate_inputs, aliases={"n_flows": "--episodes"})

    p = sub.add_parser("learn", help="Q-learning runs at one beta, validated against naive and passive")
    _add_options(p, LearnOptions)
    _add_options(p, StudyConfig, skip=("betas",))
    p.set_defaults(run=_learn, check=_check_learn)

    p = sub.add_parser("study", help="Sec. 3's protocol over a beta grid; writes the study file the book loads",
                       description="Run the learning protocol (runs x betas, validation with the 81 heuristics) "
                                   "and save the Study (.npz with its configuration); prints one JSON line "
                                   "with the output path and the timings.")
    _add_options(p, StudyOptions)
    _add_options(p, TaskOptions, shown={"cache": "OUT with .tasks for .npz"})
    _add_options(p, StudyConfig, scales=True)
    p.set_defaults(run=_study, check=_study_inputs, aliases={"beta": "--betas", "path": "--out"})

    p = sub.add_parser("reproduce", help="every study the chapters load (MORL over the tau grid, the heuristics)",
                       description="Run the MORL protocol at every tau of lagpair.study.reproduce.TAU_GRID and the 81 "
                                   "heuristics at every tau of chapter 4, and write the files the chapters read. "
                                   "Resumable: run the same command again after an interruption.")
    _add_options(p, ReproduceOptions)
    _add_options(p, TaskOptions, shown={"cache": "results/cache/SCALE"})
    p.set_defaults(run=_reproduce)

    p = sub.add_parser("bench", help="speed of the kernels against the frozen baseline and the NumPy reference")
    _add_options(p, BenchOptions)
    p.set_defaults(run=_bench)

    for name, p in sub.choices.items():
        # --no-timings where the output holds wall times
        _add_options(p, OutputOptions, skip=() if name in ("evaluate", "learn", "study", "reproduce") else ("no_timings",))
    return parser


def _subparser(parser, args):
    return parser._subparsers._group_actions[0].choices.get(getattr(args, "command", None)) if args else None


def _option_of(parser, args, parameter: str):
    """The option (``--tau``) and the dest (``tau``) of a parameter of the package, or (None, None)."""
    sub = _subparser(parser, args)
    if sub is None:
        return None, None
    options = {a.dest: a.option_strings[0] for a in sub._actions if a.option_strings}
    options.update(getattr(args, "aliases", {}))
    option = options.get(parameter)
    dest = next((a.dest for a in sub._actions if option in a.option_strings), None)
    return option, dest


def _option_name(parser, args, err: DomainError) -> str:
    """The message of ``err`` with its parameter named as the option the user typed, where there is one."""
    message = " ".join(str(err).split())
    option, _ = _option_of(parser, args, err.parameter)
    if option and message.startswith(err.parameter + ":"):
        return option + message[len(err.parameter):]
    return message


def _culprit(parser, args, err: DomainError):
    """The option given on the command line that made an option left at its default wrong, or None.

    Some bounds tie options together: tau and T_max are whole multiples of dt (at most 10^8 of them), the
    strain rate 2 pi u_rms dt / L and f dt are bounded, delta0 is a fraction of L.  When the parameter that
    fails was not given (``--dt 4.9e-324`` fails tau = 0.3), the culprit is the first given option without
    which the options pass.
    """
    option, dest = _option_of(parser, args, err.parameter)
    if option is None or getattr(args, dest, None) is not None:
        return None
    sub = _subparser(parser, args)
    for action in sub._actions:
        if not action.option_strings or getattr(args, action.dest, None) is None or action.dest == dest:
            continue
        without = argparse.Namespace(**{**vars(args), action.dest: None})
        try:
            args.check(without)
        except ValueError:
            continue
        value = getattr(args, action.dest)
        return DomainError(action.option_strings[0], f"must agree with {option} at its default ("
                                                     f"{_option_name(parser, args, err)})",
                           list(value) if isinstance(value, tuple) else value)
    return None


def _on_signal(signum, frame):
    raise _Signalled(signum)


def main(argv=None, *, compute: bool = True) -> int:
    """Run ``python -m lagpair`` with the arguments ``argv`` (default: the command line's); the exit status.

    With ``compute=False``, only parse and check the options (every check the subcommand makes before it
    computes anything), print nothing on success and return 0: bad input answers as it would otherwise.
    Standard error closed (``2>&-``) or refusing writes (``2>/dev/full``) drops the progress bars and
    messages, never the run or its result.
    """
    _open_standard_error()
    stderr = sys.stderr
    sys.stderr = _Refusing(stderr)
    try:
        return _main(argv, compute)
    finally:
        sys.stderr = stderr


class _Refusing:
    """A stream (standard error) whose writes the system may refuse: what it refuses is dropped."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text):
        try:
            return self._stream.write(text)
        except OSError:
            return len(text)

    def flush(self):
        try:
            self._stream.flush()
        except OSError:
            pass

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _main(argv, compute: bool) -> int:
    parser = build_parser()
    args = None
    previous = signal.signal(signal.SIGTERM, _on_signal)
    if hasattr(signal, "SIGXFSZ"):  # a file-size limit: the write fails (EFBIG, one line) instead of a core dump
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    try:
        args = parser.parse_args(argv)
        try:
            if getattr(args, "check", None) is not None:
                args.check(args)
        except DomainError as err:
            raise _culprit(parser, args, err) or err from None
        if not compute:
            return 0
        out, text = args.run(args)
        printed = json.dumps(_finite_json(out), allow_nan=False) if args.json else text
    except _UsageError as err:
        return _error(str(err))
    except DomainError as err:
        return _error(_option_name(parser, args, err))
    except ValueError as err:
        return _error(" ".join(str(err).split()))
    except KeyboardInterrupt:
        return _interrupted(signal.SIGINT)
    except _Signalled as sig:
        return _interrupted(sig.signum)
    finally:
        signal.signal(signal.SIGTERM, previous)
    try:
        print(printed)
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into `head`: not an error of ours
        sys.stderr.close()
    except OSError as err:  # e.g. > /dev/full: one line, and nothing more at exit
        _discard_stdout()
        return _error(f"output: must be writable (standard output refused it: {err.strerror or err}), got "
                      f"{len(printed) + 1} bytes")
    return 0


def _open_standard_error() -> None:
    """With standard error closed (``2>&-``), point it at /dev/null: progress bars and messages are then dropped
    instead of failing the run, and no file the run opens takes its descriptor 2."""
    if sys.stderr is not None:
        return
    try:
        os.fstat(2)
    except OSError:
        try:
            fd = os.open(os.devnull, os.O_WRONLY)
        except OSError:
            return
        if fd != 2:
            os.dup2(fd, 2)
            os.close(fd)
    sys.stderr = open(2, "w", closefd=False)  # noqa: SIM115 - the process's standard error, never closed


def _discard_stdout() -> None:
    """Point standard output at /dev/null, so that the interpreter's flush at exit does not fail a second time."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        pass


def _error(message: str) -> int:
    print(f"lagpair: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def _interrupted(signum) -> int:
    name = signal.Signals(signum).name
    print(f"lagpair: interrupted by {name}: stopped, nothing half-written (an earlier --out file is untouched)",
          file=sys.stderr)
    return EXIT_SIGNAL.get(signum, 128 + int(signum))


if __name__ == "__main__":
    sys.exit(main())
