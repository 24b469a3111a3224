"""Parameters of the control problem, validated once (paper values by default)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import conventions as cv
from .flow import FlowParams
from .validation import check_choice, check_nonnegative, check_positive

__all__ = ["ControlParams"]


@dataclass(frozen=True)
class ControlParams:
    """Everything an episode needs besides the policy and the random numbers.

    tau : decision time (a whole multiple of ``flow.dt``); f : swimming rate of
    Eq. (velocity); c : state discretization constant; T_max : episode horizon;
    lam_norm : the lambda of Eq. (rE); last : what to do when tau does not divide
    T_max (``conventions.LAST_INTERVAL``); delta0 : initial separation of the
    two-particle model; flow : the :class:`~lagpair.flow.FlowParams`.
    """

    tau: float = 0.3
    f: float = cv.F_SWIM
    c: float = cv.C_STATE
    T_max: float = cv.T_MAX
    lam_norm: float = cv.LAMBDA_NORM
    last: str = cv.LAST_INTERVAL
    delta0: float = cv.DELTA0
    flow: FlowParams = field(default_factory=FlowParams)

    def __post_init__(self):
        if not isinstance(self.flow, FlowParams):
            raise ValueError(f"flow must be a FlowParams, got {type(self.flow).__name__}")
        object.__setattr__(self, "f", check_nonnegative("f", self.f))
        object.__setattr__(self, "c", check_positive("c", self.c))
        object.__setattr__(self, "lam_norm", check_positive("lam_norm", self.lam_norm))
        object.__setattr__(self, "delta0", check_positive("delta0", self.delta0))
        check_choice("last", self.last, cv.LAST_INTERVAL_CHOICES)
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

    def replace(self, **changes) -> "ControlParams":
        """A copy with some fields changed (validated again)."""
        from dataclasses import replace

        return replace(self, **changes)
