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
the scheme of ``conventions.INTEGRATOR`` (:mod:`lagpair.model.integrators`).

Every kernel comes twice: a plain-NumPy reference (``*_reference``) that
teaches, and a numba kernel (``@jit``, :mod:`lagpair._runtime.jit`) that is tested against it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair import conventions as cv
from lagpair._runtime.jit import jit, jit_inline
from lagpair._runtime.mathfn import sincos
from lagpair._runtime.checks import check_flow, check_positive, fail

__all__ = [
    "FlowParams",
    "check_flow_params",
    "wave_vectors",
    "amplitude_std",
    "velocity_gradient",
    "velocity_gradient_reference",
    "velocity",
    "field_from_phases",
    "ou_update",
    "ou_stationary",
    "ou_advance",
    "ou_from_normals",
    "ou_series_into",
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

    Parameters
    ----------
    L : float, default 1.0
        Periodicity of the flow, > 0.
    tau_f : float, default 1.0
        Correlation time of the Ornstein-Uhlenbeck amplitudes, Eq. (Amplitudes), > 0.
    u_rms : float, default 1.0
        Rms of each velocity component (our convention, see the module docstring), > 0.
    dt : float, default 0.01
        Time step of the OU sampling and of the particle integrator (paper: 0.01), > 0.

    Returns
    -------
    FlowParams
        A frozen, validated set of parameters; ``kappa``, ``k``, ``sigma``, ``decay`` and ``noise`` are
        derived from it.

    Raises
    ------
    ValueError
        If a parameter is not a finite number > 0 (the message names it).

    Examples
    --------
    >>> from lagpair import FlowParams
    >>> flow = FlowParams()
    >>> flow.L, flow.tau_f, flow.u_rms, flow.dt
    (1.0, 1.0, 1.0, 0.01)
    >>> round(flow.decay, 6)  # exp(-dt / tau_f), the OU factor of one step
    0.99005
    >>> try:
    ...     FlowParams(dt=0)
    ... except ValueError as error:
    ...     print(error)
    dt: must be > 0, got 0.0
    """

    L: float = cv.L_FLOW
    tau_f: float = cv.TAU_F
    u_rms: float = cv.U_RMS
    dt: float = cv.DT

    def __post_init__(self):
        for name in ("L", "tau_f", "u_rms", "dt"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))

    @property
    def kappa(self) -> float:
        """The wave number 2 pi / L of the kernels (every wave vector of K is kappa times ``WAVE_NUMBERS``)."""
        return float(2.0 * np.pi / self.L)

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


def check_flow_params(flow) -> FlowParams:
    """``flow`` if it is a :class:`FlowParams` within the bounds of :func:`lagpair._runtime.checks.check_flow`."""
    if not isinstance(flow, FlowParams):
        fail("flow", "must be a FlowParams", type(flow).__name__)
    check_flow(flow.L, flow.tau_f, flow.u_rms, flow.dt)
    return flow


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


@jit_inline
def field_from_phases(a0r, a0i, a1r, a1i, a2r, a2i, a3r, a3i, s0, c0, s3, c3, kappa):
    """Velocity and gradient from the sines and cosines of the two phases kappa x and kappa y.

    The wave vectors of K are kappa (1, 0), kappa (1, 1), kappa (-1, 1), kappa (0, 1)
    (``WAVE_NUMBERS``), so the phases of the middle two follow by angle addition from
    theta_x = kappa x and theta_y = kappa y: two sine-cosine pairs instead of four.
    With w_m = A_r sin(theta_m) + A_i cos(theta_m) and dw_m its theta-derivative,
    u = (-sum k_y w, sum k_x w), G_ij = du_i/dx_j (Eq. streamfunction, u = (d_y psi, -d_x psi)).
    The amplitudes come as 8 scalars (A_r, A_i of each mode, in ``WAVE_NUMBERS`` order):
    kernels then read them straight from their arrays, without building views.
    Returns (u_x, u_y, G_00, G_01, G_10, G_11).
    """
    s1 = s0 * c3 + c0 * s3
    c1 = c0 * c3 - s0 * s3
    s2 = s3 * c0 - c3 * s0
    c2 = c3 * c0 + s3 * s0
    w0 = a0r * s0 + a0i * c0
    w1 = a1r * s1 + a1i * c1
    w2 = a2r * s2 + a2i * c2
    w3 = a3r * s3 + a3i * c3
    d0 = a0r * c0 - a0i * s0
    d1 = a1r * c1 - a1i * s1
    d2 = a2r * c2 - a2i * s2
    d3 = a3r * c3 - a3i * s3
    k2 = kappa * kappa
    return (-kappa * (w1 + w2 + w3), kappa * (w0 + w1 - w2),
            -k2 * (d1 - d2), -k2 * (d1 + d2 + d3), k2 * (d0 + d1 + d2), k2 * (d1 - d2))


@jit
def velocity_gradient(A, kappa, x, y):
    """numba kernel of :func:`velocity_gradient_reference` at one point; kappa = 2 pi / L.

    Returns the tuple (u_x, u_y, G_00, G_01, G_10, G_11) (:func:`field_from_phases`).
    """
    s0, c0 = sincos(kappa * x)
    s3, c3 = sincos(kappa * y)
    return field_from_phases(A[0, 0], A[0, 1], A[1, 0], A[1, 1], A[2, 0], A[2, 1], A[3, 0], A[3, 1],
                             s0, c0, s3, c3, kappa)


@jit
def velocity(A, kappa, x, y):
    """numba kernel: the velocity (u_x, u_y) at one point (the first two entries of :func:`velocity_gradient`)."""
    ux, uy, _, _, _, _ = velocity_gradient(A, kappa, x, y)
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


@jit_inline
def ou_update(a, xi, decay, noise_sigma):
    """The exact OU update of one amplitude component, A_{n+1} = decay A_n + noise sigma xi_n (Eq. Amplitudes).

    ``noise_sigma`` = noise * sigma(k): the product is formed first, as everywhere.
    """
    return decay * a + noise_sigma * xi


@jit
def ou_stationary(rng, sigma, out):
    """Fill ``out`` (4, 2) with a draw of the stationary law N(0, sigma^2) (Eq. Amplitudes)."""
    for m in range(sigma.shape[0]):
        for r in range(2):
            out[m, r] = sigma[m] * rng.standard_normal()


@jit
def ou_advance(rng, sigma, decay, noise, out):
    """Fill out[1:] from out[0] by :func:`ou_update`, drawing the normals xi_n in the order of the steps."""
    for n in range(out.shape[0] - 1):
        for m in range(sigma.shape[0]):
            for r in range(2):
                out[n + 1, m, r] = ou_update(out[n, m, r], rng.standard_normal(), decay, noise * sigma[m])


@jit
def ou_series_into(rng, sigma, decay, noise, out):
    """numba kernel: fill ``out`` (n_steps + 1, 4, 2) with a stationary OU series (:func:`ou_series_reference`)."""
    ou_stationary(rng, sigma, out[0])
    ou_advance(rng, sigma, decay, noise, out)
    return out


@jit
def ou_from_normals(sigma, decay, noise, amps):
    """Turn standard normals into stationary OU series in place, for several series at once.

    ``amps`` (W, n+1, 4, 2) holds, for each series w, the normals xi_0, ..., xi_n in
    the order a generator drew them; afterwards it holds A_0 = sigma xi_0 and
    A_{n+1} = :func:`ou_update` (A_n, xi_{n+1}): exactly the numbers of
    :func:`ou_series_into` fed with the same normals.  The series advance side by
    side, so that the W recursions overlap instead of waiting on each other.
    """
    W = amps.shape[0]
    n_modes = sigma.shape[0]
    for w in range(W):
        for m in range(n_modes):
            for r in range(2):
                amps[w, 0, m, r] = sigma[m] * amps[w, 0, m, r]
    for n in range(amps.shape[1] - 1):
        for w in range(W):
            for m in range(n_modes):
                ns = noise * sigma[m]
                for r in range(2):
                    amps[w, n + 1, m, r] = ou_update(amps[w, n, m, r], amps[w, n + 1, m, r], decay, ns)


@jit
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
