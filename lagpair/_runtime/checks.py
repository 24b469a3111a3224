"""The one validation layer: every public entry point checks its inputs here.

It is the ground of the package: its checkers take plain values (numbers, strings, sequences) and it
imports no module of lagpair, so that every module can import it (``tests/test_imports.py``).  A check of
a parameter object lives beside its class (``params.check_params``, ``flow.check_flow_params``).

Each checker raises :class:`DomainError` (a :class:`ValueError`) whose message
has the one form ``<parameter>: <what is allowed>, got <value>``, so that bad
input never reaches a numba kernel (where it would give a traceback or a
silent NaN).  The command line prints it as ``lagpair: error: <message>`` and
exits with status 2.

The domain of every parameter is stated here once, each bound with its reason:

* **counts** (episodes, seeds, validate, n_flows, samples): at most
  :data:`MAX_COUNT`, and the arrays a call will hold must fit in
  :func:`memory_limit` (:func:`check_memory`, estimated before allocating);
* **steps** (tau, T_max, time as whole multiples of dt): at most :data:`MAX_STEPS`;
* **physical scales** (L, tau_f, u_rms, c, lam_norm): within :data:`SCALE_RANGE`;
  **rates times dt** (f dt, the flow's strain rate 2 pi u_rms / L times dt) at
  most :data:`MAX_RATE_DT`; delta0 below :data:`MAX_DELTA0_OVER_L` L;
* **weights** beta in [0, :data:`MAX_BETA`], q0 within +-:data:`MAX_Q0`, the
  schedule exponent in :data:`SCHEDULE_EXPONENT_RANGE`;
* **statistics**: :data:`MIN_FLOWS` draws for a standard error, everywhere.
"""
from __future__ import annotations

import math
import numbers
import os

import numpy as np

from lagpair._runtime.resources import memory_total

__all__ = [
    "DomainError",
    "fail",
    "check_finite",
    "check_finite_array",
    "check_text",
    "check_positive",
    "check_nonnegative",
    "check_int",
    "check_count",
    "check_in_range",
    "check_scale",
    "check_choice",
    "check_multiple",
    "check_seed",
    "check_beta",
    "check_memory",
    "memory_limit",
    "MAX_COUNT",
    "MAX_STEPS",
    "MIN_FLOWS",
    "MAX_BETA",
    "MAX_Q0",
    "MAX_JOBS",
    "SCALE_RANGE",
    "MAX_RATE_DT",
    "MAX_DELTA0_OVER_L",
    "MIN_DELTA0_OVER_L",
    "check_delta0",
    "SCHEDULE_EXPONENT_RANGE",
    "MEMORY_FRACTION",
]

# ---------------------------------------------------------------------------
# the bounds, each with its reason
# ---------------------------------------------------------------------------

