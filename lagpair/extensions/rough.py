r"""The rough flow: a synthetic Kolmogorov flow of many shells, its pair, and its scaling laws measured.

**The flow.**  The stream function is a sum over shells :math:`n = 0, \dots, N-1` of wave numbers
:math:`k_n = k_0 2^n`, each shell the smooth flow of Eq. (streamfunction) scaled to its wave number:

.. math::  \psi(\mathbf x, t) = \sum_{n=0}^{N-1} \sum_{\mathbf k\in\mathcal K_n}
           \mathrm{Re}\,[A(\mathbf k,t)\, e^{i\mathbf k\cdot\mathbf x}], \qquad
           \mathbf u = (\partial_y\psi, -\partial_x\psi),      \qquad\qquad (\text{rough-psi})

with :math:`\mathcal K_n = 2^n\,\mathcal R(n\alpha)\,\mathcal K` (the paper's four wave vectors times
:math:`2^n`, rotated by :math:`n\alpha`, ``conventions.ROUGH_ROTATION``), and :math:`A_r, A_i` of each mode
independent OU processes (Eq. Amplitudes) of correlation time and stationary std

.. math::  \tau_n = \tau_f\,(k_n/k_0)^{-2/3}, \qquad
           \sigma(\mathbf k) = \frac{u_n}{\sqrt2\,|\mathbf k|}, \quad u_n = u_{rms}\,(k_n/k_0)^{-1/3}
           \qquad\qquad (\text{rough-shells})

so that each Cartesian velocity component of shell n has variance :math:`u_n^2` (the smooth flow's
normalization, :mod:`lagpair.model.flow`), the energy spectrum is :math:`E(k)\propto k^{-5/3}`, the
second-order structure function :math:`S_2(r)\propto r^{2/3}` for :math:`1/k_{N-1} \ll r \ll 1/k_0`, and
the flow is smooth below :math:`1/k_{N-1}`.  Shell 0 is the smooth flow itself: with one shell this module
draws the same random numbers in the same order as :func:`lagpair.model.sampling.draw_realization`, and
the amplitudes are the smooth flow's bit for bit.  Every choice is in :mod:`lagpair.conventions`
(the section "The rough flow").

**The pair** (:func:`pair_kernel`).  Two tracers at separation :math:`\mathbf R`, integrated by Heun's
scheme (``conventions.INTEGRATOR``) with the amplitudes at :math:`A_n` and :math:`A_{n+1}`, either in the
**frame of the pair** (``"pair"``, the default): the tracers at :math:`\mathbf c \mp \mathbf R/2`, the
midpoint frozen, :math:`\dot{\mathbf R} = \mathbf u(\mathbf c + \mathbf R/2) - \mathbf u(\mathbf c - \mathbf R/2)`
(Eq. rough-pair), so that no shell sweeps the pair through the others; or in the **lab frame** (``"lab"``):
:math:`\dot{\mathbf X}_1 = \mathbf u(\mathbf X_1)`, :math:`\dot{\mathbf R} = \mathbf u(\mathbf X_1 + \mathbf R)
- \mathbf u(\mathbf X_1)`, the naive kinematic simulation (``conventions.ROUGH_FRAME`` gives the reason).

**The window** (:func:`window_pair_kernel`, ``conventions.ROUGH_WINDOW``).  The shells much finer than the
separation r act on the pair as small fast kicks; the pair is carried by the shells

.. math::  n \le n_r + w, \qquad n_r = \mathrm{round}\,\log_2\frac{1}{k_0 r},      \qquad\qquad (\text{rough-window})

at the time step of the finest of them, each shell's amplitudes advanced by the exact OU update over the
time since the window last held it (the OU process sampled at the times used, so nothing is approximated
but the left-out shells).  The cost of a step then grows with the shells above the pair, not below it.

**The laws** (each an estimate with its error; fits by :func:`lagpair.control.stats.fit_line`):

* :func:`energy_spectrum`: :math:`E(k_n)` per octave from the sampled amplitudes, its slope (-5/3);
* :func:`structure_function`:
  :math:`S_2(r) = \langle|\mathbf u(\mathbf x + \mathbf r) - \mathbf u(\mathbf x)|^2\rangle`, its exponent (2/3);
* :func:`fsle`: the finite-size Lyapunov exponent :math:`\lambda(\delta) = \ln\rho / \langle T_\rho(\delta)\rangle`
  (Eq. fsle), :math:`T_\rho(\delta)` the time for a separation to grow from :math:`\delta` to
  :math:`\rho\delta`; its slope in the inertial range (-2/3) and its plateau below :math:`1/k_{N-1}`, the
  Lyapunov exponent of the smooth scales;
* :func:`pair_dispersion`: :math:`\langle r^2(t)\rangle` and its exponent (Richardson: 3);
* :func:`shell_statistics`: each shell's rms and correlation time against the set values.

**Random numbers.**  A pair (or a field sample) i is drawn from block ``i // sampling.BLOCK`` of stream
``conventions.ROUGH_STREAM`` (``ROUGH_FIELD_STREAM`` for field samples), in a fixed order: a result does not
depend on how the pairs are split into blocks, and every construction sees the same flows.

Every numba kernel has a plain-NumPy reference (``*_reference``) next to it.  The kernels take sines and
cosines from :func:`lagpair._runtime.mathfn.sincos` (about a quarter faster per pair step than the C
library's, ``benchmarks/bench_rough.py``) wherever the phase :math:`|\mathbf k\cdot\mathbf x|` is below its
accurate range 1e5, and from ``np.sin``, ``np.cos`` beyond (a tracer of the lab frame wanders that far): they
agree with the references to round-off, not bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lagpair import conventions as cv
from lagpair._runtime.checks import check_choice, check_in_range, check_int, check_positive, check_seed, fail
from lagpair._runtime.jit import jit, jit_inline
from lagpair._runtime.mathfn import ACCURATE_BELOW, sincos
from lagpair.control.stats import LineFit, fit_line, jackknife_stderr, mean_stderr, ratio_stderr
from lagpair.model.flow import WAVE_NUMBERS, ou_update, velocity_gradient_reference
from lagpair.model.sampling import BLOCK, draw_start, for_each_block

__all__ = [
    "RoughParams", "shell_wave_vectors", "rough_velocity", "rough_velocity_gradient", "rough_velocity_reference",
    "rough_velocity_gradient_reference", "rough_stationary", "rough_ou_step", "rough_ou_series",
    "rough_ou_series_reference", "pair_kernel", "pair_kernel_reference", "pair_samples", "PairSamples",
    "ShellStatistics", "shell_statistics", "LawFit", "energy_spectrum", "structure_function", "FSLE", "fsle",
    "Dispersion", "pair_dispersion", "episode_steps", "MAX_SHELLS", "pair_shell", "window_pair_kernel",
    "window_pair_kernel_reference", "window_start", "window_ahead", "window_accept", "window_velocities", "WindowShellsReference",
]

#: At most this many shells: k_{N-1} / k_0 = 2^23 is beyond any range a double-precision pair can resolve.
MAX_SHELLS = 24
#: Frame codes of the kernels (``conventions.ROUGH_FRAMES``).
PAIR_FRAME, LAB_FRAME = 0, 1


@dataclass(frozen=True)
class RoughParams:
    """The rough flow of Eqs. (rough-psi, rough-shells) and its time step.

    Parameters
    ----------
    n_shells : int, default ``conventions.ROUGH_SHELLS`` (12)
        Number of shells N, in [1, 24].
    L : float, default 1.0
        The smooth flow's period; k_0 = 2 pi / L (``conventions.rough_k0``), > 0.
    u_rms : float, default 1.0
        Velocity-component rms of shell 0, > 0.
    tau_f : float, default 1.0
        Correlation time of shell 0's amplitudes, > 0.
    dt : float or None
        Time step of the amplitudes and of the pair; None: ``conventions.ROUGH_DT_FRACTION`` times the
        smallest shell's correlation time (0.01 for one shell, the smooth flow's).

    Raises
    ------
    ValueError
        If a parameter is out of its range (the message names it).
    """

    n_shells: int = cv.ROUGH_SHELLS
    L: float = cv.L_FLOW
    u_rms: float = cv.U_RMS
    tau_f: float = cv.TAU_F
    dt: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "n_shells", check_int("n_shells", self.n_shells, 1, MAX_SHELLS))
        for name in ("L", "u_rms", "tau_f"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        if self.dt is None:
            object.__setattr__(self, "dt", float(cv.ROUGH_DT_FRACTION * self.tau_shell[-1]))
        else:
            object.__setattr__(self, "dt", check_positive("dt", self.dt))
            if self.dt > self.tau_shell[-1]:
                fail("dt", f"must be <= the smallest shell's correlation time {self.tau_shell[-1]:.3g}", self.dt)

    @property
    def k0(self) -> float:
        """k_0 = 2 pi / L."""
        return cv.rough_k0(self.L)

    @property
    def k_shell(self) -> np.ndarray:
        """k_n = k_0 2^n, shape (N,)."""
        return self.k0 * 2.0 ** np.arange(self.n_shells)

    @property
    def u_shell(self) -> np.ndarray:
        """u_n = u_rms (k_n / k_0)^(-1/3), each shell's velocity-component rms (Eq. rough-shells), shape (N,)."""
        return self.u_rms * 2.0 ** (cv.ROUGH_RMS_EXPONENT * np.arange(self.n_shells))

    @property
    def tau_shell(self) -> np.ndarray:
        """tau_n = tau_f (k_n / k_0)^(-2/3), each shell's correlation time (Eq. rough-shells), shape (N,)."""
        return self.tau_f * 2.0 ** (cv.ROUGH_TAU_EXPONENT * np.arange(self.n_shells))

    @property
    def eddy_time(self) -> np.ndarray:
        """1 / (k_n u_n), each shell's eddy time, shape (N,)."""
        return 1.0 / (self.k_shell * self.u_shell)

    @property
    def k(self) -> np.ndarray:
        """The wave vectors of every shell, shape (N, 4, 2) (:func:`shell_wave_vectors`)."""
        return shell_wave_vectors(self.n_shells, self.L)

    @property
    def sigma(self) -> np.ndarray:
        """sigma(k) = u_n / (sqrt(2) |k|), stationary std of A_r and A_i of each mode, shape (N, 4)."""
        return self.u_shell[:, None] / (np.sqrt(2.0) * np.sqrt((self.k**2).sum(-1)))

    @property
    def decay(self) -> np.ndarray:
        """exp(-dt / tau_n), the OU factor of one step of each shell, shape (N,)."""
        return np.exp(-self.dt / self.tau_shell)

    @property
    def noise(self) -> np.ndarray:
        """sqrt(1 - exp(-2 dt / tau_n)), the OU noise factor of each shell (times sigma(k)), shape (N,)."""
        return np.sqrt(-np.expm1(-2.0 * self.dt / self.tau_shell))

    def kernel_args(self) -> tuple:
        """(L, k, sigma, decay, noise, dt): what the kernels take, unpacked once."""
        return (self.L, np.ascontiguousarray(self.k), np.ascontiguousarray(self.sigma), self.decay, self.noise,
                self.dt)


