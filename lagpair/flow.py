r"""The random flow: four Fourier modes with Ornstein-Uhlenbeck amplitudes.

Paper Sec. 2.4, Eq. (streamfunction) and Eq. (Amplitudes).  The stream function is

.. math::  \psi(\mathbf x, t) = \sum_{\mathbf k\in\mathcal K} \mathrm{Re}\,[A(\mathbf k,t)\, e^{i\mathbf k\cdot\mathbf x}],
           \qquad \mathbf u = (\partial_y\psi, -\partial_x\psi),

with :math:`\mathcal K = \{(1,0), (1,1), (-1,1), (0,1)\}\,2\pi/L` and each of
:math:`A_r, A_i` an independent OU process of correlation time :math:`\tau_f`
and stationary variance :math:`\sigma^2(\mathbf k) = u_{rms}^2/(2|\mathbf k|^2)`.

**Normalization (our convention; the paper is ambiguous here).**  The paper writes
:math:`\psi = \sum (A e^{i\mathbf k\cdot\mathbf x} + c.c.)`.  Read literally, with
:math:`\mathrm{Var}\,A_r = \mathrm{Var}\,A_i = \sigma^2`, each velocity component
has variance :math:`4u_{rms}^2` and the Lyapunov exponent at
:math:`\tau_f = L = u_{rms} = 1` is about 2.4, not the paper's 1.4.  Reading the
bracket as the real part, :math:`(A e^{i\mathbf k\cdot\mathbf x} + c.c.)/2`, makes
**each Cartesian velocity component have variance** :math:`u_{rms}^2`
(:math:`\langle|\mathbf u|^2\rangle = 2u_{rms}^2`) and gives :math:`\lambda \simeq 1.41`,
the paper's value; this is the convention implemented here (see chapter 1 for the
measurement of both readings).

**Time discretization.**  The amplitudes are sampled on the grid :math:`t_n = n\,dt`
with the exact OU update :math:`A_{n+1} = e^{-dt/\tau_f} A_n + \sigma\sqrt{1-e^{-2dt/\tau_f}}\,\xi_n`,
so their statistics are exact for any ``dt``.  Particles are integrated with
Heun's method (explicit trapezoid) using the field at :math:`A_n` and :math:`A_{n+1}`
(``lagpair.pair`` and ``lagpair.linear``); see :mod:`lagpair.conventions`.

Every kernel comes twice: a plain-NumPy reference (``*_reference``) that
teaches, and a numba ``@njit`` kernel that is tested against it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .validation import check_positive

__all__ = [
    "FlowParams",
    "wave_vectors",
    "amplitude_std",
    "velocity_gradient",
    "velocity_gradient_reference",
    "ou_series",
    "ou_series_reference",
    "streamfunction_grid",
    "vorticity_grid",
    "velocity_grid",
]

#: The wave vectors of Eq. (streamfunction) in units of 2*pi/L.
WAVE_NUMBERS = np.array([[1.0, 0.0], [1.0, 1.0], [-1.0, 1.0], [0.0, 1.0]])


@dataclass(frozen=True)
class FlowParams:
    """Parameters of the flow (paper values by default) and the time step.

    L : periodicity of the flow; tau_f : amplitude correlation time;
    u_rms : rms of each velocity component (our convention, see module docstring);
    dt : time step of the OU sampling and of the particle integrator (paper: 0.01).
    """

    L: float = 1.0
    tau_f: float = 1.0
    u_rms: float = 1.0
    dt: float = 0.01

    def __post_init__(self):
        for name in ("L", "tau_f", "u_rms", "dt"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))

    @property
    def k(self) -> np.ndarray:
        """The four wave vectors, shape (4, 2)."""
        return wave_vectors(self.L)

    @property
    def sigma(self) -> np.ndarray:
        """Stationary std of A_r and of A_i for each mode, shape (4,)."""
        return amplitude_std(self.L, self.u_rms)

    @property
    def decay(self) -> float:
        """OU factor exp(-dt/tau_f) of the exact update."""
        return float(np.exp(-self.dt / self.tau_f))

    @property
    def noise(self) -> float:
        """OU noise factor sqrt(1 - exp(-2 dt/tau_f)), multiplied by sigma(k)."""
        return float(np.sqrt(-np.expm1(-2.0 * self.dt / self.tau_f)))


def wave_vectors(L: float = 1.0) -> np.ndarray:
    """The set K of Eq. (streamfunction), shape (4, 2)."""
    L = check_positive("L", L)
    return WAVE_NUMBERS * (2.0 * np.pi / L)


def amplitude_std(L: float = 1.0, u_rms: float = 1.0) -> np.ndarray:
    """sigma(k) = u_rms / (sqrt(2) |k|): stationary std of A_r and A_i (Eq. Amplitudes)."""
    k = wave_vectors(L)
    u_rms = check_positive("u_rms", u_rms)
    return u_rms / (np.sqrt(2.0) * np.sqrt((k**2).sum(axis=1)))


# ---------------------------------------------------------------------------
# velocity and velocity gradient
# ---------------------------------------------------------------------------

def velocity_gradient_reference(A: np.ndarray, x: np.ndarray, k: np.ndarray):
    """Velocity u and gradient G_ij = du_i/dx_j at points ``x`` (..., 2).

    ``A`` has shape (4, 2): real and imaginary parts of the amplitudes.
    With theta = k.x and w = A_r sin(theta) + A_i cos(theta),
    psi = sum (A_r cos theta - A_i sin theta), u_x = -sum k_y w, u_y = sum k_x w.
    Returns ``u`` (..., 2) and ``G`` (..., 2, 2).
    """
    x = np.asarray(x, dtype=float)
    theta = x @ k.T  # (..., 4)
    s, c = np.sin(theta), np.cos(theta)
    w = A[:, 0] * s + A[:, 1] * c
    dw = A[:, 0] * c - A[:, 1] * s  # dw/dtheta
    kx, ky = k[:, 0], k[:, 1]
    u = np.stack([-(ky * w).sum(-1), (kx * w).sum(-1)], axis=-1)
    G = np.empty(x.shape[:-1] + (2, 2))
    G[..., 0, 0] = -(ky * kx * dw).sum(-1)
    G[..., 0, 1] = -(ky * ky * dw).sum(-1)
    G[..., 1, 0] = (kx * kx * dw).sum(-1)
    G[..., 1, 1] = (kx * ky * dw).sum(-1)
    return u, G


@njit(cache=True)
def velocity_gradient(A, k, x, y):
    """numba kernel of :func:`velocity_gradient_reference` at one point.

    Returns the tuple (u_x, u_y, G_00, G_01, G_10, G_11).
    """
    ux = 0.0
    uy = 0.0
    g00 = 0.0
    g01 = 0.0
    g10 = 0.0
    g11 = 0.0
    for m in range(k.shape[0]):
        kx = k[m, 0]
        ky = k[m, 1]
        theta = kx * x + ky * y
        s = np.sin(theta)
        c = np.cos(theta)
        w = A[m, 0] * s + A[m, 1] * c
        dw = A[m, 0] * c - A[m, 1] * s
        ux -= ky * w
        uy += kx * w
        g00 -= ky * kx * dw
        g01 -= ky * ky * dw
        g10 += kx * kx * dw
        g11 += kx * ky * dw
    return ux, uy, g00, g01, g10, g11


@njit(cache=True)
def velocity(A, k, x, y):
    """numba kernel: velocity only, (u_x, u_y) at one point."""
    ux = 0.0
    uy = 0.0
    for m in range(k.shape[0]):
        theta = k[m, 0] * x + k[m, 1] * y
        w = A[m, 0] * np.sin(theta) + A[m, 1] * np.cos(theta)
        ux -= k[m, 1] * w
        uy += k[m, 0] * w
    return ux, uy


# ---------------------------------------------------------------------------
# Ornstein-Uhlenbeck amplitudes
# ---------------------------------------------------------------------------

def ou_series_reference(rng: np.random.Generator, n_steps: int, sigma, decay: float, noise: float):
    """Amplitudes A_n, n = 0..n_steps, shape (n_steps + 1, 4, 2) (Eq. Amplitudes, exact update).

    A_0 is drawn from the stationary law N(0, sigma^2); then
    A_{n+1} = decay * A_n + noise * sigma * xi_n.  The random numbers are
    consumed in the same order as by :func:`ou_series`.
    """
    sigma = np.asarray(sigma, dtype=float)
    out = np.empty((n_steps + 1, sigma.size, 2))
    out[0] = sigma[:, None] * rng.standard_normal((sigma.size, 2))
    for n in range(n_steps):
        out[n + 1] = decay * out[n] + noise * sigma[:, None] * rng.standard_normal((sigma.size, 2))
    return out


@njit(cache=True)
def ou_series_into(rng, sigma, decay, noise, out):
    """numba kernel: fill ``out`` (n_steps + 1, 4, 2) with a stationary OU series."""
    n_modes = sigma.shape[0]
    for m in range(n_modes):
        for r in range(2):
            out[0, m, r] = sigma[m] * rng.standard_normal()
    for n in range(out.shape[0] - 1):
        for m in range(n_modes):
            for r in range(2):
                out[n + 1, m, r] = decay * out[n, m, r] + noise * sigma[m] * rng.standard_normal()
    return out


@njit(cache=True)
def ou_series(rng, n_steps, sigma, decay, noise):
    """numba kernel of :func:`ou_series_reference`."""
    out = np.empty((n_steps + 1, sigma.shape[0], 2))
    return ou_series_into(rng, sigma, decay, noise, out)


# ---------------------------------------------------------------------------
# fields on a grid, for figures
# ---------------------------------------------------------------------------

def _grid(L: float, n: int):
    xs = np.linspace(0.0, L, n, endpoint=False)
    X, Y = np.meshgrid(xs, xs, indexing="xy")
    return X, Y


def streamfunction_grid(A: np.ndarray, params: FlowParams = FlowParams(), n: int = 64):
    """psi on an n x n grid over one period; returns (X, Y, psi)."""
    X, Y = _grid(params.L, n)
    theta = np.stack([X, Y], -1) @ params.k.T
    psi = (A[:, 0] * np.cos(theta) - A[:, 1] * np.sin(theta)).sum(-1)
    return X, Y, psi


def velocity_grid(A: np.ndarray, params: FlowParams = FlowParams(), n: int = 32):
    """Velocity on an n x n grid; returns (X, Y, u_x, u_y)."""
    X, Y = _grid(params.L, n)
    u, _ = velocity_gradient_reference(A, np.stack([X, Y], -1), params.k)
    return X, Y, u[..., 0], u[..., 1]


def vorticity_grid(A: np.ndarray, params: FlowParams = FlowParams(), n: int = 64):
    """Vorticity omega = d_x u_y - d_y u_x on an n x n grid; returns (X, Y, omega)."""
    X, Y = _grid(params.L, n)
    _, G = velocity_gradient_reference(A, np.stack([X, Y], -1), params.k)
    return X, Y, G[..., 1, 0] - G[..., 0, 1]