#: Largest count of flows, episodes, learning runs or samples one call accepts: 10^4 times the paper's
#: largest (V = 10^5 validation flows).  At the engine's speed (about 10^5 flows per second and core for one
#: policy) 10^9 flows of the 83 validated policies is weeks of computing: a larger number is a typo, not a
#: plan.  Split larger work into calls with other seeds (or ``start`` offsets) and combine them.
MAX_COUNT = 10**9
#: Largest number of time steps dt in tau, T_max or a Lyapunov trajectory's time: the paper's episode is
#: 550 steps and the book's longest trajectory 10^5; 10^8 steps keep t = n dt exact to 1e-8 and a trajectory
#: within hours.  (It also keeps the step counts of the kernels far inside int64.)
MAX_STEPS = 10**8
#: Fewest draws of a mean whose standard error (ddof = 1) is defined: 2, the same in every entry point.
MIN_FLOWS = 2
#: Largest weight beta of Eq. (totreward).  The paper's grid is 0..1 (beta_c = f / lambda = 0.5); at 10^6
#: R_lambda (of order 1) is below 1e-6 of beta R_E, so R_tot is R_E alone (the passive policy wins for every
#: beta beyond a few), and the learners' Q values (of order beta) would lose R_lambda to round-off.
MAX_BETA = 1e6
#: Largest |q0|: the optimistic initial value is of the order of the returns (|R_tot| of order 1 + beta);
#: 10^9 is far beyond any useful optimism and keeps every Q update finite.
MAX_Q0 = 1e9
#: Most processes one call starts (beyond, the processes cost more memory than they save time on any machine).
MAX_JOBS = 1024
#: Range of the positive physical scales L, tau_f, u_rms, c and lam_norm: the model is written in units
#: where they are of order 1 (paper: L = tau_f = u_rms = 1, c = 2.8, lambda = 1.4); 12 decades around 1 keep
#: every product of the kernels (kappa = 2 pi / L, sigma = u_rms L / (2 sqrt 2 pi), r_E = ... / lam_norm)
#: inside float64, where tiny L gave a division by zero in a kernel and huge u_rms an overflow.
SCALE_RANGE = (1e-6, 1e6)
#: Largest rate times dt (f dt, and 2 pi u_rms dt / L the flow's strain rate times dt): Heun's method is
#: stable for a rate times dt up to 2 and accurate well below 1 (paper: 0.007 and 0.063); beyond 1 the
#: swimming term or the flow's stretching oscillates and grows instead of following the dynamics.
MAX_RATE_DT = 1.0
#: Largest initial separation of the two-particle model in units of L: the pair must start closer than half
#: a period of the cell, else its nearest periodic images are closer than delta0 and delta0 is not its
#: separation (the paper's model is a pair in the linear regime, delta0 << L; conventions.DELTA0 = 1e-11 L).
MAX_DELTA0_OVER_L = 0.5
#: Smallest initial separation in units of L: the models square the separation (|R|^2), which underflows to 0
#: below ~1e-154 L; 1e-150 keeps it a normal float (the linear regime needs 1e-13..1e-10, conventions.DELTA0).
MIN_DELTA0_OVER_L = 1e-150
#: Range of the exponent gamma of Eqs. (alpha), (eps) (paper: 4/5): 200^(1/gamma) is finite for gamma > 1/134
#: (an OverflowError below); at gamma = 10 a state-action pair's second visit still has alpha ~ 0.03.
SCHEDULE_EXPONENT_RANGE = (0.01, 10.0)
#: Fraction of the machine's physical memory one call may plan to hold: the other half is left to the system,
#: the notebook or shell around it, and the other processes.  ``LAGPAIR_MEMORY_LIMIT`` (bytes) overrides it.
MEMORY_FRACTION = 0.5


# ---------------------------------------------------------------------------
# the error
# ---------------------------------------------------------------------------

class DomainError(ValueError):
    """A value outside its parameter's domain: ``<parameter>: <what is allowed>, got <value>``."""

    def __init__(self, parameter: str, allowed: str, value):
        self.parameter = parameter
        super().__init__(f"{parameter}: {allowed}, got {_shown(value)}")


def _shown(value) -> str:
    text = repr(value) if isinstance(value, str) or not isinstance(value, (numbers.Number, np.generic)) else str(value)
    return text if len(text) <= 80 else text[:77] + "..."


def fail(parameter: str, allowed: str, value):
    """Raise the :class:`DomainError` of ``parameter``."""
    raise DomainError(parameter, allowed, value)


# ---------------------------------------------------------------------------
# numbers
# ---------------------------------------------------------------------------