def shell_wave_vectors(n_shells: int, L: float = cv.L_FLOW) -> np.ndarray:
    """K_n = 2^n R(n alpha) K for n < n_shells (Eq. rough-psi), shape (n_shells, 4, 2); shell 0 is the smooth K."""
    n_shells = check_int("n_shells", n_shells, 1, MAX_SHELLS)
    base = WAVE_NUMBERS * cv.rough_k0(L)
    out = np.empty((n_shells, 4, 2))
    for n in range(n_shells):
        a = n * cv.ROUGH_ROTATION
        c, s = math.cos(a), math.sin(a)
        rotated = base @ np.array([[c, s], [-s, c]]) if n else base
        out[n] = 2.0**n * rotated
    return out


# ---------------------------------------------------------------------------
# velocity and gradient
# ---------------------------------------------------------------------------

def rough_velocity_gradient_reference(A, x, k):
    """Velocity u (..., 2) and gradient G (..., 2, 2) of Eq. (rough-psi) at points x (..., 2); A, k (N, 4, 2).

    The sum over shells is the smooth flow's sum over modes
    (:func:`lagpair.model.flow.velocity_gradient_reference`) over all N x 4 modes at once.
    """
    A = np.asarray(A, dtype=float)
    k = np.asarray(k, dtype=float)
    return velocity_gradient_reference(A.reshape(-1, 2), x, k.reshape(-1, 2))


def rough_velocity_reference(A, x, k):
    """Velocity u (..., 2) of Eq. (rough-psi) at points x (..., 2)."""
    return rough_velocity_gradient_reference(A, x, k)[0]


@jit_inline
def _sincos(theta):
    """(sin theta, cos theta): :func:`lagpair._runtime.mathfn.sincos` within its accurate range, libm's beyond."""
    if abs(theta) < ACCURATE_BELOW:
        return sincos(theta)
    return np.sin(theta), np.cos(theta)


@jit
def rough_velocity_gradient(A, k, x, y):
    """numba kernel of :func:`rough_velocity_gradient_reference` at one point: (u_x, u_y, G_00, G_01, G_10, G_11).

    With theta = k.x, w = A_r sin(theta) + A_i cos(theta) and dw its theta-derivative,
    u = (-sum k_y w, sum k_x w) and G_ij = du_i/dx_j (Eq. rough-psi).
    """
    ux = uy = g00 = g01 = g10 = g11 = 0.0
    for n in range(k.shape[0]):
        for m in range(k.shape[1]):
            kx, ky = k[n, m, 0], k[n, m, 1]
            theta = kx * x + ky * y
            s, c = _sincos(theta)
            w = A[n, m, 0] * s + A[n, m, 1] * c
            d = A[n, m, 0] * c - A[n, m, 1] * s
            ux -= ky * w
            uy += kx * w
            g00 -= ky * kx * d
            g01 -= ky * ky * d
            g10 += kx * kx * d
            g11 += kx * ky * d
    return ux, uy, g00, g01, g10, g11


