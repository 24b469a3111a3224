"""The run configurations: of a MORL study (paper Sec. 3), :class:`StudyConfig`; of every other subcommand.

Like CleanRL's ``Args`` dataclass, one frozen object is at the same time the
set of defaults, the command line (``lagpair study`` and ``lagpair learn``
build their options and help from its fields) and the saved record of a run:
every results file (:meth:`lagpair.study.result.Study.save`) and every JSON output
carries :meth:`StudyConfig.to_dict`, so nothing downstream falls back to the
module constants of :mod:`lagpair.conventions`.

Two named scales: :meth:`StudyConfig.book` (the defaults: full-length runs,
2 per beta, 10,000 validation flows, about a minute on two cores) and
:meth:`StudyConfig.paper` (Sec. 3: 100 runs per beta, 100,000 validation flows).

The other subcommands' options are small frozen dataclasses of the same kind
(:class:`LyapunovOptions`, :class:`HeuristicsOptions`, :class:`EvaluateOptions`,
:class:`ReproduceOptions`, ...): each field is one option, with its help in the
field's metadata, and :mod:`lagpair.__main__` builds every parser from them.  They
hold the options as typed; the functions they are passed to validate them.
"""
from __future__ import annotations

import dataclasses
import json
import numbers
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from lagpair import conventions as cv
from lagpair._runtime.checks import (MAX_JOBS, MAX_Q0, MIN_FLOWS, SCHEDULE_EXPONENT_RANGE, check_beta, check_count,
                         check_in_range, check_int, check_seed, fail)

if TYPE_CHECKING:
    from lagpair.model.params import ControlParams

__all__ = ["BETAS", "TAU_GRID", "HEURISTIC_TAUS", "EXTENSIONS", "CONFIG_VERSION", "StudyConfig", "SCALES", "SCALE_CHANGES", "LyapunovOptions", "HeuristicsOptions",
           "EvaluateOptions", "LearnOptions", "StudyOptions", "ReproduceOptions", "TaskOptions", "BenchOptions",
           "OutputOptions"]

