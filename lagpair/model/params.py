"""Parameters of the control problem, validated once (paper values by default), and their kernel bundle.

:class:`ControlParams` is what a user sets; :meth:`ControlParams.model` turns it,
once, into a :class:`Model`, the NamedTuple of plain numbers and arrays that
every numba kernel of the control problem takes as its one parameter argument
(the pattern of QuantEcon's ``class Model(NamedTuple)``).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

from lagpair import conventions as cv
from lagpair.model.actions import AGENT_DIRECTIONS, RELATIVE, SWIMMERS
from lagpair.model.flow import FlowParams, check_flow_params
from lagpair.model.integrators import SCHEMES, scheme_index
from lagpair.model.linear import map_unit
from lagpair.model.rewards import interval_energy
from lagpair._runtime.checks import MAX_RATE_DT, check_choice, check_delta0, check_nonnegative, check_scale, fail

__all__ = ["ControlParams", "Model", "check_params"]


def _read_only(a) -> np.ndarray:
    """A read-only copy of ``a``: a Model's arrays cannot be changed by whoever holds the Model."""
    out = np.array(a)
    out.flags.writeable = False
    return out


class Model(NamedTuple):
    """What the kernels need, in numba-friendly types (built by :meth:`ControlParams.model`).

    Flow: kappa = 2 pi / L, L, sigma (4,) the amplitude stds, the OU factors decay and
    noise, the time step dt.  Episode: steps (J,) the dt steps of each decision
    interval, tau, T_max.  Control: relative (15, 2) and directions (15, 2, 2) of the
    joint actions, swimmers (15,) their N_a, f, c, lam_norm, delta0.  Integrator:
    ``scheme``, the code of ``integrator`` (``integrators.scheme_index``).  Every array is read-only.  Maps:
    ``unit``, the steps of the units the interval maps are composed from (``linear.map_unit``).  Observation:
    ``observation``, the code of the observation model (``conventions.observation_code``; 0 the paper's 16
    states), ``n_states`` its number of states (``conventions.N_OBSERVATION_STATES``).  Rewards: ``energy``
    (J, 15), the r_E of Eq. (rE) of each interval and action (``rewards.interval_energy``).
    """

    kappa: float
    L: float
    sigma: np.ndarray
    decay: float
    noise: float
    dt: float
    steps: np.ndarray
    tau: float
    T_max: float
    relative: np.ndarray
    directions: np.ndarray
    swimmers: np.ndarray
    f: float
    c: float
    lam_norm: float
    delta0: float
    scheme: int
    unit: int
    observation: int
    n_states: int
    energy: np.ndarray