@jit_inline
def rough_velocity(A, k, x, y):
    """numba kernel: the velocity (u_x, u_y) of Eq. (rough-psi) at one point (no gradient computed): the
    window of every shell."""
    return _window_velocity(A, k, k.shape[0] - 1, x, y)


# ---------------------------------------------------------------------------
# OU amplitudes of every shell
# ---------------------------------------------------------------------------

@jit
def rough_stationary(rng, sigma, A):
    """Fill A (N, 4, 2) with a draw of the stationary law N(0, sigma^2), shell by shell, mode by mode.

    For one shell these are the numbers of :func:`lagpair.model.flow.ou_stationary`.
    """
    for n in range(sigma.shape[0]):
        for m in range(sigma.shape[1]):
            for r in range(2):
                A[n, m, r] = sigma[n, m] * rng.standard_normal()


@jit
def rough_ou_step(rng, sigma, decay, noise, A0, A1):
    """A1 = the exact OU update of A0 (Eq. Amplitudes) with each shell's decay and noise, normals in order."""
    for n in range(sigma.shape[0]):
        for m in range(sigma.shape[1]):
            noise_sigma = noise[n] * sigma[n, m]
            for r in range(2):
                A1[n, m, r] = ou_update(A0[n, m, r], rng.standard_normal(), decay[n], noise_sigma)


@jit
def rough_ou_series(rng, sigma, decay, noise, out):
    """numba kernel: fill ``out`` (n_steps + 1, N, 4, 2) with a stationary OU series of every shell."""
    rough_stationary(rng, sigma, out[0])
    for i in range(out.shape[0] - 1):
        rough_ou_step(rng, sigma, decay, noise, out[i], out[i + 1])
    return out


def rough_ou_series_reference(rng, n_steps, sigma, decay, noise):
    """Plain-NumPy reference of :func:`rough_ou_series`: (n_steps + 1, N, 4, 2), the normals drawn one by one."""
    sigma = np.asarray(sigma, dtype=float)
    out = np.empty((n_steps + 1,) + sigma.shape + (2,))
    for n in range(sigma.shape[0]):
        for m in range(sigma.shape[1]):
            for r in range(2):
                out[0, n, m, r] = sigma[n, m] * rng.standard_normal()
    for i in range(n_steps):
        for n in range(sigma.shape[0]):
            for m in range(sigma.shape[1]):
                noise_sigma = noise[n] * sigma[n, m]
                for r in range(2):
                    out[i + 1, n, m, r] = decay[n] * out[i, n, m, r] + noise_sigma * rng.standard_normal()
    return out


# ---------------------------------------------------------------------------
# the pair
# ---------------------------------------------------------------------------

@jit_inline
def _tracers(frame, cx, cy, x1, y1, rx, ry):
    """The two tracers' positions: c -+ R/2 in the frame of the pair, X_1 and X_1 + R in the lab frame."""
    if frame == PAIR_FRAME:
        return cx - 0.5 * rx, cy - 0.5 * ry, cx + 0.5 * rx, cy + 0.5 * ry
    return x1, y1, x1 + rx, y1 + ry


@jit
def pair_kernel(rng, L, k, sigma, decay, noise, dt, frame, delta0, n_steps, thresholds, record_steps,
                exit_steps, r2, A0, A1):
    """numba kernel: one pair of Eq. (rough-pair) by Heun's scheme, from its draws of ``rng``.

    Draws x0, y0, theta (:func:`lagpair.model.sampling.draw_start`: the midpoint, or X_1 in the lab frame,
    and the direction of R(0) = delta0 (cos theta, sin theta)), then the stationary amplitudes and one
    OU step per time step.  ``exit_steps`` (J,) receives, for each threshold (increasing), the first step
    at whose end |R| >= threshold (-1 if never); ``r2`` (T,) the value of |R|^2 at the end of each step of
    ``record_steps`` (increasing, int64; step 0 is the start).  With thresholds and no records the pair
    stops as soon as it passes the last threshold; otherwise it runs ``n_steps``.  A0, A1 (N, 4, 2) are
    scratch.  Returns the number of steps taken.
    """
    x0, y0, theta = draw_start(rng, L)
    rough_stationary(rng, sigma, A0)
    rx, ry = delta0 * np.cos(theta), delta0 * np.sin(theta)
    x1, y1 = x0, y0
    n_thr = thresholds.shape[0]
    n_rec = record_steps.shape[0]
    for j in range(n_thr):
        exit_steps[j] = -1
    j = 0
    i_rec = 0
    while i_rec < n_rec and record_steps[i_rec] == 0:
        r2[i_rec] = rx * rx + ry * ry
        i_rec += 1
    half = 0.5 * dt
    step = 0
    while step < n_steps:
        rough_ou_step(rng, sigma, decay, noise, A0, A1)
        ax, ay, bx, by = _tracers(frame, x0, y0, x1, y1, rx, ry)
        u1x, u1y = rough_velocity(A0, k, ax, ay)
        u2x, u2y = rough_velocity(A0, k, bx, by)
        v1x, v1y = u2x - u1x, u2y - u1y
        px, py = rx + dt * v1x, ry + dt * v1y
        ax, ay, bx, by = _tracers(frame, x0, y0, x1 + dt * u1x, y1 + dt * u1y, px, py)
        w1x, w1y = rough_velocity(A1, k, ax, ay)
        w2x, w2y = rough_velocity(A1, k, bx, by)
        x1 += half * (u1x + w1x)
        y1 += half * (u1y + w1y)
        rx += half * (v1x + (w2x - w1x))
        ry += half * (v1y + (w2y - w1y))
        step += 1
        for r in range(A0.shape[0]):
            for m in range(A0.shape[1]):
                A0[r, m, 0] = A1[r, m, 0]
                A0[r, m, 1] = A1[r, m, 1]
        rr = rx * rx + ry * ry
        while j < n_thr and rr >= thresholds[j] * thresholds[j]:
            exit_steps[j] = step
            j += 1
        while i_rec < n_rec and record_steps[i_rec] == step:
            r2[i_rec] = rr
            i_rec += 1
        if n_thr > 0 and n_rec == 0 and j == n_thr:
            break
    return step