#: The beta grid: dense between 0.2 and 0.6, around beta_c = f / lambda = 0.5 and where,
#: at tau = 0.3, the best heuristic turns passive (between 0.3 and 0.5).
BETAS = (0.0, 0.1, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0)
#: Decision times of the MORL grid: from near dt (0.01) to beyond 1/lambda (1/1.4 = 0.71).
TAU_GRID = (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 2.0)
#: Decision times of the heuristics file: chapter 4's explorer grid (it holds Fig. 7's 0.01, 0.1, 0.3, 0.5, 1) and 2.
HEURISTIC_TAUS = (0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 2.0)
#: The studies beyond the tau grid that the verdicts of chapters 7-9 and appendix A1 rest on, as named sets of
#: changes to the scale's StudyConfig; each variant of a set is a list of changes that differ in tau alone (one
#: set of tasks, one flow pass).  "replications": the whole protocol at tau = 0.3 again with study seeds 1 to 9
#: (other learning, selection and test flows; with the grid's seed 0, ten), for the spread of the protocol itself.  "open_choices": tau =
#: 0.3 learned again under each other value of the choices the paper leaves open (conventions.py: the state
#: constant c, the initial Q0, the last interval).  "lower_edge": the smallest decision times, down to tau = dt,
#: with 20 runs per beta instead of 100 (tau = 0.01 costs 6 times tau = 0.3 per episode) and tau = 0.05 at the
#: same 20 runs, so that the edge is judged at one protocol.  "observations" (chapter 10): what the agents see,
#: each observation model of conventions.OBSERVATIONS at tau = 0.3, 0.5, 1 and 2, betas 0 and 0.3, 10 runs of
#: 400,000 episodes (800,000 for the 240 states of "prev_action": larger tables settle later, chapter 10),
#: 50,000 selection and 50,000 test flows (half the paper's: learning, not validation, is what the larger tables need), the
#: paper's 16 states at the same protocol for a fair comparison.  "coarse" (chapter 10): the four richer
#: observations again at the protocol of "observations", learned with coarse coding (conventions.CODING) instead
#: of a table.  "budget" (chapter 9): the paper's 16 states at the protocol of "observations" at the other
#: decision times of TAU_GRID (0.05, 0.1, 0.2, 0.7), so that what eight times the paper's learning budget
#: changes is read at every tau of the grid, with observations' "paper" at the other four.
#: "ladder" (chapter 10): the observation of the coming flow, "ahead" (the paper's 16 states of the
#: gradient at the end of the coming interval), at the protocol of "observations", whose "paper" variant is its
#: 16-state learner of the same protocol.
EXTENSIONS = {
    "replications": {f"seed{s}": [{"tau": 0.3, "seed": s}] for s in range(1, 10)},
    "open_choices": {"c2": [{"tau": 0.3, "c": 2.0}], "c3.6": [{"tau": 0.3, "c": 3.6}],
                     "q0_0": [{"tau": 0.3, "q0": 0.0}], "drop": [{"tau": 0.3, "last": "drop"}]},
    "lower_edge": {"runs20": [{"tau": t, "seeds": 20} for t in (0.01, 0.02, 0.05)]},
    "observations": {obs: [{"tau": t, "observation": obs, "betas": (0.0, 0.3), "seeds": 10, "episodes": episodes,
                            "validate": 50_000}
                           for t in (0.3, 0.5, 1.0, 2.0)]
                     for obs, episodes in (("paper", 400_000), ("fine", 400_000), ("vorticity", 400_000),
                                           ("change", 400_000), ("prev_action", 800_000))},
}
EXTENSIONS["budget"] = {"paper": [{**EXTENSIONS["observations"]["paper"][0], "tau": t}
                                   for t in TAU_GRID if t not in (0.3, 0.5, 1.0, 2.0)]}
EXTENSIONS["coarse"] = {obs: [{**c, "coding": "coarse"} for c in EXTENSIONS["observations"][obs]]
                        for obs in ("fine", "vorticity", "change", "prev_action")}
EXTENSIONS["ladder"] = {"ahead": [{**c, "observation": "ahead"} for c in EXTENSIONS["observations"]["paper"]]}
#: How a reader names each open choice of "open_choices" (the value that replaces the paper's default).
OPEN_CHOICE_NAMES = {"c2": "c = 2", "c3.6": "c = 3.6", "q0_0": "Q0 = 0", "drop": "the last interval dropped"}
#: Version of the layout written by :meth:`StudyConfig.to_dict`.
CONFIG_VERSION = 1

# The defaults are those of ControlParams, FlowParams and the learner, read from conventions.py as they do:
# this module imports no kernel (nor numba), so that the command line builds its options and answers --help
# at once; the physical parameters are validated by ControlParams, imported when a StudyConfig is made.


def _option(default, help: str, **extra):  # noqa: A002 - the argparse word
    """A dataclass field with its command-line help in its metadata, and what else the parser needs to know.

    ``extra``: "type" where the default does not tell it (None), "choices", "metavar", "required", and
    "shown", the default as the help states it where its value does not say it ("module budget").
    """
    return field(default=default, metadata={"help": help, **extra})


