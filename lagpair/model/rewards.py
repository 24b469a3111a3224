r"""The rewards of the control problem (paper Sec. 2.2), each written once.

* Eq. (rlambda): :math:`r_\lambda(t_{j+1}) = -\ln[\delta X(t_{j+1})/\delta X(t_j)]/T_{max}`,
  :func:`separation_reward` of the log growth of the separation over one interval.
  Summed over an episode the logarithms telescope (Eq. totalRlambda):
  :math:`R_\lambda = -\ln[\delta X(T_{max})/\delta X(0)]/T_{max}`, the same
  function of the episode's total log growth.
* Eq. (rE): :math:`r_E(t_{j+1}) = -\lambda\,\tau_j N_a/T_{max}`, with lambda the fixed
  normalization ``lam_norm``: :func:`energy_reward` of the swimmer time
  :math:`\tau_j N_a` (N_a agents swimming for tau_j), :func:`swim_time` of the
  interval's steps; :func:`interval_energy` tabulates it for every interval and action of an
  episode (``params.Model.energy``).  Summed over an episode it is the same function of the total
  swimmer time, T_1 + 2 T_2 (Sec. 4.2).
* Eq. (rtot), (totreward): :math:`r_{tot} = r_\lambda + \beta r_E`, and likewise for
  the cumulative rewards, :func:`total_reward` (NumPy arrays or numba scalars).
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.jit import jit, jit_inline

__all__ = ["separation_reward", "swim_time", "energy_reward", "interval_energy", "total_reward"]


@jit_inline
def separation_reward(log_growth, T_max):
    """r_lambda = -ln(dX(t_{j+1}) / dX(t_j)) / T_max, Eq. (rlambda); of a whole episode, Eq. (totalRlambda)."""
    return -log_growth / T_max


@jit_inline
def swim_time(n_steps, swimmers, dt):
    """tau_j N_a, the argument of Eq. (rE): ``swimmers`` = N_a agents swimming for ``n_steps`` steps of dt.

    The integer count n_steps N_a first (exact), then times dt: the same bits in every kernel (NumPy arrays too).
    """
    return (n_steps * swimmers) * dt


@jit_inline
def energy_reward(swimmer_time, lam_norm, T_max):
    """r_E = -lam_norm tau_j N_a / T_max, Eq. (rE), of the swimmer time tau_j N_a (NumPy arrays too)."""
    return -lam_norm * swimmer_time / T_max


@jit
def interval_energy(steps, swimmers, dt, lam_norm, T_max):
    """r_E of Eq. (rE) for decision interval j and action a, (J, A): ``energy_reward(swim_time(steps[j],
    swimmers[a], dt))``, the same bits as computed at the decision (a kernel reads the table instead)."""
    out = np.empty((steps.shape[0], swimmers.shape[0]))
    for j in range(steps.shape[0]):
        for a in range(swimmers.shape[0]):
            out[j, a] = energy_reward(swim_time(steps[j], swimmers[a], dt), lam_norm, T_max)
    return out


@jit
def total_reward(r_lambda, r_E, beta):
    """r_tot = r_lambda + beta r_E, Eqs. (rtot) and (totreward): numba scalars, or NumPy arrays from Python."""
    return r_lambda + beta * r_E