def pair_kernel_reference(rng, params: RoughParams, frame: str, delta0: float, n_steps: int, thresholds,
                          record_steps):
    """Plain-NumPy reference of :func:`pair_kernel`: returns (exit_steps (J,), r2 (T,), steps taken).

    The same draws in the same order, the velocity from :func:`rough_velocity_reference`.
    """
    L, k, sigma, decay, noise, dt = params.kernel_args()
    thresholds = np.asarray(thresholds, dtype=float)
    record_steps = np.asarray(record_steps, dtype=np.int64)
    x0, y0, theta = L * rng.random(), L * rng.random(), 2.0 * np.pi * rng.random()
    A0 = np.empty(sigma.shape + (2,))
    for n in range(sigma.shape[0]):
        for m in range(sigma.shape[1]):
            for r in range(2):
                A0[n, m, r] = sigma[n, m] * rng.standard_normal()
    c = np.array([x0, y0])
    R = delta0 * np.array([np.cos(theta), np.sin(theta)])
    X1 = c.copy()

    def tracers(X1, R):
        return (c - 0.5 * R, c + 0.5 * R) if frame == "pair" else (X1, X1 + R)

    exit_steps = np.full(thresholds.size, -1, dtype=np.int64)
    r2 = np.empty(record_steps.size)
    r2[record_steps == 0] = R @ R
    j = 0
    step = 0
    while step < n_steps:
        A1 = np.empty_like(A0)
        for n in range(sigma.shape[0]):
            for m in range(sigma.shape[1]):
                for r in range(2):
                    A1[n, m, r] = decay[n] * A0[n, m, r] + noise[n] * sigma[n, m] * rng.standard_normal()
        a, b = tracers(X1, R)
        u1, u2 = rough_velocity_reference(A0, np.stack([a, b]), k)
        v1 = u2 - u1
        a, b = tracers(X1 + dt * u1, R + dt * v1)
        w1, w2 = rough_velocity_reference(A1, np.stack([a, b]), k)
        X1 = X1 + 0.5 * dt * (u1 + w1)
        R = R + 0.5 * dt * (v1 + (w2 - w1))
        A0 = A1
        step += 1
        rr = R @ R
        while j < thresholds.size and rr >= thresholds[j] ** 2:
            exit_steps[j] = step
            j += 1
        r2[record_steps == step] = rr
        if thresholds.size and record_steps.size == 0 and j == thresholds.size:
            break
    return exit_steps, r2, step


class PairSamples(NamedTuple):
    """Pairs of :func:`pair_samples`: exit_times (P, J) (NaN where a threshold was not reached), r2 (P, T),
    steps (P,) taken, the thresholds (J,), the record times (T,), the finest time step dt and the window."""

    exit_times: np.ndarray
    r2: np.ndarray
    steps: np.ndarray
    thresholds: np.ndarray
    times: np.ndarray
    dt: float
    window: int | None


def _check_frame(frame) -> int:
    return cv.ROUGH_FRAMES.index(check_choice("frame", frame, cv.ROUGH_FRAMES))


def _check_increasing(name, values, dtype=float, minimum=0.0):
    values = np.asarray(values, dtype=dtype)
    if values.ndim != 1 or not np.all(np.isfinite(values)) or np.any(values < minimum) or np.any(np.diff(values) <= 0):
        fail(name, f"must be a 1-d increasing array of finite values >= {minimum:g}", values)
    return values


def pair_samples(params: RoughParams, n_pairs: int, seed: int, *, delta0: float, t_max: float,
                 thresholds=(), record_times=(), frame: str = cv.ROUGH_FRAME, window: int | None = None,
                 start: int = 0) -> PairSamples:
    """Pairs start, ..., start + n_pairs - 1 of stream ``ROUGH_STREAM`` (Eq. rough-pair), each for t_max at most.

    ``thresholds`` (increasing, > delta0): the separations whose first passage is recorded (then a pair
    stops after the last unless ``record_times`` asks for more); ``record_times`` (increasing; multiples of
    dt without a window): when |R|^2 is recorded.  ``window``: None, every shell at the finest shell's step
    (:func:`pair_kernel`); an integer w >= 0, the shells up to w below the separation's shell, at the step
    of the finest of them (:func:`window_pair_kernel`).  Identical bits however the pairs are split into
    blocks (``start`` a multiple of ``sampling.BLOCK``).
    """
    if not isinstance(params, RoughParams):
        fail("params", "must be a RoughParams", type(params).__name__)
    n_pairs = check_int("n_pairs", n_pairs, 1)
    seed = check_seed("seed", seed)
    code = _check_frame(frame)
    delta0 = check_in_range("delta0", delta0, 0.0, params.L, low_open=True)
    t_max = check_positive("t_max", t_max)
    n_steps = int(round(t_max / params.dt))
    if n_steps < 1 or n_steps > 10**9:
        fail("t_max", f"must be 1 to 1e9 time steps dt = {params.dt:.3g}", t_max)
    if window is not None:
        window = check_int("window", window, 0, MAX_SHELLS)
    thresholds = _check_increasing("thresholds", thresholds, minimum=delta0) if len(thresholds) else np.empty(0)
    times = _check_increasing("record_times", record_times) if len(record_times) else np.empty(0)
    record_steps = np.round(times / params.dt).astype(np.int64)
    if window is None and times.size and (
            np.any(np.abs(record_steps * params.dt - times) > 1e-9 * np.maximum(times, params.dt))
            or record_steps[-1] > n_steps):
        fail("record_times", f"must be whole multiples of dt = {params.dt:.6g} within t_max", record_times)
    if times.size and times[-1] > n_steps * params.dt * (1 + 1e-12):
        fail("record_times", f"must be within t_max = {t_max:g} (rounded to {n_steps} steps dt)", record_times)
    start = check_int("start", start, 0)
    if start % BLOCK:
        fail("start", f"must be a multiple of the block size {BLOCK}", start)
    L, k, sigma, decay, noise, dt = params.kernel_args()
    tau = params.tau_shell
    dt_shell = dt * tau / tau[-1]
    exit_steps = np.empty((n_pairs, thresholds.size), dtype=np.int64)
    exit_times = np.empty((n_pairs, thresholds.size))
    r2 = np.empty((n_pairs, times.size))
    steps = np.empty(n_pairs, dtype=np.int64)
    A0 = np.empty(sigma.shape + (2,))
    A1 = np.empty_like(A0)
    last = np.empty(params.n_shells)

    def run(rng, offset, count):
        for i in range(offset, offset + count):
            if window is None:
                steps[i] = pair_kernel(rng, L, k, sigma, decay, noise, dt, code, delta0, n_steps, thresholds,
                                       record_steps, exit_steps[i], r2[i], A0, A1)
            else:
                steps[i] = window_pair_kernel(rng, L, params.k0, k, sigma, tau, dt_shell, window, code, delta0,
                                              n_steps * dt, thresholds, times, exit_times[i], r2[i], A0, A1, last)

    for_each_block(n_pairs, seed, cv.ROUGH_STREAM, start, run)
    if window is None:
        exit_times = np.where(exit_steps >= 0, exit_steps * dt, np.nan)
        times = record_steps * dt
    return PairSamples(exit_times, r2, steps, thresholds, times, params.dt, window)


def episode_steps(params: RoughParams, shell: int, T_max: float = cv.T_MAX) -> int:
    """Time steps of a pair episode of T_max correlation times of shell ``shell`` (the pair's scale ~ 1/k_shell).

    The smooth flow's episode is T_max = 5.5 correlation times tau_f at dt = 0.01 (550 steps); the rough
    pair at scale 1/k_n lives T_max tau_n at the smallest shell's dt.
    """
    shell = check_int("shell", shell, 0, params.n_shells - 1)
    return int(round(check_positive("T_max", T_max) * params.tau_shell[shell] / params.dt))


# ---------------------------------------------------------------------------
# Eulerian statistics: the shells, the spectrum, the structure function
# ---------------------------------------------------------------------------

def _field_blocks(n_samples, seed, draw):
    """Concatenate ``draw(rng, count)`` over the blocks of stream ``ROUGH_FIELD_STREAM``, samples 0..n-1."""
    parts = []
    for_each_block(n_samples, seed, cv.ROUGH_FIELD_STREAM, 0, lambda rng, offset, count: parts.append(draw(rng, count)))
    return [np.concatenate(p) for p in zip(*parts)]


