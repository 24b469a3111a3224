"""The one validation layer: every public entry point checks its inputs here.

Each checker raises :class:`ValueError` whose message names the parameter and
the allowed range, so that bad input never reaches a numba kernel (where it
would give a traceback or a silent NaN).  The command line turns these errors
into a one-line message and exit status 2.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = [
    "check_finite",
    "check_positive",
    "check_nonnegative",
    "check_int",
    "check_in_range",
    "check_choice",
    "check_multiple",
    "check_seed",
    "check_params",
]


def _as_float(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def check_finite(name: str, value) -> float:
    """Return ``value`` as a float; it must be a finite real number."""
    return _as_float(name, value)


def check_positive(name: str, value) -> float:
    """Return ``value`` as a float; it must be finite and > 0."""
    value = _as_float(name, value)
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return value


def check_nonnegative(name: str, value) -> float:
    """Return ``value`` as a float; it must be finite and >= 0."""
    value = _as_float(name, value)
    if value < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return value


def check_in_range(name: str, value, low: float, high: float, *, low_open=False, high_open=False) -> float:
    """Return ``value`` as a float within [low, high] (ends open where asked)."""
    value = _as_float(name, value)
    bad_low = value <= low if low_open else value < low
    bad_high = value >= high if high_open else value > high
    if bad_low or bad_high:
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ValueError(f"{name} must be in {lb}{low}, {high}{hb}, got {value!r}")
    return value


def check_int(name: str, value, minimum: int = 1, maximum: int | None = None) -> int:
    """Return ``value`` as an int >= ``minimum`` (and <= ``maximum`` if given)."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)):
        if isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer():
            value = int(value)
        else:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    value = int(value)
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name} must be an integer <= {maximum}, got {value}")
    return value


def check_seed(name: str, value) -> int:
    """A seed is an integer >= 0 (what :class:`numpy.random.SeedSequence` accepts)."""
    return check_int(name, value, minimum=0)


def check_choice(name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(str, choices))}; got {value!r}")
    return value


def check_multiple(name: str, value: float, unit: float, unit_name: str = "dt", rtol: float = 1e-9) -> int:
    """Return ``value / unit`` as an int; ``value`` must be a positive whole multiple of ``unit``."""
    value = check_positive(name, value)
    ratio = value / unit
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > rtol * max(1.0, ratio):
        raise ValueError(f"{name} must be a positive whole multiple of {unit_name} = {unit}, got {value!r}")
    return n


def check_params(params):
    """``params`` if it is a :class:`~lagpair.params.ControlParams`, the paper's values if None; else ValueError."""
    from .params import ControlParams  # params imports this module: a cycle, so here

    if params is None:
        return ControlParams()
    if not isinstance(params, ControlParams):
        raise ValueError(f"params must be a ControlParams, got {type(params).__name__}")
    return params