@dataclass(frozen=True)
class ControlParams:
    """Everything an episode needs besides the policy and the random numbers.

    Parameters
    ----------
    tau : float, default 0.3
        Decision time, a whole multiple of ``flow.dt``.
    f : float, default 0.7
        Swimming rate of Eq. (velocity), >= 0 (with ``f * dt`` bounded).
    c : float, default 2.8
        State discretization constant (Sec. 2.2).
    T_max : float, default 5.5
        Episode horizon, a whole multiple of ``flow.dt``.
    lam_norm : float, default 1.4
        The lambda of Eq. (rE).
    last : {"truncate", "drop"}
        What to do when tau does not divide T_max (``conventions.LAST_INTERVAL``).
    delta0 : float, default 1e-11
        Initial separation of the two-particle model (``conventions.DELTA0``).
    integrator : str, default "heun"
        The time stepper (``conventions.INTEGRATOR``), one of ``integrators.SCHEMES``.
    observation : str, default "paper"
        What the agents see at a decision, one of ``conventions.OBSERVATIONS``
        (``conventions.OBSERVATION``: "paper", the 16 states).
    flow : FlowParams
        The flow's parameters (:class:`~lagpair.model.flow.FlowParams`; default: the paper's).

    Returns
    -------
    ControlParams
        A frozen, validated set of parameters; ``steps``, ``n_steps``, ``n_decisions`` and ``n_states``
        are derived from it, ``replace(**changes)`` makes a validated copy.

    Raises
    ------
    ValueError
        If a field is outside its range or not one of its choices (the message names it).

    Examples
    --------
    >>> from lagpair import ControlParams
    >>> params = ControlParams(tau=0.3)
    >>> params.n_decisions, params.n_steps, params.n_states  # 18 whole intervals and a truncated one
    (19, 550, 16)
    >>> params.replace(tau=1.0).n_decisions
    6
    >>> try:
    ...     ControlParams(tau=0.305)
    ... except ValueError as error:
    ...     print(error)
    tau: must be a positive whole multiple of dt = 0.01 (at most 1e+08 dt), got 0.305
    """

    tau: float = cv.TAU
    f: float = cv.F_SWIM
    c: float = cv.C_STATE
    T_max: float = cv.T_MAX
    lam_norm: float = cv.LAMBDA_NORM
    last: str = cv.LAST_INTERVAL
    delta0: float = cv.DELTA0
    integrator: str = cv.INTEGRATOR
    observation: str = cv.OBSERVATION
    flow: FlowParams = field(default_factory=FlowParams)

    def __post_init__(self):
        check_flow_params(self.flow)
        dt, L = self.flow.dt, self.flow.L
        object.__setattr__(self, "f", check_nonnegative("f", self.f))
        if self.f * dt > MAX_RATE_DT:  # the bound's reason: validation.MAX_RATE_DT
            fail("f", f"must keep f dt at most {MAX_RATE_DT:g}, i.e. f <= {MAX_RATE_DT / dt:g} at dt = {dt:g}", self.f)
        object.__setattr__(self, "c", check_scale("c", self.c))
        object.__setattr__(self, "lam_norm", check_scale("lam_norm", self.lam_norm))
        object.__setattr__(self, "delta0", check_delta0(self.delta0, L))
        check_choice("last", self.last, cv.LAST_INTERVAL_CHOICES)
        check_choice("integrator", self.integrator, SCHEMES)
        cv.observation_code(self.observation)
        # validates tau and T_max as whole multiples of dt
        self.steps  # noqa: B018
        object.__setattr__(self, "tau", float(self.tau))
        object.__setattr__(self, "T_max", float(self.T_max))

    @property
    def steps(self) -> np.ndarray:
        """Steps of dt in each decision interval (``conventions.decision_steps``)."""
        return cv.decision_steps(self.tau, self.T_max, self.flow.dt, self.last)

    @property
    def n_steps(self) -> int:
        return int(self.steps.sum())

    @property
    def n_decisions(self) -> int:
        return int(self.steps.size)

    @property
    def n_states(self) -> int:
        """States of the observation model (16 for "paper")."""
        return cv.N_OBSERVATION_STATES[self.observation]

    def replace(self, **changes) -> "ControlParams":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    @cached_property
    def _model(self) -> Model:
        fp = self.flow
        return Model(kappa=fp.kappa, L=fp.L, sigma=_read_only(fp.sigma), decay=fp.decay, noise=fp.noise, dt=fp.dt,
                     steps=_read_only(self.steps), tau=self.tau, T_max=self.T_max, relative=RELATIVE,
                     directions=AGENT_DIRECTIONS, swimmers=SWIMMERS, f=self.f, c=self.c, lam_norm=self.lam_norm,
                     delta0=self.delta0, scheme=scheme_index(self.integrator),
                     unit=map_unit(self.steps), observation=cv.observation_code(self.observation),
                     n_states=self.n_states,
                     energy=_read_only(interval_energy(self.steps, SWIMMERS, fp.dt, self.lam_norm, self.T_max)))

    def model(self) -> Model:
        """The kernel bundle of these parameters (built once per ControlParams)."""
        return self._model


def check_params(params) -> ControlParams:
    """``params`` if it is a :class:`ControlParams`, the paper's values if None; else ValueError."""
    if params is None:
        return ControlParams()
    if not isinstance(params, ControlParams):
        fail("params", "must be a ControlParams", type(params).__name__)
    return params