class ShellStatistics(NamedTuple):
    """Per shell (N,): the velocity-component rms and the correlation time, each with its stderr, and the lags."""

    rms: np.ndarray
    rms_err: np.ndarray
    tau: np.ndarray
    tau_err: np.ndarray
    lag_steps: np.ndarray


def shell_statistics(params: RoughParams, n_samples: int = 2000, seed: int = 0) -> ShellStatistics:
    """Each shell's rms u_n and correlation time tau_n measured (Eq. rough-shells).

    rms: the shell's velocity at a uniform point of a stationary draw, u_n^2 = <|u_n|^2> / 2; tau: from the
    amplitudes' autocorrelation rho at the lag l_n = round(tau_n / dt) steps of the exact OU update,
    tau = -l_n dt / ln rho (the ratio of means and its delta-method error, :func:`ratio_stderr`).
    """
    n_samples = check_int("n_samples", n_samples, 2)
    seed = check_seed("seed", seed)
    L, k, sigma, decay, noise, dt = params.kernel_args()
    lags = np.maximum(1, np.round(params.tau_shell / dt)).astype(np.int64)

    def draw(rng, count):
        x = L * rng.random((count, 2))
        A = sigma[None, :, :, None] * rng.standard_normal((count,) + sigma.shape + (2,))
        theta = np.einsum("pj,nmj->pnm", x, k)
        w = A[..., 0] * np.sin(theta) + A[..., 1] * np.cos(theta)
        speed2 = (np.einsum("pnm,nm->pn", w, k[..., 1]) ** 2 + np.einsum("pnm,nm->pn", w, k[..., 0]) ** 2) / 2.0
        A0 = A.copy()
        num = np.empty((count, sigma.shape[0]))
        for step in range(1, lags.max() + 1):
            xi = rng.standard_normal(A.shape)
            A = decay[None, :, None, None] * A + (noise[:, None] * sigma)[None, :, :, None] * xi
            hit = lags == step
            if hit.any():
                num[:, hit] = (A0[:, hit] * A[:, hit] / sigma[None, hit, :, None] ** 2).sum((-1, -2))
        den = (A0**2 / sigma[None, :, :, None] ** 2).sum((-1, -2))
        return speed2, num, den

    speed2, num, den = _field_blocks(n_samples, seed, draw)
    m2, m2_err = mean_stderr(speed2, axis=0)
    rms = np.sqrt(m2)
    tau, tau_err = np.empty(params.n_shells), np.empty(params.n_shells)
    for n in range(params.n_shells):
        rho, rho_err = ratio_stderr(num[:, n], den[:, n])
        tau[n] = -lags[n] * dt / np.log(rho)
        tau_err[n] = tau[n] * rho_err / (rho * abs(np.log(rho)))
    return ShellStatistics(rms, m2_err / (2.0 * rms), tau, tau_err, lags)


@dataclass(frozen=True)
class LawFit:
    """A power law y ~ x^exponent fitted on log-log axes over [x_min, x_max], with its error.

    ``fit`` is the line (:class:`lagpair.control.stats.LineFit`) of ln y on ln x; ``expected`` the
    exponent of Kolmogorov's (or Richardson's) law it is compared with; x, y, y_err the measured points
    (all of them, the fitted ones being those within the range).
    """

    name: str
    exponent: float
    exponent_err: float
    expected: float
    x_min: float
    x_max: float
    fit: LineFit
    x: np.ndarray
    y: np.ndarray
    y_err: np.ndarray

    def sentence(self) -> str:
        """One line: the exponent with its error, the range and the expected value."""
        return (f"{self.name}: exponent {self.exponent:.3f} +- {self.exponent_err:.3f} over "
                f"[{self.x_min:.3g}, {self.x_max:.3g}] ({np.log10(self.x_max / self.x_min):.2f} decades; "
                f"expected {self.expected:.3f})")


def _law(name, x, y, y_err, x_min, x_max, expected, slope_err=None):
    inside = (x >= x_min * (1 - 1e-12)) & (x <= x_max * (1 + 1e-12))
    if inside.sum() < 3:
        fail("fit_range", "must hold at least 3 measured points", (x_min, x_max))
    fit = fit_line(np.log(x[inside]), np.log(y[inside]), y_err[inside] / y[inside])
    err = fit.slope_err if slope_err is None else slope_err
    return LawFit(name, fit.slope, float(err), expected, float(x[inside].min()), float(x[inside].max()), fit,
                  x, y, y_err)


def energy_spectrum(params: RoughParams, n_samples: int = 4000, seed: int = 0, fit_shells=None) -> LawFit:
    """E(k_n) = E_n / k_n, E_n the shell's mean kinetic energy per unit area, its slope (Eq. rough-shells: -5/3).

    E_n = sum over the shell's modes of |k|^2 (A_r^2 + A_i^2) / 4 (the space mean of |u|^2 / 2 of each
    mode), measured from stationary draws of the amplitudes; the octave [k_n, 2 k_n) has width k_n.
    ``fit_shells`` (first, last), default all shells.  The measurement checks the construction: the
    amplitudes are the flow's Fourier coefficients.
    """
    n_samples = check_int("n_samples", n_samples, 2)
    first, last = (0, params.n_shells - 1) if fit_shells is None else fit_shells
    first = check_int("fit_shells", first, 0, params.n_shells - 3)
    last = check_int("fit_shells", last, first + 2, params.n_shells - 1)
    _, k, sigma, _, _, _ = params.kernel_args()
    k2 = (k**2).sum(-1)

    def draw(rng, count):
        A = sigma[None, :, :, None] * rng.standard_normal((count,) + sigma.shape + (2,))
        return ((k2[None] * (A**2).sum(-1)).sum(-1) / 4.0,)

    (energy,) = _field_blocks(n_samples, seed, draw)
    mean, err = mean_stderr(energy, axis=0)
    kn = params.k_shell
    return _law("energy spectrum E(k)", kn, mean / kn, err / kn, kn[first], kn[last], -5.0 / 3.0)


def default_r_range(params: RoughParams, decades: float = 1.5) -> tuple:
    """``decades`` of separations centred (geometrically) in the inertial range [1/k_{N-1}, 1/k_0]."""
    low, high = 1.0 / params.k_shell[-1], 1.0 / params.k0
    centre = math.sqrt(low * high)
    half = 10.0 ** (decades / 2.0)
    return centre / half, centre * half


