r"""Chapter 2's studies of Lagrangian chaos, built on the kernels of :mod:`lagpair.chaos.lyapunov`.

* **FTLE**: :math:`\gamma_{T} = \ln(|\mathbf R(T)|/|\mathbf R(0)|)/T` over
  :math:`T = T_{max} = 5.5` from a stationary start with a uniform orientation,
  i.e. :math:`-R_\lambda` of the passive policy (Eq. totalRlambda), and its statistics;
* the **linear regime**: the separation histories of unrenormalized pairs against the tangent
  prediction, the evidence for ``conventions.DELTA0`` (chapter 2: from ``delta0 = 1e-6`` the fastest
  passive pairs reach the flow scale within T_max);
* the **convergence** in ``dt`` and in the integrator: Euler is biased upward at
  the paper's dt, Heun and RK4 agree within the statistical errors for dt <= 0.02;
* tracer paths for the figures.

The random numbers are those of :mod:`lagpair.chaos.lyapunov` (stream "lyapunov"): the FTLE samples over
T_max are exactly the flows of ``evaluate(passive, stream="lyapunov")``.
"""
from __future__ import annotations

import numpy as np

from lagpair import conventions as cv
from lagpair._runtime.checks import (check_count, check_int, check_memory, check_multiple, check_positive,
                                     check_seed)
from lagpair._runtime.jit import jit
from lagpair.chaos.lyapunov import (DEFAULT_TRANSIENT, INTEGRATORS, _flow, _realizations, _scheme,
                                    _tangent_step_reference, lyapunov_samples, pair_series, tangent_series, trajectory)
from lagpair.control.stats import mean_stderr
from lagpair.model.flow import FlowParams
from lagpair.model.sampling import BLOCK, draw_realization, for_each_block

__all__ = ["ftle_samples", "ftle_statistics", "tracer_paths", "separation_histories", "convergence_study"]


# ---------------------------------------------------------------------------
# finite-time exponents over T_max (the episodes of the control problem)
# ---------------------------------------------------------------------------

@jit
def _block_ftle(rng, count, traj, horizons, out, offset):
    """FTLE at the steps ``horizons`` (H,) of ``count`` realizations: out[offset + i, h]."""
    n_steps, dt = traj.n_steps, traj.dt
    amps = np.empty((n_steps + 1, traj.sigma.shape[0], 2))
    history = np.empty(n_steps)
    state = np.empty(4)
    for i in range(count):
        x0, y0, theta = draw_realization(rng, traj.L, traj.sigma, traj.decay, traj.noise, amps)
        state[0] = x0
        state[1] = y0
        state[2] = np.cos(theta)
        state[3] = np.sin(theta)
        tangent_series(amps, traj, state, 0, history)
        cum = 0.0
        h = 0
        for n in range(n_steps):
            cum += history[n]
            while h < horizons.shape[0] and horizons[h] == n + 1:
                out[offset + i, h] = cum / ((n + 1) * dt)
                h += 1


def ftle_samples(samples: int = 10_000, seed: int = 0, T_max: float = cv.T_MAX, dt: float = cv.DT,
                 integrator: str = cv.INTEGRATOR, *, horizons=None, flow: FlowParams | None = None,
                 start: int = 0) -> np.ndarray:
    """Finite-time Lyapunov exponents gamma_T = ln(|R(T)|/|R(0)|) / T of independent tracers.

    Realizations of stream "lyapunov" with ``T_max / dt`` steps (stationary
    flow, uniform position and orientation, as an episode); with the default
    ``horizons=None`` returns gamma_{T_max} (samples,), which is -R_lambda of the
    passive policy (Eqs. Rtot, totalRlambda).  With ``horizons`` (times <= T_max,
    multiples of dt) returns (samples, H): gamma_T at each T along the same trajectories.
    """
    fp = _flow(flow, dt)
    n_steps = check_multiple("T_max", T_max, fp.dt)
    samples = check_count("samples", samples)
    seed = check_seed("seed", seed)
    traj = trajectory(fp, integrator, n_steps)
    start = check_int("start", start, 0)
    if start % BLOCK:
        raise ValueError(f"start must be a multiple of the block size {BLOCK}, got {start}")
    if horizons is None:
        hs = np.array([n_steps], dtype=np.int64)
    else:
        hs = np.array([check_multiple("horizons", h, fp.dt) for h in np.atleast_1d(horizons)], dtype=np.int64)
        if np.any(hs > n_steps) or np.any(np.diff(hs) <= 0):
            raise ValueError(f"horizons must increase and be <= T_max = {T_max}, got {horizons!r}")
    check_memory("samples", samples, 16 * hs.size, split="split the samples into calls with start = multiples of 256")
    out = np.empty((samples, hs.size))

    def run(rng, offset, count):
        _block_ftle(rng, count, traj, hs, out, offset)

    for_each_block(samples, seed, "lyapunov", start, run)
    return out[:, 0] if horizons is None else out


def ftle_statistics(gamma) -> dict:
    """Mean, std, skewness of FTLE samples with standard errors (bootstrap-free: normal-theory for the mean/std)."""
    g = np.asarray(gamma, dtype=float)
    n = g.size
    mean, se = mean_stderr(g)
    std = float(g.std(ddof=1))
    z = (g - g.mean()) / std
    return {"n": int(n), "mean": mean, "mean_stderr": se, "std": std,
            "std_stderr": float(std * np.sqrt((np.mean(z**4) - 1) / (4 * n))),
            "skewness": float(np.mean(z**3)), "min": float(g.min()), "max": float(g.max()),
            "fraction_negative": float(np.mean(g < 0))}


