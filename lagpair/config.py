"""The one run configuration of a MORL study (paper Sec. 3): :class:`StudyConfig`.

Like CleanRL's ``Args`` dataclass, one frozen object is at the same time the
set of defaults, the command line (``lagpair study`` and ``lagpair learn``
build their options and help from its fields) and the saved record of a run:
every results file (:meth:`lagpair.protocol.Study.save`) and every JSON output
carries :meth:`StudyConfig.to_dict`, so nothing downstream falls back to the
module constants of :mod:`lagpair.conventions`.

Two named scales: :meth:`StudyConfig.book` (the defaults: full-length runs,
2 per beta, 10,000 validation flows, about a minute on two cores) and
:meth:`StudyConfig.paper` (Sec. 3: 100 runs per beta, 100,000 validation flows).
"""
from __future__ import annotations

import dataclasses
import json
import numbers
from dataclasses import dataclass, field

from . import conventions as cv
from .flow import FlowParams
from .learning import Q0
from .params import ControlParams
from .validation import (MAX_JOBS, MAX_Q0, MIN_FLOWS, SCHEDULE_EXPONENT_RANGE, check_beta, check_count,
                         check_in_range, check_int, check_seed, fail)

from .learning import SCHEDULE_EXPONENT

__all__ = ["BETAS", "CONFIG_VERSION", "StudyConfig", "SCALES"]

#: The beta grid: dense between 0.2 and 0.6, around beta_c = f / lambda = 0.5 and where,
#: at tau = 0.3, the best heuristic turns passive (between 0.3 and 0.5).
BETAS = (0.0, 0.1, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0)
#: Version of the layout written by :meth:`StudyConfig.to_dict`.
CONFIG_VERSION = 1

# the physical defaults are those of ControlParams and FlowParams (paper values, conventions.py)
_CONTROL = ControlParams()
_FLOW = FlowParams()


def _option(default, help: str, **extra):  # noqa: A002 - the argparse word
    """A dataclass field with its command-line help (and optional "type" for argparse) in its metadata."""
    return field(default=default, metadata={"help": help, **extra})


@dataclass(frozen=True)
class StudyConfig:
    """Everything that defines a MORL study at one tau; validated on construction.

    Fields, with their command-line help (``python -m lagpair study --help``):
    the learning protocol (tau, betas, episodes, seeds, validate, seed, q0,
    schedule_exponent, curve_bin, jobs), then the physical parameters of the
    control problem (f, c, T_max, lam_norm, last, delta0) and of the flow
    (L, tau_f, u_rms, dt).  :meth:`params` turns the physical ones into the
    :class:`~lagpair.params.ControlParams` that the kernels read.
    """

    tau: float = _option(_CONTROL.tau, "decision time tau: a new action every tau (a whole multiple of dt)")
    betas: tuple = _option(BETAS, "weights beta of Eq. (totreward), R_tot = R_lambda + beta R_E, one learner each")
    episodes: int = _option(50_000, "learning episodes per run (E; paper: 50,000)")
    seeds: int = _option(2, "independent learning runs per beta (K; paper: 100)")
    validate: int = _option(10_000, "validation flows shared by every learned policy and the 81 heuristics "
                                    "(V; paper: 100,000)")
    seed: int = _option(0, "seed of the study: run k learns on the flows of learning.run_seed(seed, k), "
                           "validation uses flows 0..V-1 of (seed, 'validation')")
    q0: float = _option(Q0, "optimistic initial value Q0 of every Q(s, a) (Appendix A; chapter 6)")
    schedule_exponent: float = _option(SCHEDULE_EXPONENT, "exponent gamma = 4/5 of the learning-rate and "
                                                          "exploration schedules, Eqs. (alpha), (eps); not a "
                                                          "discount factor (the learning is undiscounted)")
    curve_bin: int | None = _option(None, "width in episodes of the stored learning-curve bins "
                                          "(auto: episodes // 500, at least 1)", type=int)
    jobs: int = _option(-1, "processes sharing the runs, then the validation chunks (-1: all cores); "
                            "the numbers do not depend on it")
    f: float = _option(_CONTROL.f, "swimming rate f of Eq. (velocity)")
    c: float = _option(_CONTROL.c, "state discretization constant c (Sec. 2.2)")
    T_max: float = _option(_CONTROL.T_max, "episode horizon T_max (a whole multiple of dt)")
    lam_norm: float = _option(_CONTROL.lam_norm, "the fixed normalization lambda of r_E, Eq. (rE)")
    last: str = _option(_CONTROL.last, "the last decision interval when tau does not divide T_max: "
                                       f"{' or '.join(cv.LAST_INTERVAL_CHOICES)} (conventions.LAST_INTERVAL)")
    delta0: float = _option(_CONTROL.delta0, "initial separation of the two-particle model (conventions.DELTA0)")
    L: float = _option(_FLOW.L, "periodicity L of the flow")
    tau_f: float = _option(_FLOW.tau_f, "correlation time tau_f of the flow amplitudes, Eq. (Amplitudes)")
    u_rms: float = _option(_FLOW.u_rms, "rms of each velocity component")
    dt: float = _option(_FLOW.dt, "time step dt of the flow and of the integrator")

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
        params = self.params()  # validates the physical parameters (same messages as ControlParams, FlowParams)
        for name in ("tau", "f", "c", "T_max", "lam_norm", "delta0"):
            set_(self, name, getattr(params, name))
        for name in ("L", "tau_f", "u_rms", "dt"):
            set_(self, name, getattr(params.flow, name))

    # -- what the kernels read ---------------------------------------------
    def params(self) -> ControlParams:
        """The :class:`~lagpair.params.ControlParams` of this study (validated)."""
        flow = FlowParams(L=self.L, tau_f=self.tau_f, u_rms=self.u_rms, dt=self.dt)
        return ControlParams(tau=self.tau, f=self.f, c=self.c, T_max=self.T_max, lam_norm=self.lam_norm,
                             last=self.last, delta0=self.delta0, flow=flow)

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
        return cls(**changes)

    @classmethod
    def paper(cls, **changes) -> "StudyConfig":
        """The paper's scale (Sec. 3): 100 runs of 50,000 episodes per beta, 100,000 validation flows."""
        return cls(**{"episodes": 50_000, "seeds": 100, "validate": 100_000, **changes})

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


#: The named scales of ``lagpair study --scale``.
SCALES = {"book": StudyConfig.book, "paper": StudyConfig.paper}