def structure_function(params: RoughParams, r=None, n_samples: int = 20000, seed: int = 0,
                       fit_range=None) -> LawFit:
    """S2(r) = <|u(x + r e) - u(x)|^2> at each separation r, and its exponent (Kolmogorov: 2/3).

    Each separation has its own ``n_samples`` independent draws (a uniform point x, a uniform direction e,
    stationary amplitudes), so the points of the fit are independent and :func:`fit_line`'s errors hold.
    ``r`` default: 4 points per decade from about 1/(4 k_{N-1}) to 4/k_0; ``fit_range`` default the central
    1.5 decades of the inertial range (:func:`default_r_range`).
    """
    n_samples = check_int("n_samples", n_samples, 2)
    seed = check_seed("seed", seed)
    x_min, x_max = default_r_range(params) if fit_range is None else fit_range
    if r is None:  # 4 points per decade, on a grid through x_min
        low = int(math.floor(4.0 * math.log10(x_min * 4.0 * params.k_shell[-1])))
        high = int(math.floor(4.0 * math.log10(4.0 / (params.k0 * x_min)) + 1e-9))
        r = x_min * 10.0 ** (np.arange(-low, high + 1) / 4.0)
    r = _check_increasing("r", r)
    if r[0] <= 0:
        fail("r", "must be > 0", r[0])
    L, k, sigma, _, _, _ = params.kernel_args()

    def draw(rng, count):
        out = np.empty((count, r.size))
        for i, ri in enumerate(r):
            x = L * rng.random((count, 2))
            phi = 2.0 * np.pi * rng.random(count)
            A = sigma[None, :, :, None] * rng.standard_normal((count,) + sigma.shape + (2,))
            x2 = x + ri * np.stack([np.cos(phi), np.sin(phi)], -1)
            du = np.zeros((count, 2))
            for sign, point in ((-1.0, x), (1.0, x2)):
                theta = np.einsum("pj,nmj->pnm", point, k)
                w = A[..., 0] * np.sin(theta) + A[..., 1] * np.cos(theta)
                du[:, 0] -= sign * np.einsum("pnm,nm->p", w, k[..., 1])
                du[:, 1] += sign * np.einsum("pnm,nm->p", w, k[..., 0])
            out[:, i] = (du**2).sum(-1)
        return (out,)

    (s2,) = _field_blocks(n_samples, seed, draw)
    mean, err = mean_stderr(s2, axis=0)
    return _law("structure function S2(r)", r, mean, err, x_min, x_max, 2.0 / 3.0)


# ---------------------------------------------------------------------------
# Lagrangian statistics: FSLE and pair dispersion
# ---------------------------------------------------------------------------

def _groups(n, n_groups):
    edges = np.linspace(0, n, n_groups + 1).astype(int)
    return [(edges[g], edges[g + 1]) for g in range(n_groups)]


@dataclass(frozen=True)
class FSLE:
    """The finite-size Lyapunov exponent lambda(delta_j) = ln rho / <T_j> (Eq. fsle) and its two laws.

    thresholds (J,), lam, lam_err (J - 1,) at delta_j = thresholds[:-1]; ``inertial`` the power law
    fitted in the inertial range (Kolmogorov: -2/3; errors by a delete-a-group jackknife over pairs, the
    thresholds seen by the same pairs being correlated); ``lyapunov``, ``lyapunov_err`` the exponent of
    the exponential regime: n ln rho / <sum of the n growth times> below ``smooth_max``.
    ``unreached`` counts the pairs that passed the last threshold too late to be used (none should).
    """

    thresholds: np.ndarray
    lam: np.ndarray
    lam_err: np.ndarray
    inertial: LawFit
    lyapunov: float
    lyapunov_err: float
    smooth_max: float
    n_pairs: int
    unreached: int


def fsle(params: RoughParams, n_pairs: int = 400, seed: int = 0, *, rho: float = math.sqrt(2.0),
         delta0=None, delta_max=None, fit_range=None, smooth_max=None, t_max=None, frame: str = cv.ROUGH_FRAME,
         window: int | None = None, n_groups: int = 20) -> FSLE:
    """The FSLE of the rough pair at thresholds delta0 rho^j spanning the range (Eq. fsle).

    Defaults: delta0 = 0.01 / k_{N-1} (deep in the smooth range), delta_max = 1 / k_0, the exponential
    regime below smooth_max = 0.1 / k_{N-1}, the inertial fit over ``fit_range`` = the central 1.5 decades
    of [1/k_{N-1}, 1/k_0]; t_max = 20 tau_f.  A pair that does not pass delta_max within t_max is counted in
    ``unreached`` and left out.
    """
    n_pairs = check_int("n_pairs", n_pairs, 4)
    rho = check_in_range("rho", rho, 1.0, 16.0, low_open=True)
    delta0 = 0.01 / params.k_shell[-1] if delta0 is None else delta0
    delta_max = 1.0 / params.k0 if delta_max is None else check_positive("delta_max", delta_max)
    smooth_max = 0.1 / params.k_shell[-1] if smooth_max is None else check_positive("smooth_max", smooth_max)
    n_groups = check_int("n_groups", n_groups, 2, n_pairs)
    n_thr = int(math.floor(math.log(delta_max / delta0) / math.log(rho) + 1e-9))
    if n_thr < 3:
        fail("delta_max", f"must be at least rho^3 delta0 = {delta0 * rho**3:.3g}", delta_max)
    thresholds = delta0 * rho ** np.arange(1, n_thr + 1)
    t_max = 20.0 * params.tau_f if t_max is None else t_max
    pairs = pair_samples(params, n_pairs, seed, delta0=delta0, t_max=t_max, thresholds=thresholds, frame=frame,
                         window=window)
    good = np.all(np.isfinite(pairs.exit_times), axis=1)
    unreached = int((~good).sum())
    if good.sum() < max(4, n_groups):
        fail("t_max", "must let most pairs reach delta_max", t_max)
    times = pairs.exit_times[good]
    growth = np.diff(times, axis=1)  # (P, J - 1): T_j from threshold j to j + 1
    mean, err = mean_stderr(growth, axis=0)
    lam = math.log(rho) / mean
    lam_err = lam * err / mean
    delta = thresholds[:-1]
    x_min, x_max = default_r_range(params) if fit_range is None else fit_range
    law = _law("finite-size Lyapunov exponent", delta, lam, lam_err, x_min, x_max, -2.0 / 3.0)
    inside = (delta >= law.x_min) & (delta <= law.x_max)
    jack = []
    P = growth.shape[0]
    for lo, hi in _groups(P, n_groups):
        rest = np.concatenate([growth[:lo], growth[hi:]])
        lam_g = math.log(rho) / rest.mean(axis=0)
        jack.append(fit_line(np.log(delta[inside]), np.log(lam_g[inside]), (lam_err / lam)[inside]).slope)
    law = LawFit(law.name, law.exponent, float(jackknife_stderr(np.array(jack))), law.expected, law.x_min,
                 law.x_max, law.fit, law.x, law.y, law.y_err)
    smooth = thresholds[1:] <= smooth_max
    if smooth.sum() < 1:
        fail("smooth_max", f"must be above the second threshold {thresholds[1]:.3g}", smooth_max)
    total = growth[:, smooth].sum(axis=1)
    mean_total, err_total = mean_stderr(total)
    n_smooth = int(smooth.sum())
    lyap = n_smooth * math.log(rho) / mean_total
    return FSLE(thresholds, lam, lam_err, law, float(lyap), float(lyap * err_total / mean_total), float(smooth_max),
                int(good.sum()), unreached)


@dataclass(frozen=True)
class Dispersion:
    """<r^2(t)> at the record times, and its power law t^exponent over a time range (Richardson: 3)."""

    times: np.ndarray
    r2: np.ndarray
    r2_err: np.ndarray
    law: LawFit
    delta0: float


