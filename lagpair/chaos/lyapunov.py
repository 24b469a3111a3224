r"""Lagrangian chaos: the Lyapunov exponent of tracers in the random flow (chapter 2).

Paper Sec. 2.1: two tracers at distance :math:`\delta X(0)` separate as
:math:`\langle\ln\delta X(t)\rangle \simeq \ln\delta X(0) + \lambda t`, and Sec. 2.4
gives :math:`\lambda \simeq 1.4` for :math:`\tau_f = L = u_{rms} = 1`.  This module
measures :math:`\lambda` in two independent ways and the finite-time exponents
that the episodes of the control problem actually see:

* **tangent** (Benettin): a tracer X and a tangent vector R obeying
  :math:`\dot{\mathbf R} = G(\mathbf X, t)\,\mathbf R`, G the velocity gradient;
  :math:`\lambda = \lim_{T\to\infty} \ln(|\mathbf R(T)|/|\mathbf R(0)|)/T`, R rescaled
  whenever it grows large (the dynamics is linear, so only round-off cares);
* **pair**: two tracers at separation ``delta0`` (default ``DEFAULT_PAIR_DELTA0`` =
  1e-6, not ``conventions.DELTA0``: see that constant), the separation rescaled back to
  ``delta0`` every ``renorm_time`` (the classical renormalized pair), the growth
  logarithms summed;
* **FTLE**: :math:`\gamma_{T} = \ln(|\mathbf R(T)|/|\mathbf R(0)|)/T` over
  :math:`T = T_{max} = 5.5` from a stationary start with a uniform orientation,
  i.e. :math:`-R_\lambda` of the passive policy (Eq. totalRlambda);
* the **linear regime**: how small ``delta0`` must be for a pair to follow the
  tangent prediction over :math:`T_{max}` (the evidence for ``conventions.DELTA0``).
  Chapter 2 finds that the FTLE distribution is so wide that from
  ``delta0 = 1e-6`` the fastest passive pairs reach the flow scale within T_max;
  the separations for which 99 % of the pairs end within 1 % of the linear
  prediction form a window far below 1e-6 (round-off in u(X_2) - u(X_1) bounds it
  from below), see :func:`linear_window`; ``conventions.DELTA0`` = 1e-11 was then
  chosen inside that window;
* the **convergence** in ``dt`` and in the integrator: Euler is biased upward at
  the paper's dt, Heun and RK4 agree within the statistical errors for dt <= 0.02.

Integrators (``INTEGRATORS``), applied to the joint system (X, R) or (X_1, X_2):
``"euler"`` (field at A_n), ``"heun"`` (explicit trapezoid with the field at A_n
and A_{n+1}: the package default ``conventions.INTEGRATOR``, identical to the step
of ``lagpair.model.linear`` and ``lagpair.model.pair``) and ``"rk4"`` (classical Runge-Kutta,
the amplitudes linearly interpolated, A_{n+1/2} = (A_n + A_{n+1})/2, at mid-step).

Random numbers.  Sample i is the realization i of stream ``"lyapunov"``: block
``i // sampling.BLOCK`` of :func:`lagpair.model.sampling.block_generator`, drawn in the
order of :func:`lagpair.model.sampling.draw_realization` (x0, y0, theta, then the OU
amplitudes of the whole trajectory, generated here in chunks so that a long
trajectory needs little memory).  A result for a seed therefore does not depend
on how the samples are split (at block boundaries), and the tangent and pair
methods see the same flows (their difference is paired).  The FTLE samples over
T_max are exactly the flows of ``evaluate(passive, stream="lyapunov")``.

Standard errors come from independent samples: each sample is one long
trajectory started from the stationary law of the flow and of the tracer (the
uniform measure, invariant because the flow is incompressible) and from a uniform
orientation; only the orientation is not stationary, so a short ``transient``
(``DEFAULT_TRANSIENT`` = 5 time units, about 7 Lyapunov times) is discarded
while R turns onto the most expanding direction.  Without it the estimate
would be biased by c / time, c the offset of <ln|R(t)|> - lambda t reached after
the alignment; chapter 2 measures c (a few hundredths), so the transient matters
at the 1e-4 level for the default budget, and discarding it costs nothing.

Every numba kernel has a plain-NumPy reference (``*_reference``) next to it.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from lagpair._runtime.jit import jit
from lagpair import conventions as cv
from lagpair.model.flow import (FlowParams, check_flow_params, ou_advance, ou_series_reference, ou_stationary,
                   velocity_gradient_reference)
from lagpair.model.integrators import MAX_STAGES, RK4, SCHEMES, mid_amplitudes, pair_step, scheme_index, tangent_step
from lagpair.model.sampling import BLOCK, block_generator, blocks, draw_realization, for_each_block
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import (MIN_FLOWS, check_delta0, check_choice, check_count, check_int,
                         check_memory, check_multiple, check_nonnegative, check_positive, check_seed, fail)

__all__ = [
    "INTEGRATORS",
    "METHODS",
    "DEFAULT_TIME",
    "DEFAULT_SAMPLES",
    "DEFAULT_TRANSIENT",
    "DEFAULT_RENORM_TIME",
    "DEFAULT_PAIR_DELTA0",
    "Trajectory",
    "trajectory",
    "tangent_series",
    "tangent_series_reference",
    "pair_series",
    "pair_series_reference",
    "lyapunov_samples",
    "lyapunov_samples_reference",
    "lyapunov_estimate",
    "ftle_samples",
    "ftle_statistics",
    "separation_histories",
    "tracer_paths",
    "convergence_study",
    "mean_stderr",
    "flow_with_dt",
    "flow_realizations",
]

INTEGRATORS = SCHEMES
METHODS = ("tangent", "pair")

#: Default budget of :func:`lyapunov_estimate`: ``DEFAULT_SAMPLES`` independent
#: trajectories of ``DEFAULT_TIME`` time units each (after the transient).
DEFAULT_TIME = 400.0
DEFAULT_SAMPLES = 100
#: Discarded start of each trajectory, while R aligns with the expanding direction.
DEFAULT_TRANSIENT = 5.0
#: Renormalization interval of the pair method: delta0 grows by ~e^{1.4} ~ 4 in between.
DEFAULT_RENORM_TIME = 1.0
#: Separation of the renormalized pair method (``conventions.PAIR_DELTA0``, with its reason).
DEFAULT_PAIR_DELTA0 = cv.PAIR_DELTA0
#: Amplitude steps generated at once along a long trajectory.
CHUNK = 4096


def _scheme(integrator: str) -> int:
    return scheme_index(integrator)


class Trajectory(NamedTuple):
    """What the Lyapunov kernels take: the flow, the scheme and the budget of a trajectory (see :func:`trajectory`).

    kappa, L, sigma (4,), decay, noise, dt: the flow (``FlowParams``); scheme: the
    code of the integrator; n_steps: steps of a trajectory; count_from: the first
    counted step; delta0, n_renorm: the separation of the pair method and its
    renormalization interval in steps; chunk: amplitude steps generated at once.
    """

    kappa: float
    L: float
    sigma: np.ndarray
    decay: float
    noise: float
    dt: float
    scheme: int
    n_steps: int
    count_from: int
    delta0: float
    n_renorm: int
    chunk: int


def trajectory(fp: FlowParams, integrator: str, n_steps: int, count_from: int = 0, delta0: float = cv.PAIR_DELTA0,
               n_renorm: int | None = None, chunk: int = 4096) -> Trajectory:
    """The :class:`Trajectory` bundle of a flow, an integrator and a budget (n_renorm default: never before the end)."""
    return Trajectory(fp.kappa, fp.L, fp.sigma, fp.decay, fp.noise, fp.dt, _scheme(integrator), int(n_steps),
                      int(count_from), float(delta0), int(n_steps + 1 if n_renorm is None else n_renorm), int(chunk))


# ---------------------------------------------------------------------------
# a stretch of trajectory through a stored amplitude series (numba + reference)
# ---------------------------------------------------------------------------

@jit
def tangent_series(amps, traj, state, n_first, history):
    """Tangent dynamics through the ``len(amps) - 1`` steps of ``amps`` (n+1, 4, 2).

    Each step is :func:`lagpair.model.integrators.tangent_step` of ``traj.scheme`` (a code of
    ``integrators.SCHEMES``), R <- M R.  ``state`` = [x, y, rx, ry] is updated in
    place; ``n_first`` is the global index of the first step, and only the growth
    of steps with global index >= ``traj.count_from`` is counted (R is rescaled to unit
    length at step ``count_from``).  Returns the counted sum of ln|R| increments.
    R is rescaled whenever |R| > 1e100 (the dynamics is linear).  If ``history``
    has length n, ``history[i]`` receives ln(|R_{i+1}| / |R_i|) of step i.
    """
    kappa, dt, scheme, count_from = traj.kappa, traj.dt, traj.scheme, traj.count_from
    n_modes = amps.shape[1]
    Am = np.empty((n_modes, 2))
    U = np.empty((MAX_STAGES, 2, 1))
    G = np.empty((MAX_STAGES, 4, 1))
    x, y, rx, ry = state[0], state[1], state[2], state[3]
    total = 0.0
    record = history.shape[0] > 0
    r_before = math.sqrt(rx * rx + ry * ry)
    for i in range(amps.shape[0] - 1):
        if n_first + i == count_from:
            r = math.sqrt(rx * rx + ry * ry)
            rx /= r
            ry /= r
            r_before = 1.0
        if scheme == RK4:
            mid_amplitudes(amps[i], amps[i + 1], Am)
        x, y, M, _ = tangent_step(scheme, amps[i], Am, amps[i + 1], kappa, dt, x, y, U, G)
        rx, ry = M[0] * rx + M[1] * ry, M[2] * rx + M[3] * ry
        r2 = rx * rx + ry * ry
        if record:
            r_after = math.sqrt(r2)
            history[i] = math.log(r_after / r_before)
            r_before = r_after
        if r2 > 1e200:
            r = math.sqrt(r2)
            if n_first + i >= count_from:
                total += math.log(r)
            rx /= r
            ry /= r
            r_before = 1.0
    r = math.sqrt(rx * rx + ry * ry)
    if n_first + amps.shape[0] - 1 > count_from:
        total += math.log(r)
    # leave R of unit length so that the next chunk starts from |R| = 1
    state[0], state[1], state[2], state[3] = x, y, rx / r, ry / r
    return total


def _step_reference(field, A0, A1, dt, integrator, X, R):
    """One step of dX/dt, dR/dt = field(A, X, R) by ``integrator`` (amplitudes A0 -> A1; RK4 uses their mean at mid-step)."""
    if integrator == "euler":
        u, s = field(A0, X, R)
        return X + dt * u, R + dt * s
    if integrator == "heun":
        u1, s1 = field(A0, X, R)
        u2, s2 = field(A1, X + dt * u1, R + dt * s1)
        return X + 0.5 * dt * (u1 + u2), R + 0.5 * dt * (s1 + s2)
    Am = 0.5 * (A0 + A1)
    u1, s1 = field(A0, X, R)
    u2, s2 = field(Am, X + 0.5 * dt * u1, R + 0.5 * dt * s1)
    u3, s3 = field(Am, X + 0.5 * dt * u2, R + 0.5 * dt * s2)
    u4, s4 = field(A1, X + dt * u3, R + dt * s3)
    return X + dt / 6 * (u1 + 2 * u2 + 2 * u3 + u4), R + dt / 6 * (s1 + 2 * s2 + 2 * s3 + s4)


def _tangent_step_reference(A0, A1, k, dt, integrator, X, R):
    def field(A, X, R):  # tracer and tangent vector
        u, G = velocity_gradient_reference(A, X, k)
        return u, G @ R

    return _step_reference(field, A0, A1, dt, integrator, X, R)


def tangent_series_reference(amps, k, dt, integrator, x0, y0, theta, count_from=0):
    """Plain-NumPy reference of :func:`tangent_series` over a whole series from R = (cos theta, sin theta).

    Returns (counted ln growth, final X, per-step ln|R| increments).
    """
    X = np.array([x0, y0], dtype=float)
    R = np.array([np.cos(theta), np.sin(theta)])
    total, incr = 0.0, []
    for n in range(len(amps) - 1):
        if n == count_from:
            R = R / np.linalg.norm(R)
        r0 = np.linalg.norm(R)
        X, R = _tangent_step_reference(amps[n], amps[n + 1], k, dt, integrator, X, R)
        incr.append(np.log(np.linalg.norm(R) / r0))
        if n >= count_from:
            total += incr[-1]
    return total, X, np.array(incr)


@jit
def pair_series(amps, traj, state, n_first, history):
    """Two tracers through the ``len(amps) - 1`` steps of ``amps``; the renormalized pair method.

    ``state`` = [x1, y1, rx, ry] (R = X_2 - X_1) is updated in place.  After
    global step s (1-based: s = n_first + i + 1) with ``s % n_renorm == 0``,
    ``s == count_from`` or ``s == n_total``, the separation d = |R| is rescaled
    back to ``delta0`` and ln(d / delta0) is added to the returned sum if
    s > ``count_from``.  With ``n_renorm > n_total`` the pair is never rescaled
    before the end (the unrenormalized separation of a passive pair).  If
    ``history`` has length n, ``history[i]`` receives ln(|R_{i+1}| / |R_i|) of step i
    (before any rescaling); ``state`` then also ends with the largest |R| seen in
    ``state[4]`` if ``state`` has 5 entries.  n_total, delta0, n_renorm and count_from are those of ``traj``
    (:class:`Trajectory`: n_total = traj.n_steps).
    """
    kappa, dt, scheme, n_total = traj.kappa, traj.dt, traj.scheme, traj.n_steps
    delta0, n_renorm, count_from = traj.delta0, traj.n_renorm, traj.count_from
    n_modes = amps.shape[1]
    Am = np.empty((n_modes, 2))
    V = np.empty((MAX_STAGES, 2, 2))
    x, y, rx, ry = state[0], state[1], state[2], state[3]
    track_max = state.shape[0] > 4
    d_max = state[4] if track_max else 0.0
    total = 0.0
    record = history.shape[0] > 0
    d_before = math.sqrt(rx * rx + ry * ry)
    for i in range(amps.shape[0] - 1):
        if scheme == RK4:
            mid_amplitudes(amps[i], amps[i + 1], Am)
        x, y, rx, ry = pair_step(scheme, amps[i], Am, amps[i + 1], kappa, dt, x, y, rx, ry, 0.0, 0.0, 0.0, 0.0, V)
        s = n_first + i + 1
        d = math.sqrt(rx * rx + ry * ry)
        if track_max and d > d_max:
            d_max = d
        if record:
            history[i] = math.log(d / d_before)
        d_before = d
        if s % n_renorm == 0 or s == count_from or s == n_total:
            if s > count_from:
                total += math.log(d / delta0)
            rx *= delta0 / d
            ry *= delta0 / d
            d_before = delta0
    state[0], state[1], state[2], state[3] = x, y, rx, ry
    if track_max:
        state[4] = d_max
    return total


def _pair_step_reference(A0, A1, k, dt, integrator, X1, R):
    def field(A, X1, R):  # tracer 1 and the separation to tracer 2
        v1 = velocity_gradient_reference(A, X1, k)[0]
        v2 = velocity_gradient_reference(A, X1 + R, k)[0]
        return v1, v2 - v1

    return _step_reference(field, A0, A1, dt, integrator, X1, R)


def pair_series_reference(amps, k, dt, integrator, x0, y0, theta, delta0, n_renorm, count_from=0):
    """Plain-NumPy reference of :func:`pair_series` over a whole series from R = delta0 (cos theta, sin theta).

    Returns (counted sum of ln(d / delta0) at the renormalizations, largest |R|).
    """
    X1 = np.array([x0, y0], dtype=float)
    R = delta0 * np.array([np.cos(theta), np.sin(theta)])
    n_total = len(amps) - 1
    total, d_max = 0.0, 0.0
    for n in range(n_total):
        X1, R = _pair_step_reference(amps[n], amps[n + 1], k, dt, integrator, X1, R)
        s = n + 1
        d = np.linalg.norm(R)
        d_max = max(d_max, d)
        if s % n_renorm == 0 or s == count_from or s == n_total:
            if s > count_from:
                total += np.log(d / delta0)
            R = R * (delta0 / d)
    return total, d_max


# ---------------------------------------------------------------------------
# long trajectories from the stationary state (numba drivers)
# ---------------------------------------------------------------------------

@jit
def _block_samples(rng, count, method, traj, out, offset):
    """``count`` consecutive realizations of a block: out[offset + i] = ln growth / counted time."""
    L, sigma, decay, noise, dt = traj.L, traj.sigma, traj.decay, traj.noise, traj.dt
    n_steps, n_count_from, delta0, chunk = traj.n_steps, traj.count_from, traj.delta0, traj.chunk
    buf = np.empty((chunk + 1, sigma.shape[0], 2))
    state = np.empty(4)
    empty = np.empty(0)
    for i in range(count):
        # the order of draw_realization: x0, y0, theta, then A_0 .. A_{n_steps}
        x0 = L * rng.random()
        y0 = L * rng.random()
        theta = 2.0 * np.pi * rng.random()
        ou_stationary(rng, sigma, buf[0])
        state[0] = x0
        state[1] = y0
        if method == 0:
            state[2] = np.cos(theta)
            state[3] = np.sin(theta)
        else:
            state[2] = delta0 * np.cos(theta)
            state[3] = delta0 * np.sin(theta)
        done = 0
        total = 0.0
        while done < n_steps:
            m_steps = min(chunk, n_steps - done)
            part = buf[: m_steps + 1]
            ou_advance(rng, sigma, decay, noise, part)
            if method == 0:
                total += tangent_series(part, traj, state, done, empty)
            else:
                total += pair_series(part, traj, state, done, empty)
            for m in range(sigma.shape[0]):
                buf[0, m, 0] = buf[m_steps, m, 0]
                buf[0, m, 1] = buf[m_steps, m, 1]
            done += m_steps
        out[offset + i] = total / ((n_steps - n_count_from) * dt)


def flow_with_dt(flow, dt) -> FlowParams:
    """``flow`` (default: the paper's FlowParams) with its time step set to ``dt``, validated."""
    if flow is None:
        flow = FlowParams()
    if not isinstance(flow, FlowParams):
        fail("flow", "must be a FlowParams", type(flow).__name__)
    return check_flow_params(replace(flow, dt=check_positive("dt", dt)))


def _finite(name, out):
    """The guard behind the bounds: refuse non-finite growth rates rather than return them."""
    if not np.isfinite(out).all():
        fail(name, "must give finite growth rates (the integration overflows: bring dt, u_rms, L closer to "
                   "the paper's)", "non-finite rates")
    return out


def lyapunov_samples(method: str = "tangent", time: float = DEFAULT_TIME, samples: int = DEFAULT_SAMPLES,
                     seed: int = 0, dt: float = cv.DT, integrator: str = cv.INTEGRATOR, *,
                     transient: float = DEFAULT_TRANSIENT, delta0: float = DEFAULT_PAIR_DELTA0,
                     renorm_time: float = DEFAULT_RENORM_TIME, flow: FlowParams | None = None,
                     start: int = 0) -> np.ndarray:
    """Per-sample growth rates (samples,): ln growth over ``time`` after ``transient``, divided by ``time``.

    Sample i (``start <= i < start + samples``, ``start`` a multiple of
    ``sampling.BLOCK``) is realization i of stream "lyapunov" with
    ``(transient + time) / dt`` steps.  ``method="tangent"``: tangent dynamics
    (Benettin); ``"pair"``: two tracers at ``delta0`` renormalized every
    ``renorm_time``.  ``flow`` gives L, tau_f, u_rms (its dt is replaced by ``dt``).
    The mean over samples estimates lambda (Sec. 2.1).
    """
    check_choice("method", method, METHODS)
    fp = flow_with_dt(flow, dt)
    n_time = check_multiple("time", time, fp.dt)
    transient = check_nonnegative("transient", transient)
    n_transient = 0 if transient == 0 else check_multiple("transient", transient, fp.dt)
    samples = check_count("samples", samples)
    check_memory("samples", samples, 16, split="split the samples into calls with start = multiples of 256")
    seed = check_seed("seed", seed)
    traj = trajectory(fp, integrator, n_transient + n_time, n_transient, check_delta0(delta0, fp.L),
                      check_multiple("renorm_time", renorm_time, fp.dt), CHUNK)
    start = check_int("start", start, 0)
    if start % BLOCK:
        raise ValueError(f"start must be a multiple of the block size {BLOCK}, got {start}")
    out = np.empty(samples)
    method_code = METHODS.index(method)

    def run(rng, offset, count):
        _block_samples(rng, count, method_code, traj, out, offset)

    for_each_block(samples, seed, "lyapunov", start, run)
    return _finite("samples", out)


def lyapunov_samples_reference(method="tangent", time=1.0, samples=2, seed=0, dt=cv.DT, integrator=cv.INTEGRATOR,
                               *, transient=0.0, delta0=DEFAULT_PAIR_DELTA0, renorm_time=DEFAULT_RENORM_TIME, flow=None):
    """Plain-NumPy reference of :func:`lyapunov_samples` (first block only; slow, for tests)."""
    fp = flow_with_dt(flow, dt)
    n_time = int(round(time / fp.dt))
    n_transient = int(round(transient / fp.dt))
    n_renorm = int(round(renorm_time / fp.dt))
    rng = block_generator(seed, "lyapunov", 0)
    out = np.empty(samples)
    for i in range(samples):
        x0, y0, theta = fp.L * rng.random(), fp.L * rng.random(), 2 * np.pi * rng.random()
        amps = ou_series_reference(rng, n_transient + n_time, fp.sigma, fp.decay, fp.noise)
        if method == "tangent":
            total = tangent_series_reference(amps, fp.k, fp.dt, integrator, x0, y0, theta, n_transient)[0]
        else:
            total = pair_series_reference(amps, fp.k, fp.dt, integrator, x0, y0, theta, delta0, n_renorm,
                                          n_transient)[0]
        out[i] = total / (n_time * fp.dt)
    return out


def lyapunov_estimate(method: str = "tangent", time: float | None = None, samples: int | None = None,
                      seed: int = 0, dt: float = cv.DT, integrator: str = cv.INTEGRATOR, *,
                      transient: float = DEFAULT_TRANSIENT, delta0: float = DEFAULT_PAIR_DELTA0,
                      renorm_time: float = DEFAULT_RENORM_TIME, flow: FlowParams | None = None) -> dict:
    """The Lyapunov exponent lambda (Sec. 2.1, paper value ~1.4) with its standard error, JSON-ready.

    Mean of :func:`lyapunov_samples` over ``samples`` independent trajectories of
    ``time`` time units (defaults ``DEFAULT_SAMPLES``, ``DEFAULT_TIME``); the
    standard error is the sample std / sqrt(samples).  Entry point of
    ``python -m lagpair lyapunov``.

    Parameters
    ----------
    method : {"tangent", "pair"}
        The tangent estimate (Benettin: a tangent vector R with dR/dt = G R along a tracer) or two tracers
        at separation ``delta0``, renormalized every ``renorm_time``.
    time : float, optional
        Length of each trajectory after the transient (default ``DEFAULT_TIME`` = 400).
    samples : int, optional
        Independent trajectories, >= 2 (default ``DEFAULT_SAMPLES`` = 100).
    seed : int, default 0
        Seed of the trajectories (stream "lyapunov").
    dt : float, default 0.01
        Time step (ignored when ``flow`` is given).
    integrator : str, default "heun"
        The time stepper, one of ``integrators.SCHEMES``.
    transient : float, default 5.0
        Time discarded at the start of each trajectory.
    delta0 : float, default 1e-6
        Separation of the two tracers (``method="pair"``).
    renorm_time : float, default 1.0
        Time between renormalizations (``method="pair"``).
    flow : FlowParams, optional
        The flow (default: the paper's, with ``dt``).

    Returns
    -------
    dict
        ``"lambda"`` and its ``"stderr"``, with every input that made them (JSON-ready).

    Raises
    ------
    ValueError
        If the method, a time, the samples, the seed or the integrator is invalid (the message names it).

    Examples
    --------
    >>> import lagpair as lp
    >>> est = lp.lyapunov_estimate(time=20.0, samples=16, seed=1)
    >>> sorted(est)[:4]
    ['L', 'dt', 'integrator', 'lambda']
    >>> bool(abs(est["lambda"] - 1.4) < 4 * est["stderr"])  # the paper's value
    True
    """
    check_choice("method", method, METHODS)
    time = DEFAULT_TIME if time is None else time
    samples = DEFAULT_SAMPLES if samples is None else check_count("samples", samples, MIN_FLOWS)
    rates = lyapunov_samples(method, time, samples, seed, dt, integrator, transient=transient, delta0=delta0,
                             renorm_time=renorm_time, flow=flow)
    lam, se = mean_stderr(rates)
    fp = flow_with_dt(flow, dt)
    out = {"lambda": lam, "stderr": se, "method": method, "time": float(time), "samples": int(samples),
           "seed": int(seed), "dt": float(fp.dt), "integrator": integrator, "transient": float(transient),
           "L": fp.L, "tau_f": fp.tau_f, "u_rms": fp.u_rms}
    if method == "pair":
        out.update({"delta0": float(delta0), "renorm_time": float(renorm_time)})
    return out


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
    fp = flow_with_dt(flow, dt)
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

def flow_realizations(samples, seed, n_steps, fp):
    """Yield (x0, y0, theta, amps) of realizations 0.. of stream "lyapunov" (draw_realization order)."""
    amps = np.empty((n_steps + 1, fp.sigma.size, 2))
    for b, _first, count in blocks(samples):
        rng = block_generator(seed, "lyapunov", b)
        for _ in range(count):
            x0, y0, theta = draw_realization(rng, fp.L, fp.sigma, fp.decay, fp.noise, amps)
            yield x0, y0, theta, amps


def separation_histories(delta0s, samples: int = 200, time: float = 15.0, seed: int = 0, dt: float = cv.DT,
                         integrator: str = cv.INTEGRATOR, *, flow: FlowParams | None = None) -> dict:
    """ln delta(t) of unrenormalized tracer pairs, and the tangent prediction, on the same flows.

    For each realization (stream "lyapunov", ``time / dt`` steps) and each initial
    separation in ``delta0s``, a pair starts at X and X + delta0 (cos theta, sin theta);
    the tangent vector starts along the same direction.  Returns a dict with
    ``t`` (n+1,), ``log_sep`` (D, samples, n+1) = ln delta(t), ``log_tangent``
    (samples, n+1) = ln|R(t)| (|R(0)| = 1), ``delta0s``.
    """
    fp = flow_with_dt(flow, dt)
    n_steps = check_multiple("time", time, fp.dt)
    samples = check_int("samples", samples, 1)
    traj = trajectory(fp, integrator, n_steps)
    d0 = np.array([check_positive("delta0s", d) for d in np.atleast_1d(delta0s)])
    log_sep = np.zeros((d0.size, samples, n_steps + 1))
    log_tan = np.zeros((samples, n_steps + 1))
    hist = np.empty(n_steps)
    for i, (x0, y0, theta, amps) in enumerate(flow_realizations(samples, check_seed("seed", seed), n_steps, fp)):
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