@dataclass(frozen=True)
class StudyConfig:
    """Everything that defines a MORL study at one tau; validated on construction.

    Fields, with their command-line help (``python -m lagpair study --help``):
    the learning protocol (tau, betas, episodes, seeds, validate, seed, q0,
    schedule_exponent, coding, curve_bin, jobs), then the physical parameters of the
    control problem (f, c, observation, T_max, lam_norm, last, delta0) and of the flow
    (L, tau_f, u_rms, dt).  :meth:`params` turns the physical ones into the
    :class:`~lagpair.model.params.ControlParams` that the kernels read.

    Parameters
    ----------
    tau : float, default 0.3
        Decision time: a new action every tau (a whole multiple of dt).
    betas : tuple of float, default :data:`BETAS`
        Weights beta >= 0 of Eq. (totreward), R_tot = R_lambda + beta R_E, one learner each.
    episodes : int, default 50,000
        Learning episodes per run (E; paper: 50,000).
    seeds : int, default 2
        Independent learning runs per beta (K; paper: 100).
    validate : int, default 10,000
        Validation flows shared by every learned policy and the 81 heuristics (V; paper: 100,000), as many
        selection flows and test flows.
    seed : int, default 0
        Seed of the study: run k learns on the flows of ``learning.run_seed(seed, k)``.
    q0 : float, default 1.0
        Optimistic initial value Q0 of every Q(s, a) (Appendix A).
    schedule_exponent : float, default 0.8
        Exponent gamma of the schedules, Eqs. (alpha), (eps) (not a discount factor).
    coding : {"table", "coarse"}
        How the learner holds Q(s, a) (``conventions.CODING``).
    curve_bin : int, optional
        Width in episodes of the stored learning-curve bins (default episodes // 500, at least 1).
    jobs : int, default -1
        Processes sharing the work (-1: all cores); the numbers do not depend on it.
    f, c, observation, T_max, lam_norm, last, delta0
        The control problem, as in :class:`~lagpair.model.params.ControlParams`.
    L, tau_f, u_rms, dt
        The flow, as in :class:`~lagpair.model.flow.FlowParams`.

    Returns
    -------
    StudyConfig
        A frozen, validated configuration; :meth:`book` and :meth:`paper` are the two named scales,
        :meth:`replace` a validated copy, :meth:`to_dict` the record every result file carries.

    Raises
    ------
    ValueError
        If a field is outside its range or not one of its choices (the message names it).

    Examples
    --------
    >>> import lagpair as lp
    >>> config = lp.StudyConfig(tau=0.3, betas=(0.0, 0.5), episodes=200, seeds=2, validate=256)
    >>> config.params().n_decisions, config.bin_width
    (19, 1)
    >>> lp.StudyConfig.paper().seeds, lp.StudyConfig.paper().validate
    (100, 100000)
    >>> try:
    ...     lp.StudyConfig(episodes=0)
    ... except ValueError as error:
    ...     print(error)
    episodes: must be an integer in [1, 1000000000], got 0
    """

    tau: float = _option(cv.TAU, "decision time tau: a new action every tau (a whole multiple of dt)")
    betas: tuple = _option(BETAS, "weights beta of Eq. (totreward), R_tot = R_lambda + beta R_E, one learner each")
    episodes: int = _option(50_000, "learning episodes per run (E; paper: 50,000)")
    seeds: int = _option(2, "independent learning runs per beta (K; paper: 100)")
    validate: int = _option(10_000, "validation flows shared by every learned policy and the 81 heuristics "
                                    "(V; paper: 100,000)")
    seed: int = _option(0, "seed of the study: run k learns on the flows of learning.run_seed(seed, k), "
                           "validation uses flows 0..V-1 of (seed, 'validation')")
    q0: float = _option(cv.Q0, "optimistic initial value Q0 of every Q(s, a) (Appendix A; chapter 6)")
    schedule_exponent: float = _option(cv.SCHEDULE_EXPONENT, "exponent gamma = 4/5 of the learning-rate and "
                                                          "exploration schedules, Eqs. (alpha), (eps); not a "
                                                          "discount factor (the learning is undiscounted)")
    coding: str = _option(cv.CODING, "how the learner holds Q(s, a) (conventions.CODING): table (the paper's) "
                                     "or coarse (a richer observation: the 16 states' tiling plus the richer "
                                     "states' refinement)", choices=cv.CODINGS)
    curve_bin: int | None = _option(None, "width in episodes of the stored learning-curve bins "
                                          "(auto: episodes // 500, at least 1)", type=int)
    jobs: int = _option(-1, "processes sharing the runs, then the validation chunks (-1: all cores); "
                            "the numbers do not depend on it")
    f: float = _option(cv.F_SWIM, "swimming rate f of Eq. (velocity)")
    c: float = _option(cv.C_STATE, "state discretization constant c (Sec. 2.2)")
    observation: str = _option(cv.OBSERVATION, "what the agents see at a decision (conventions.OBSERVATION): "
                                               "paper (the 16 states), fine (8 x 8 levels), vorticity (16 x 4 "
                                               "levels of omega), prev_action (16 x the previous action: 240), "
                                               "change (16 x the signs of the change of sigma_par, sigma_perp: "
                                               "64)", choices=cv.OBSERVATIONS)
    T_max: float = _option(cv.T_MAX, "episode horizon T_max (a whole multiple of dt)")
    lam_norm: float = _option(cv.LAMBDA_NORM, "the fixed normalization lambda of r_E, Eq. (rE)")
    last: str = _option(cv.LAST_INTERVAL, "the last decision interval when tau does not divide T_max: "
                                       f"{' or '.join(cv.LAST_INTERVAL_CHOICES)} (conventions.LAST_INTERVAL)")
    delta0: float = _option(cv.DELTA0, "initial separation of the two-particle model (conventions.DELTA0)")
    L: float = _option(cv.L_FLOW, "periodicity L of the flow")
    tau_f: float = _option(cv.TAU_F, "correlation time tau_f of the flow amplitudes, Eq. (Amplitudes)")
    u_rms: float = _option(cv.U_RMS, "rms of each velocity component")
    dt: float = _option(cv.DT, "time step dt of the flow and of the integrator")

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "betas", _betas(self.betas))
        set_(self, "episodes", check_count("episodes", self.episodes))
        set_(self, "seeds", check_count("seeds", self.seeds))
        set_(self, "validate", check_count("validate", self.validate, MIN_FLOWS))
        set_(self, "seed", check_seed("seed", self.seed))
        set_(self, "q0", check_in_range("q0", self.q0, -MAX_Q0, MAX_Q0))
        set_(self, "schedule_exponent", check_in_range("schedule_exponent", self.schedule_exponent,
                                                       *SCHEDULE_EXPONENT_RANGE))
        if self.curve_bin is not None:
            set_(self, "curve_bin", check_int("curve_bin", self.curve_bin, 1, self.episodes))
        jobs = check_int("jobs", self.jobs, -1, MAX_JOBS)
        if jobs == 0:
            fail("jobs", f"must be -1 (all cores) or an integer in [1, {MAX_JOBS}]", 0)
        set_(self, "jobs", jobs)
        if not isinstance(self.last, str):
            fail("last", f"must be one of {', '.join(cv.LAST_INTERVAL_CHOICES)}", self.last)
        cv.observation_code(self.observation)
        cv.check_coding(self.coding, self.observation)
        params = self.params()  # validates the physical parameters (same messages as ControlParams, FlowParams)
        for name in ("tau", "f", "c", "T_max", "lam_norm", "delta0"):
            set_(self, name, getattr(params, name))
        for name in ("L", "tau_f", "u_rms", "dt"):
            set_(self, name, getattr(params.flow, name))

    # -- what the kernels read ---------------------------------------------
    def params(self) -> ControlParams:
        """The :class:`~lagpair.model.params.ControlParams` of this study (validated)."""
        from lagpair.model.flow import FlowParams
        from lagpair.model.params import ControlParams

        flow = FlowParams(L=self.L, tau_f=self.tau_f, u_rms=self.u_rms, dt=self.dt)
        return ControlParams(tau=self.tau, f=self.f, c=self.c, T_max=self.T_max, lam_norm=self.lam_norm,
                             last=self.last, delta0=self.delta0, observation=self.observation, flow=flow)

    @property
    def bin_width(self) -> int:
        """``curve_bin``, or its default episodes // 500 (at least 1)."""
        return max(1, self.episodes // 500) if self.curve_bin is None else self.curve_bin

    def replace(self, **changes) -> "StudyConfig":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # -- named scales ---------------------------------------------------------
    @classmethod
    def book(cls, **changes) -> "StudyConfig":
        """The book's scale (chapter 7), the defaults: 2 full-length runs per beta, 10,000 validation flows."""
        return cls(**{**SCALE_CHANGES["book"], **changes})

    @classmethod
    def paper(cls, **changes) -> "StudyConfig":
        """The paper's scale (Sec. 3): 100 runs of 50,000 episodes per beta, 100,000 validation flows."""
        return cls(**{**SCALE_CHANGES["paper"], **changes})

    # -- the saved record -----------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready dict of every field, tagged with ``"version"`` (:data:`CONFIG_VERSION`)."""
        out = {"version": CONFIG_VERSION}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "StudyConfig":
        """The configuration written by :meth:`to_dict` (fields missing from ``data`` take their defaults)."""
        if not isinstance(data, dict):
            fail("config", "must be a dict of study fields", type(data).__name__)
        data = dict(data)
        version = data.pop("version", None)
        if version != CONFIG_VERSION:
            fail("config version", f"must be {CONFIG_VERSION}", version)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            fail("config fields", f"must be among {sorted(names)} (unknown config fields {unknown})", unknown)
        if "betas" in data:
            data["betas"] = tuple(data["betas"])
        return cls(**data)

    def to_json(self) -> str:
        """:meth:`to_dict` as one line of JSON."""
        return json.dumps(self.to_dict(), allow_nan=False)


def _betas(betas) -> tuple:
    """``betas`` (one number or a list) as a tuple of weights, each checked by :func:`check_beta`."""
    allowed = "must be a number or a non-empty list of numbers in [0, 1e+06]"
    if isinstance(betas, numbers.Real) and not isinstance(betas, bool):
        betas = (betas,)
    if isinstance(betas, (str, bytes, dict, set)) or not hasattr(betas, "__iter__"):
        fail("betas", allowed, betas)
    betas = tuple(betas)
    if not betas:
        fail("betas", allowed, [])
    return tuple(check_beta("beta", b) for b in betas)


#: What each named scale changes in the defaults (the command line shows them without making a StudyConfig).
SCALE_CHANGES = {"book": {}, "paper": {"episodes": 50_000, "seeds": 100, "validate": 100_000}}
#: The named scales of ``lagpair study --scale``.
SCALES = {"book": StudyConfig.book, "paper": StudyConfig.paper}


# ---------------------------------------------------------------------------
# the options of the other subcommands (``python -m lagpair <subcommand> --help``)
# ---------------------------------------------------------------------------

#: Validation flows of ``lagpair evaluate`` and ``lagpair heuristics`` by default.
CLI_FLOWS = 20_000


@dataclass(frozen=True)
class LyapunovOptions:
    """``lagpair lyapunov``: the arguments of :func:`lagpair.chaos.lyapunov.lyapunov_estimate`."""

    method: str = _option("tangent", "tangent dynamics (Benettin) or a renormalized pair of tracers",
                          choices=("tangent", "pair"))
    time: float | None = _option(None, "length of each trajectory", type=float, shown="module budget")
    samples: int | None = _option(None, "number of independent trajectories (>= 2)", type=int,
                                  shown="module budget")
    seed: int = _option(0, "seed of the flows")


@dataclass(frozen=True)
class HeuristicsOptions:
    """``lagpair heuristics``: the arguments of :func:`lagpair.control.heuristics.heuristics_summary`."""

    tau: float = _option(cv.TAU, "decision time tau (a whole multiple of dt)")
    episodes: int = _option(CLI_FLOWS, "number of validation flows (>= 2)")
    seed: int = _option(0, "seed of the validation flows")
    model: str = _option("linear", "the linear model or the two-particle model", choices=("linear", "pair"))


@dataclass(frozen=True)
class EvaluateOptions:
    """``lagpair evaluate``: one policy table, evaluated with naive and passive on the same flows."""

    tau: float = _option(cv.TAU, "decision time tau (a whole multiple of dt)")
    policy: str = _option("naive", "naive, passive, or a JSON file with 16 action indices")
    episodes: int = _option(CLI_FLOWS, "number of validation flows (>= 2)")
    seed: int = _option(0, "seed of the validation flows")
    beta: float = _option(0.0, "scalarization weight for R_tot (0 to 1e6)")
    model: str = _option("linear", "the linear model or the two-particle model", choices=("linear", "pair"))
    observation: str = _option(cv.OBSERVATION, "what the agents see, as in learn --observation: the policy file "
                                               "holds one action per state of it (16, 64 or 240)",
                               choices=cv.OBSERVATIONS)
    coding: str = _option(cv.CODING, "how the learner of the policy held Q(s, a), as in learn --coding (coarse "
                                     "needs a richer observation); the greedy table acts the same either way",
                          choices=cv.CODINGS)


@dataclass(frozen=True)
class LearnOptions:
    """``lagpair learn``: the one beta of its runs (the other options are :class:`StudyConfig`'s)."""

    beta: float = _option(0.0, "the weight beta of Eq. (totreward)", shown="0")


@dataclass(frozen=True)
class StudyOptions:
    """``lagpair study``: the scale and the file (the other options are :class:`StudyConfig`'s and :class:`TaskOptions`)."""

    scale: str = _option("book", "named scale whose fields the other options change", choices=tuple(SCALE_CHANGES))
    out: str | None = _option(None, "the .npz file to write, e.g. results/morl_tau0.3.npz", type=str, required=True)


@dataclass(frozen=True)
class ReproduceOptions:
    """``lagpair reproduce``: the arguments of :func:`lagpair.study.reproduce.reproduce` (with :class:`TaskOptions`)."""

    scale: str = _option("book", "book (about a minute on two cores) or paper (the paper's protocol at every tau: "
                                 "17.5 to 26.6 minutes on two cores, measured where lagpair bench gives 44 to "
                                 "111 us per learning episode)", choices=tuple(SCALE_CHANGES))
    out: str | None = _option(None, "folder of the files", type=str, shown="book/data/SCALE")
    jobs: int = _option(-1, "local processes (-1: all cores)")
    extension: str | None = _option(None, "instead of the tau grid, one set of studies beyond it "
                                          "(config.EXTENSIONS), written to OUT/EXTENSION/", type=str,
                                    choices=tuple(EXTENSIONS))
    variant: str | None = _option(None, "with --extension: only these variants of the set, comma-separated "
                                        "(default: all)", type=str)


@dataclass(frozen=True)
class TaskOptions:
    """Where a resumable run (``study``, ``reproduce``) keeps its finished tasks and where it runs them."""

    cache: str | None = _option(None, "folder of the finished tasks, reused by a run started again", type=str)
    scheduler: str | None = _option(None, "address of a Dask scheduler (tcp://host:8786) to run the tasks on",
                                    type=str, metavar="ADDRESS", shown="local")
    progress: bool = _option(False, "progress bars on stderr")


@dataclass(frozen=True)
class BenchOptions:
    """``lagpair bench``: the arguments of :func:`lagpair.study.bench.run_benchmarks`."""

    quick: bool = _option(False, "a short run (a smoke test, not a measurement)")


@dataclass(frozen=True)
class OutputOptions:
    """What every subcommand prints: a readable summary, or one JSON object; with or without wall times."""

    json: bool = _option(False, "print one JSON object")
    no_timings: bool = _option(False, 'leave out the wall times ("timings"): the same command then gives the same '
                                      'bytes')

