"""The 16 states: discretized longitudinal and transverse velocity gradients (paper Sec. 2.2).

sigma_par  = (u(X_2) - u(X_1)) . n_par  / dX      Eq. (long_vel)
sigma_perp = (u(X_2) - u(X_1)) . n_perp / dX      Eq. (perp_vel)

In the linear (tangent) limit u(X_2) - u(X_1) = G dX n_par, so
sigma_par = n_par . G n_par and sigma_perp = n_perp . G n_par.
Each is cut at (-c, 0, c) into levels 0..3 (see ``lagpair.conventions``,
STATE_THRESHOLDS, for why); the state is 4 * level_par + level_perp.
The richer observation models the book adds are :mod:`lagpair.extensions.observations`.
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.jit import jit_inline
from lagpair.conventions import C_STATE, N_OBSERVATION_STATES, observation_code, state_thresholds
from lagpair._runtime.checks import check_positive

N_STATES = 16
N_LEVELS = 4

__all__ = ["N_STATES", "N_LEVELS", "level", "state_index", "state_of_sigmas", "sigmas", "state_label", "n_states",
           "check_c"]


@jit_inline
def level(sigma, c):
    """Level 0..3 of one gradient component for the cuts (-c, 0, c): 0 below -c, 1 below 0, 2 below c, else 3.

    Written without branches (3 minus the cuts that sigma lies below), since the
    level of a chaotic flow's gradient is unpredictable; the same value for every
    sigma as the chain of ``if``s, NaN included (level 3).
    """
    return 3 - (sigma < -c) - (sigma < 0.0) - (sigma < c)


@jit_inline
def state_index(sigma_par, sigma_perp, c):
    """State 0..15 = 4 * level(sigma_par) + level(sigma_perp)."""
    return N_LEVELS * level(sigma_par, c) + level(sigma_perp, c)


@jit_inline
def sigmas(g00, g01, g10, g11, rx, ry):
    """(sigma_par, sigma_perp) for gradient G and separation R = (rx, ry) of any length (Eqs. long_vel, perp_vel).

    In the linear limit u(X_2) - u(X_1) = G R, so sigma_par = R . G R / |R|^2 and
    sigma_perp = R_perp . G R / |R|^2 with R_perp = (-ry, rx).
    """
    gx = g00 * rx + g01 * ry
    gy = g10 * rx + g11 * ry
    inv = 1.0 / (rx * rx + ry * ry)
    return (rx * gx + ry * gy) * inv, (-ry * gx + rx * gy) * inv


def state_of_sigmas(sigma_par, sigma_perp, c: float = C_STATE):
    """Vectorized NumPy reference of :func:`state_index` (arrays of any shape)."""
    cuts = state_thresholds(c)
    # np.searchsorted with side="right" puts sigma == cut in the upper level, as `level` does
    lp = np.searchsorted(cuts, np.asarray(sigma_par), side="right")
    lq = np.searchsorted(cuts, np.asarray(sigma_perp), side="right")
    return N_LEVELS * lp + lq


def n_states(observation: str = "paper") -> int:
    """Number of states of an observation model (``conventions.N_OBSERVATION_STATES``)."""
    observation_code(observation)
    return N_OBSERVATION_STATES[observation]


_PAR = ("strong contraction", "weak contraction", "weak expansion", "strong expansion")
_PERP = ("strong CW", "weak CW", "weak ACW", "strong ACW")


def state_label(state: int, short: bool = False) -> str:
    """Human label of a state, e.g. 'strong contraction, weak ACW'."""
    if not 0 <= int(state) < N_STATES:
        raise ValueError(f"state must be an integer in [0, 15], got {state!r}")
    lp, lq = divmod(int(state), N_LEVELS)
    if short:
        return f"({lp},{lq})"
    return f"{_PAR[lp]}, {_PERP[lq]}"


def check_c(c) -> float:
    """Validate the discretization constant c (> 0)."""
    return check_positive("c", c)