def pair_dispersion(params: RoughParams, n_pairs: int = 200, seed: int = 0, *, delta0=None, t_max=None,
                    fit_range=None, frame: str = cv.ROUGH_FRAME, window: int | None = None,
                    n_groups: int = 20) -> Dispersion:
    """<r^2(t)> of pairs released at delta0 (default 1 / k_{N-1}, the bottom of the inertial range).

    Times: 8 per decade from dt to t_max (default 2 tau_f); the exponent fitted over ``fit_range`` (default
    from 10 eddy times of the smallest shell to the largest shell's eddy time), with jackknife errors
    over groups of pairs (the times of one pair are correlated).
    """
    n_pairs = check_int("n_pairs", n_pairs, 4)
    n_groups = check_int("n_groups", n_groups, 2, n_pairs)
    delta0 = 1.0 / params.k_shell[-1] if delta0 is None else delta0
    t_max = 2.0 * params.tau_f if t_max is None else t_max
    n_total = int(round(check_positive("t_max", t_max) / params.dt))
    steps = np.unique(np.round(np.logspace(0, np.log10(max(n_total, 2)), 8 * int(np.log10(max(n_total, 10))) + 1)))
    times = steps.astype(np.int64) * params.dt
    pairs = pair_samples(params, n_pairs, seed, delta0=delta0, t_max=t_max, record_times=times, frame=frame,
                         window=window)
    mean, err = mean_stderr(pairs.r2, axis=0)
    x_min, x_max = (10.0 * params.eddy_time[-1], params.eddy_time[0]) if fit_range is None else fit_range
    law = _law("pair dispersion <r^2(t)>", pairs.times, mean, err, x_min, x_max, 3.0)
    inside = (pairs.times >= law.x_min) & (pairs.times <= law.x_max)
    jack = []
    for lo, hi in _groups(n_pairs, n_groups):
        rest = np.concatenate([pairs.r2[:lo], pairs.r2[hi:]]).mean(axis=0)
        jack.append(fit_line(np.log(pairs.times[inside]), np.log(rest[inside]), (err / mean)[inside]).slope)
    law = LawFit(law.name, law.exponent, float(jackknife_stderr(np.array(jack))), law.expected, law.x_min,
                 law.x_max, law.fit, law.x, law.y, law.y_err)
    return Dispersion(pairs.times, mean, err, law, float(delta0))


# ---------------------------------------------------------------------------
# the window of shells around the separation
# ---------------------------------------------------------------------------

@jit_inline
def pair_shell(k0, n_shells, r):
    """The shell n of the separation r: the nearest to log2(1 / (k_0 r)), within 0..n_shells - 1."""
    n = np.floor(np.log2(1.0 / (k0 * r)) + 0.5)
    return int(min(max(n, 0.0), n_shells - 1.0))


@jit_inline
def _ou_advance_shell(rng, sigma, tau, n, elapsed, A):
    """Shell n's amplitudes A[n] advanced by ``elapsed`` with the exact OU update (Eq. Amplitudes), in place."""
    decay = np.exp(-elapsed / tau[n])
    noise = np.sqrt(-np.expm1(-2.0 * elapsed / tau[n]))
    for m in range(sigma.shape[1]):
        noise_sigma = noise * sigma[n, m]
        for r in range(2):
            A[n, m, r] = ou_update(A[n, m, r], rng.standard_normal(), decay, noise_sigma)


@jit_inline
def _window_velocity(A, k, n_hi, x, y):
    """The velocity of shells 0..n_hi at one point (:func:`rough_velocity` over the window)."""
    ux = uy = 0.0
    for n in range(n_hi + 1):
        for m in range(k.shape[1]):
            kx, ky = k[n, m, 0], k[n, m, 1]
            s, c = _sincos(kx * x + ky * y)
            w = A[n, m, 0] * s + A[n, m, 1] * c
            ux -= ky * w
            uy += kx * w
    return ux, uy


@jit_inline
def window_start(rng, L, sigma, delta0, last, A):
    """A pair's start in the window scheme: its centre uniform in the box (:func:`draw_start`), the shells'
    amplitudes A stationary (Eq. Amplitudes), every shell last advanced at t = 0 (``last``), the separation
    delta0 at the drawn angle.  Returns (x0, y0, rx, ry)."""
    x0, y0, theta = draw_start(rng, L)
    rough_stationary(rng, sigma, A)
    for n in range(sigma.shape[0]):
        last[n] = 0.0
    return x0, y0, delta0 * np.cos(theta), delta0 * np.sin(theta)


@jit_inline
def window_ahead(rng, sigma, tau, n_hi, t, h, last, A, A1):
    """The window's shells 0..n_hi at the two ends of a Heun step from t to t + h: in ``A`` at t (the shells
    last advanced before t jump to it by the exact OU update, Eq. Amplitudes), in ``A1`` at t + h."""
    for n in range(n_hi + 1):
        if last[n] < t:
            _ou_advance_shell(rng, sigma, tau, n, t - last[n], A)
            last[n] = t
    for n in range(n_hi + 1):
        for m in range(sigma.shape[1]):
            A1[n, m, 0] = A[n, m, 0]
            A1[n, m, 1] = A[n, m, 1]
        _ou_advance_shell(rng, sigma, tau, n, h, A1)


@jit_inline
def window_accept(sigma, n_hi, t, last, A, A1):
    """The step's end accepted: the window's shells 0..n_hi take their amplitudes at t from ``A1``."""
    for n in range(n_hi + 1):
        for m in range(sigma.shape[1]):
            A[n, m, 0] = A1[n, m, 0]
            A[n, m, 1] = A1[n, m, 1]
        last[n] = t


@jit_inline
def window_velocities(frame, A, k, n_hi, cx, cy, x1, y1, rx, ry):
    """The velocities (u1x, u1y, u2x, u2y) of the window's shells 0..n_hi at the pair's two tracers, placed
    by ``frame`` from the midpoint (cx, cy), the first tracer (x1, y1) and the separation (rx, ry)."""
    ax, ay, bx, by = _tracers(frame, cx, cy, x1, y1, rx, ry)
    u1x, u1y = _window_velocity(A, k, n_hi, ax, ay)
    u2x, u2y = _window_velocity(A, k, n_hi, bx, by)
    return u1x, u1y, u2x, u2y