def _as_float(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        fail(name, "must be a real number", value)
    try:
        value = float(value)
    except OverflowError:  # an int beyond float64
        fail(name, "must be a finite real number", value)
    if not math.isfinite(value):
        fail(name, "must be finite", value)
    return value


def check_finite(name: str, value) -> float:
    """Return ``value`` as a float; it must be a finite real number."""
    return _as_float(name, value)


def check_finite_array(name: str, value, ndim=None) -> np.ndarray:
    """Return ``value`` as a float64 array of finite real numbers (ints and floats, not bools, complex numbers,
    strings or objects); ``ndim``: the number of dimensions it must have (an int, or a tuple of the allowed)."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError, OverflowError):  # ragged nesting, or objects numpy cannot hold
        fail(name, "must be an array of finite real numbers", value)
    if arr.dtype.kind not in "iuf":
        fail(name, "must be an array of finite real numbers", f"dtype {arr.dtype}")
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            dims = " or ".join(str(d) for d in allowed)
            fail(name, f"must be an array of {dims} dimension{'s' if allowed != (1,) else ''}", f"shape {arr.shape}")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        fail(name, "must hold finite numbers (no NaN or inf)", arr.tolist() if arr.size <= 8 else f"shape {arr.shape}")
    return arr


def check_text(name: str, value) -> str:
    """Return ``value`` if it is a string (a question, a label, a caption)."""
    if not isinstance(value, str):
        fail(name, "must be a string", value)
    return value


def check_positive(name: str, value) -> float:
    """Return ``value`` as a float; it must be finite and > 0."""
    value = _as_float(name, value)
    if value <= 0:
        fail(name, "must be > 0", value)
    return value


def check_nonnegative(name: str, value) -> float:
    """Return ``value`` as a float; it must be finite and >= 0."""
    value = _as_float(name, value)
    if value < 0:
        fail(name, "must be >= 0", value)
    return value


def check_in_range(name: str, value, low: float, high: float, *, low_open=False, high_open=False) -> float:
    """Return ``value`` as a float within [low, high] (ends open where asked)."""
    value = _as_float(name, value)
    bad_low = value <= low if low_open else value < low
    bad_high = value >= high if high_open else value > high
    if bad_low or bad_high:
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        fail(name, f"must be in {lb}{low:g}, {high:g}{hb}", value)
    return value


def check_scale(name: str, value) -> float:
    """A positive physical scale (L, tau_f, u_rms, c, lam_norm) within :data:`SCALE_RANGE`."""
    return check_in_range(name, value, *SCALE_RANGE)


def check_int(name: str, value, minimum: int = 1, maximum: int | None = None) -> int:
    """Return ``value`` as an int >= ``minimum`` (and <= ``maximum`` if given)."""
    allowed = f"must be an integer in [{minimum}, {maximum}]" if maximum is not None else \
        f"must be an integer >= {minimum}"
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)):
        if isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer():
            value = int(value)
        else:
            fail(name, allowed, value)
    value = int(value)
    if value < minimum or (maximum is not None and value > maximum):
        fail(name, allowed, value)
    return value


def check_count(name: str, value, minimum: int = 1) -> int:
    """A count of flows, episodes, runs or samples: an integer in [minimum, :data:`MAX_COUNT`]."""
    return check_int(name, value, minimum, MAX_COUNT)


def check_seed(name: str, value) -> int:
    """A seed is an integer >= 0 (what :class:`numpy.random.SeedSequence` accepts)."""
    return check_int(name, value, minimum=0)


def check_beta(name: str, value) -> float:
    """A weight beta of Eq. (totreward): a real number in [0, :data:`MAX_BETA`] (not a string or a bool)."""
    return check_in_range(name, value, 0.0, MAX_BETA)


def check_choice(name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``."""
    if not isinstance(value, str) and any(isinstance(c, str) for c in choices):
        fail(name, f"must be one of {', '.join(map(str, choices))}", value)
    if value not in choices:
        fail(name, f"must be one of {', '.join(map(str, choices))}", value)
    return value


def check_multiple(name: str, value: float, unit: float, unit_name: str = "dt", rtol: float = 1e-9) -> int:
    """Return ``value / unit`` as an int; ``value`` must be a whole multiple of ``unit``, 1 to MAX_STEPS times."""
    value = check_positive(name, value)
    allowed = f"must be a positive whole multiple of {unit_name} = {unit:g} (at most {MAX_STEPS:.0e} {unit_name})"
    ratio = value / unit
    if not ratio <= MAX_STEPS:  # also catches an infinite ratio
        fail(name, allowed, value)
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > rtol * max(1.0, ratio):
        fail(name, allowed, value)
    return n


# ---------------------------------------------------------------------------
# memory
# ---------------------------------------------------------------------------

def memory_limit() -> int:
    """Bytes one call may plan to hold: ``LAGPAIR_MEMORY_LIMIT`` if set, else :data:`MEMORY_FRACTION` of
    the physical memory (8 GiB where it cannot be read)."""
    env = os.environ.get("LAGPAIR_MEMORY_LIMIT")
    if env:
        try:
            limit = float(env)
        except ValueError:
            limit = math.nan
        if not (math.isfinite(limit) and limit >= 1):
            fail("LAGPAIR_MEMORY_LIMIT", "must be a positive number of bytes (e.g. 4e9), at least 1 "
                                         "(unset it for the default)", env)
        return int(limit)
    phys = memory_total()  # the physical memory, at most the cgroup limit (lagpair._runtime.resources)
    return int(MEMORY_FRACTION * phys) if phys else 8 * 2**30


def _size(nbytes: float) -> str:
    for unit, scale in (("TB", 2**40), ("GB", 2**30), ("MB", 2**20)):
        if nbytes >= scale:
            return f"{nbytes / scale:.1f} {unit}"
    return f"{nbytes / 2**10:.1f} kB"


def check_memory(name: str, value: int, per_unit: float, fixed: float = 0.0, split: str = "split the work") -> int:
    """Refuse ``value`` units of ``per_unit`` bytes each (plus ``fixed``) beyond :func:`memory_limit`, at once.

    The message gives the limit, the largest ``value`` that fits and how to split the work.
    """
    limit = memory_limit()
    need = fixed + float(value) * per_unit
    if need > limit:
        most = max(0, int((limit - fixed) // per_unit)) if per_unit > 0 else 0
        fail(name, f"at most {most} fit in the memory limit of {_size(limit)} (this needs {_size(need)}; "
                   f"LAGPAIR_MEMORY_LIMIT sets the limit): {split}", value)
    return value


# ---------------------------------------------------------------------------
# the physical parameters as a whole
# ---------------------------------------------------------------------------

def check_flow(L, tau_f, u_rms, dt) -> tuple:
    """The flow's parameters within the bounds above: L, tau_f, u_rms in :data:`SCALE_RANGE`, dt > 0, and the
    strain rate 2 pi u_rms / L times dt at most :data:`MAX_RATE_DT`.  Returns (L, tau_f, u_rms, dt) as floats."""
    L, tau_f, u_rms = check_scale("L", L), check_scale("tau_f", tau_f), check_scale("u_rms", u_rms)
    dt = check_positive("dt", dt)
    rate_dt = 2 * math.pi * u_rms * dt / L
    if rate_dt > MAX_RATE_DT:
        fail("dt", f"must keep the strain rate times dt, 2 pi u_rms dt / L, at most {MAX_RATE_DT:g} "
                   f"(here {rate_dt:.3g}: lower dt or u_rms)", dt)
    return L, tau_f, u_rms, dt


def check_delta0(value, L: float) -> float:
    """The initial separation of a pair: in [MIN_DELTA0_OVER_L L, MAX_DELTA0_OVER_L L] (reasons above)."""
    value = check_positive("delta0", value)
    low, high = MIN_DELTA0_OVER_L * L, MAX_DELTA0_OVER_L * L
    if not low <= value <= high:
        fail("delta0", f"must be in [{low:g}, {high:g}], i.e. [{MIN_DELTA0_OVER_L:g} L, {MAX_DELTA0_OVER_L:g} L]", value)
    return value