def tracer_paths(amps, starts, flow: FlowParams | None = None, integrator: str = cv.INTEGRATOR) -> np.ndarray:
    """Positions (n+1, P, 2) of P tracers advected through the amplitude series ``amps`` (n+1, 4, 2).

    Eq. (dynamics) with no control, dX/dt = u(X, t); plain NumPy, vectorized over
    the tracers (for figures; the numba kernels above do the statistics).
    Positions are not wrapped into the periodic cell.
    """
    fp = FlowParams() if flow is None else flow
    _scheme(integrator)
    X = np.array(starts, dtype=float).reshape(-1, 2)
    out = np.empty((len(amps), X.shape[0], 2))
    out[0] = X
    zero = np.zeros_like(X)
    for n in range(len(amps) - 1):
        X = _tangent_step_reference(amps[n], amps[n + 1], fp.k, fp.dt, integrator, X, zero[..., None])[0]
        out[n + 1] = X
    return out


# ---------------------------------------------------------------------------
# pair separation histories and the linear regime
# ---------------------------------------------------------------------------

def separation_histories(delta0s, samples: int = 200, time: float = 15.0, seed: int = 0, dt: float = cv.DT,
                         integrator: str = cv.INTEGRATOR, *, flow: FlowParams | None = None) -> dict:
    """ln delta(t) of unrenormalized tracer pairs, and the tangent prediction, on the same flows.

    For each realization (stream "lyapunov", ``time / dt`` steps) and each initial
    separation in ``delta0s``, a pair starts at X and X + delta0 (cos theta, sin theta);
    the tangent vector starts along the same direction.  Returns a dict with
    ``t`` (n+1,), ``log_sep`` (D, samples, n+1) = ln delta(t), ``log_tangent``
    (samples, n+1) = ln|R(t)| (|R(0)| = 1), ``delta0s``.
    """
    fp = _flow(flow, dt)
    n_steps = check_multiple("time", time, fp.dt)
    samples = check_int("samples", samples, 1)
    traj = trajectory(fp, integrator, n_steps)
    d0 = np.array([check_positive("delta0s", d) for d in np.atleast_1d(delta0s)])
    log_sep = np.zeros((d0.size, samples, n_steps + 1))
    log_tan = np.zeros((samples, n_steps + 1))
    hist = np.empty(n_steps)
    for i, (x0, y0, theta, amps) in enumerate(_realizations(samples, check_seed("seed", seed), n_steps, fp)):
        tangent_series(amps, traj, np.array([x0, y0, np.cos(theta), np.sin(theta)]), 0, hist)
        log_tan[i, 1:] = np.cumsum(hist)
        for j, d in enumerate(d0):
            state = np.array([x0, y0, d * np.cos(theta), d * np.sin(theta)])
            pair_series(amps, traj._replace(n_steps=n_steps + 1, delta0=float(d)), state, 0, hist)
            log_sep[j, i, 0] = np.log(d)
            log_sep[j, i, 1:] = np.log(d) + np.cumsum(hist)
    return {"t": fp.dt * np.arange(n_steps + 1), "log_sep": log_sep, "log_tangent": log_tan, "delta0s": d0,
            "samples": samples, "seed": seed, "dt": fp.dt, "integrator": integrator}


# ---------------------------------------------------------------------------
# convergence in dt and integrator
# ---------------------------------------------------------------------------

def convergence_study(dts=(0.05, 0.02, 0.01, 0.005), integrators=INTEGRATORS, time: float = 150.0,
                      samples: int = 60, seed: int = 0, *, transient: float = DEFAULT_TRANSIENT,
                      flow: FlowParams | None = None) -> dict:
    """lambda (tangent method) for each time step in ``dts`` and integrator in ``integrators``.

    Each (dt, integrator) is an independent estimate (:func:`lyapunov_samples`,
    ``samples`` trajectories of ``time``), so differences have the stderr
    sqrt(se_1^2 + se_2^2).  Common random numbers would not help here: with the
    OU amplitudes subsampled from a finer grid, trajectories computed at two time
    steps separate within T_max (the sub-grid fluctuations of the amplitudes,
    O(dt^{3/2}) per step, are amplified by the chaos), and the per-sample rates
    over long times are then nearly uncorrelated (we measured correlations ~0.1).
    Returns ``lam`` and ``stderr`` (n_dt, n_int) with the budget.
    """
    dts = tuple(float(check_positive("dts", d)) for d in dts)
    integrators = tuple(integrators)
    for name in integrators:
        _scheme(name)
    lam = np.empty((len(dts), len(integrators)))
    se = np.empty_like(lam)
    for a, dt in enumerate(dts):
        for b, name in enumerate(integrators):
            rates = lyapunov_samples("tangent", time, samples, seed, dt, name, transient=transient, flow=flow)
            lam[a, b], se[a, b] = mean_stderr(rates)
    return {"dts": np.array(dts), "integrators": integrators, "lam": lam, "stderr": se, "time": float(time),
            "samples": int(samples), "seed": int(seed), "transient": float(transient)}