@jit
def window_pair_kernel(rng, L, k0, k, sigma, tau, dt_shell, below, frame, delta0, t_end, thresholds, record_times,
                       exit_times, r2, A, A1, last):
    """numba kernel: one pair of Eq. (rough-pair) in the window of shells 0..n_r + ``below`` (Eq. rough-window).

    n_r = :func:`pair_shell` of the current separation.  The shells finer than the window act on the pair as
    small fast kicks and are left out; the step is the window's finest shell's (``dt_shell[n]`` =
    ROUGH_DT_FRACTION tau_n), shortened to land on the record times and on ``t_end``.  Each shell's
    amplitudes are advanced only when the window holds it, by the exact OU update over the time since its
    last update (``last``, (N,)): the amplitudes remain the stationary OU process sampled at the times used,
    so a window that holds every shell is the full flow of :func:`pair_kernel` (the same draws, in the same
    order, to round-off in the step).  ``exit_times`` (J,) receives the first time |R| >= each threshold
    (NaN if never), ``r2`` (T,) |R|^2 at ``record_times``.  Returns the number of steps taken.
    """
    n_shells = sigma.shape[0]
    x0, y0, rx, ry = window_start(rng, L, sigma, delta0, last, A)
    x1, y1 = x0, y0
    n_thr, n_rec = thresholds.shape[0], record_times.shape[0]
    for j in range(n_thr):
        exit_times[j] = np.nan
    j = 0
    i_rec = 0
    tol = 1e-9 * dt_shell[n_shells - 1]
    while i_rec < n_rec and record_times[i_rec] <= tol:
        r2[i_rec] = rx * rx + ry * ry
        i_rec += 1
    t = 0.0
    steps = 0
    while t < t_end - tol:
        n_hi = min(n_shells - 1, pair_shell(k0, n_shells, math.sqrt(rx * rx + ry * ry)) + below)
        h = dt_shell[n_hi]
        target = t_end if i_rec >= n_rec else min(t_end, record_times[i_rec])
        if target - t < h + tol:
            h = target - t
        window_ahead(rng, sigma, tau, n_hi, t, h, last, A, A1)
        u1x, u1y, u2x, u2y = window_velocities(frame, A, k, n_hi, x0, y0, x1, y1, rx, ry)
        v1x, v1y = u2x - u1x, u2y - u1y
        w1x, w1y, w2x, w2y = window_velocities(frame, A1, k, n_hi, x0, y0, x1 + h * u1x, y1 + h * u1y,
                                               rx + h * v1x, ry + h * v1y)
        x1 += 0.5 * h * (u1x + w1x)
        y1 += 0.5 * h * (u1y + w1y)
        rx += 0.5 * h * (v1x + (w2x - w1x))
        ry += 0.5 * h * (v1y + (w2y - w1y))
        t += h
        steps += 1
        window_accept(sigma, n_hi, t, last, A, A1)
        rr = rx * rx + ry * ry
        while j < n_thr and rr >= thresholds[j] * thresholds[j]:
            exit_times[j] = t
            j += 1
        while i_rec < n_rec and record_times[i_rec] <= t + tol:
            r2[i_rec] = rr
            i_rec += 1
        if n_thr > 0 and n_rec == 0 and j == n_thr:
            break
    return steps


class WindowShellsReference:
    """Plain-NumPy reference of the window's shells: the amplitudes A (N, 4, 2) drawn stationary from ``rng``
    (std sigma, Eq. Amplitudes), each shell advanced by the exact OU update when the window re-enters it and
    one step ahead for Heun's second stage, as :func:`window_ahead` and :func:`window_accept` do in the
    kernels; the same draws in the same order.  ``last`` (N,): the time each shell was last advanced to."""

    def __init__(self, rng, sigma, tau):
        self.rng, self.sigma, self.tau = rng, sigma, tau
        self.A = np.empty(sigma.shape + (2,))
        for n in range(sigma.shape[0]):
            for m in range(4):
                for r in range(2):
                    self.A[n, m, r] = sigma[n, m] * rng.standard_normal()
        self.last = np.zeros(sigma.shape[0])

    def advance(self, A, n, elapsed):
        """Shell n of A advanced by ``elapsed`` (the exact OU update of Eq. Amplitudes), in place."""
        decay, noise = np.exp(-elapsed / self.tau[n]), np.sqrt(-np.expm1(-2.0 * elapsed / self.tau[n]))
        for m in range(4):
            for r in range(2):
                A[n, m, r] = decay * A[n, m, r] + noise * self.sigma[n, m] * self.rng.standard_normal()

    def top(self, k0, R, below):
        """The finest shell the window integrates: ``below`` shells under the separation's (:func:`pair_shell`)."""
        N = self.sigma.shape[0]
        return min(N - 1, pair_shell(k0, N, np.sqrt(R @ R)) + below)

    def ahead(self, t, n_hi, h):
        """Shells 0..n_hi brought up to t, then a copy of A one step h ahead (Heun's second stage)."""
        for n in range(n_hi + 1):
            if self.last[n] < t:
                self.advance(self.A, n, t - self.last[n])
                self.last[n] = t
        A1 = self.A.copy()
        for n in range(n_hi + 1):
            self.advance(A1, n, h)
        return A1

    def accept(self, A1, n_hi, t):
        """The step taken: shells 0..n_hi of A1 become A, advanced to t."""
        self.A[:n_hi + 1] = A1[:n_hi + 1]
        self.last[:n_hi + 1] = t


def window_pair_kernel_reference(rng, params: RoughParams, below: int, frame: str, delta0: float, t_end: float,
                                 thresholds, record_times):
    """Plain-NumPy reference of :func:`window_pair_kernel`: (exit_times (J,), r2 (T,), steps taken)."""
    L, k, sigma, _, _, dt = params.kernel_args()
    tau, k0 = params.tau_shell, params.k0
    dt_shell = dt * tau / tau[-1]
    thresholds, record_times = np.asarray(thresholds, dtype=float), np.asarray(record_times, dtype=float)
    x0, y0, theta = L * rng.random(), L * rng.random(), 2.0 * np.pi * rng.random()
    shells = WindowShellsReference(rng, sigma, tau)
    c = np.array([x0, y0])
    R, X1 = delta0 * np.array([np.cos(theta), np.sin(theta)]), c.copy()

    def tracers(X1, R):
        return (c - 0.5 * R, c + 0.5 * R) if frame == "pair" else (X1, X1 + R)

    def velocity(A, n_hi, points):
        return rough_velocity_reference(A[:n_hi + 1], points, k[:n_hi + 1])

    exit_times, r2 = np.full(thresholds.size, np.nan), np.empty(record_times.size)
    tol = 1e-9 * dt_shell[-1]
    i_rec = int(np.sum(record_times <= tol))
    r2[:i_rec] = R @ R
    t, steps, j = 0.0, 0, 0
    while t < t_end - tol:
        n_hi = shells.top(k0, R, below)
        h = dt_shell[n_hi]
        target = t_end if i_rec >= record_times.size else min(t_end, record_times[i_rec])
        if target - t < h + tol:
            h = target - t
        A1 = shells.ahead(t, n_hi, h)
        a, b = tracers(X1, R)
        u1, u2 = velocity(shells.A, n_hi, np.stack([a, b]))
        v1 = u2 - u1
        a, b = tracers(X1 + h * u1, R + h * v1)
        w1, w2 = velocity(A1, n_hi, np.stack([a, b]))
        X1 = X1 + 0.5 * h * (u1 + w1)
        R = R + 0.5 * h * (v1 + (w2 - w1))
        t += h
        steps += 1
        shells.accept(A1, n_hi, t)
        rr = R @ R
        while j < thresholds.size and rr >= thresholds[j] ** 2:
            exit_times[j] = t
            j += 1
        while i_rec < record_times.size and record_times[i_rec] <= t + tol:
            r2[i_rec] = rr
            i_rec += 1
        if thresholds.size and record_times.size == 0 and j == thresholds.size:
            break
    return exit_times, r2, steps
