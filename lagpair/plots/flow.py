"""Figures of chapters 1-2: the random flow and Lagrangian chaos.

Chapter 1 (the flow): :func:`snapshots_figure` (vorticity and streamlines),
:func:`flow_animation` / :func:`animation_html` (an animation that plays in the
static HTML page), :func:`flow_statistics` + :func:`statistics_figure`
(measured statistics against what the model promises), :func:`tracers_figure`.

Chapter 2 (Lagrangian chaos): :func:`separation_figure`, :func:`ftle_figure`,
:func:`convergence_figure`, :func:`linear_regime_figure`.

Every ``*_figure`` function takes results and returns a matplotlib Figure.
:func:`flow_statistics` is the one measurement kept here, because its only use is
that figure: it samples the flow's Eulerian statistics.
"""
from __future__ import annotations

import re

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import animation

from lagpair import conventions as cv
from lagpair.model.flow import FlowParams, ou_series, velocity_gradient_reference, velocity_grid, vorticity_grid
from lagpair.chaos.lyapunov import tracer_paths
from lagpair.model.sampling import block_generator
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import check_int, check_positive, check_seed
from lagpair.plots import errorbars

__all__ = [
    "sample_amplitudes",
    "snapshots_figure",
    "flow_animation",
    "animation_html",
    "flow_statistics",
    "statistics_figure",
    "generalized_exponent",
    "tracers_figure",
    "separation_figure",
    "ftle_figure",
    "convergence_figure",
    "linear_regime_figure",
]

_INTEGRATOR_STYLE = {"euler": ("tab:red", "s"), "heun": ("tab:blue", "o"), "rk4": ("tab:green", "^")}


def sample_amplitudes(params: FlowParams = FlowParams(), time: float = 10.0, seed: int = 0) -> np.ndarray:
    """One stationary OU amplitude history (n+1, 4, 2) on the dt grid, from stream "diagnostics" (block 0)."""
    n = int(round(check_positive("time", time) / params.dt))
    rng = block_generator(check_seed("seed", seed), "diagnostics", 0)
    return ou_series(rng, n, params.sigma, params.decay, params.noise)


def _field_panel(ax, A, params, n, vmax, density=0.8):
    X, Y, omega = vorticity_grid(A, params, n=n)
    mesh = ax.pcolormesh(X, Y, omega, cmap="RdBu_r", vmin=-vmax, vmax=vmax, shading="nearest")
    Xs, Ys, ux, uy = velocity_grid(A, params, n=n)
    speed = np.hypot(ux, uy)
    ax.streamplot(Xs, Ys, ux, uy, color="k", linewidth=0.4 + 1.2 * speed / speed.max(), density=density,
                  arrowsize=0.7)
    ax.set_xlim(0, params.L * (1 - 1 / n))
    ax.set_ylim(0, params.L * (1 - 1 / n))
    ax.set_aspect("equal")
    return mesh


def _omega_scale(params):
    # 2.5 standard deviations of the vorticity: Var omega = 3 (2 pi / L)^2 u_rms^2 in our normalization
    return 2.5 * np.sqrt(3.0) * 2 * np.pi / params.L * params.u_rms


def snapshots_figure(amps, params: FlowParams = FlowParams(), times=(0.0, 0.5, 1.0, 2.0), n: int = 64) -> plt.Figure:
    """Vorticity (colour) and streamlines (lines, width ~ speed) of the flow at ``times`` along ``amps``."""
    steps = [int(round(t / params.dt)) for t in times]
    if max(steps) >= len(amps):
        raise ValueError(f"times must be <= {(len(amps) - 1) * params.dt}, got {times!r}")
    fig, axes = plt.subplots(1, len(times), figsize=(3.1 * len(times), 3.4), constrained_layout=True)
    axes = np.atleast_1d(axes)
    vmax = _omega_scale(params)
    for ax, t, s in zip(axes, times, steps):
        mesh = _field_panel(ax, amps[s], params, n, vmax)
        ax.set_title(f"t = {t:g} $\\tau_f$")
        ax.set_xlabel("x / L")
    axes[0].set_ylabel("y / L")
    fig.colorbar(mesh, ax=list(axes), shrink=0.8, label=r"vorticity $\omega$")
    return fig


def flow_animation(amps, params: FlowParams = FlowParams(), frames: int = 48, time: float = 4.0, n: int = 40,
                   dpi: int = 55, tracers: int = 12, seed: int = 0) -> animation.FuncAnimation:
    """Animation of the vorticity with ``tracers`` tracers advected by the flow (Heun), ``frames`` frames over ``time``.

    Kept small (few frames, coarse grid, low dpi) so that the notebook that embeds
    it stays light; the figure is closed, only the animation object is returned.
    """
    frames = check_int("frames", frames, 2)
    n_steps = int(round(check_positive("time", time) / params.dt))
    if n_steps >= len(amps):
        raise ValueError(f"time must be < {(len(amps) - 1) * params.dt}, got {time!r}")
    rng = np.random.default_rng(seed)
    paths = tracer_paths(amps[: n_steps + 1], rng.uniform(0, params.L, (tracers, 2)), params)
    index = np.linspace(0, n_steps, frames).round().astype(int)
    fig, ax = plt.subplots(figsize=(3.2, 3.2), dpi=dpi, constrained_layout=True)
    vmax = _omega_scale(params)
    X, Y, omega = vorticity_grid(amps[0], params, n=n)
    mesh = ax.pcolormesh(X, Y, omega, cmap="RdBu_r", vmin=-vmax, vmax=vmax, shading="gouraud")
    dots = ax.scatter(*(paths[0] % params.L).T, s=14, c="k")
    ax.set_xlim(0, params.L * (1 - 1 / n))
    ax.set_ylim(0, params.L * (1 - 1 / n))
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    title = ax.set_title("t = 0.00", fontsize=9)

    def update(i):
        s = index[i]
        mesh.set_array(vorticity_grid(amps[s], params, n=n)[2].ravel())
        dots.set_offsets(paths[s] % params.L)
        title.set_text(f"t = {s * params.dt:.2f} $\\tau_f$")
        return mesh, dots, title

    anim = animation.FuncAnimation(fig, update, frames=frames, interval=120, blit=False)
    plt.close(fig)
    return anim


#: matplotlib's player draws its buttons with Font Awesome icons from a CDN; plain symbols need no network
_PLAYER_SYMBOLS = {
    "fa-minus": "&minus;", "fa-fast-backward": "&#x23EE;", "fa-step-backward": "|&#x25C0;",
    "fa-play fa-flip-horizontal": "&#x25C0;", "fa-pause": "&#x275A;&#x275A;", "fa-play": "&#x25B6;",
    "fa-step-forward": "&#x25B6;|", "fa-fast-forward": "&#x23ED;", "fa-plus": "+",
}


def animation_html(anim: animation.FuncAnimation, frame_format: str = "jpeg") -> str:
    """Self-contained HTML/JavaScript player of ``anim`` (``to_jshtml``) that works offline.

    Frames are embedded as JPEG to keep the page small; the player's Font Awesome
    stylesheet (loaded from a CDN by matplotlib) is dropped and its icons are
    replaced by Unicode symbols, so the static HTML book needs no network.
    """
    with plt.rc_context({"animation.frame_format": frame_format}):
        html = anim.to_jshtml(default_mode="loop")
    html = re.sub(r'<link rel="stylesheet"\s+href="https?://[^"]*font-awesome[^"]*">', "", html)
    return re.sub(r'<i class="fa ([^"]+)"></i>',
                  lambda m: f"<span>{_PLAYER_SYMBOLS.get(m.group(1), '')}</span>", html)


# ---------------------------------------------------------------------------
# measured statistics against the model's promises
# ---------------------------------------------------------------------------

def _linear_maps(params, points):
    """u and G at ``points`` are linear in the 8 real amplitudes: return the map W (P, 8, 6)."""
    W = np.empty((len(points), 8, 6))
    for j in range(8):
        A = np.zeros(8)
        A[j] = 1.0
        u, G = velocity_gradient_reference(A.reshape(4, 2), points, params.k)
        W[:, j, :2] = u
        W[:, j, 2:] = G.reshape(len(points), 4)
    return W


def flow_statistics(params: FlowParams = FlowParams(), samples: int = 4000, seed: int = 0, points: int = 4,
                    max_lag: float = 3.0, lag_step: float = 0.1) -> dict:
    """Eulerian statistics measured at ``points`` random fixed points, with standard errors, and their promised values.

    ``samples`` independent stationary OU histories of length ``max_lag``
    (stream "diagnostics", block 1) give, at each point: <u_x^2>, <u_y^2>
    (promise: u_rms^2 each, our normalization), <u_x u_y> (0), <omega^2>
    (3 (2 pi / L)^2 u_rms^2), <G_xx> (0), <tr G> (0, exactly) and the time correlation
    <u_x(0) u_x(t)> / u_rms^2 (promise: exp(-t / tau_f), Eq. Amplitudes).  The
    values at the ``points`` are averaged within each sample, and the standard
    errors come from the spread of these per-sample averages over the
    independent samples.  <tr G> is returned as its largest |value| (it vanishes
    identically, not only on average).
    """
    samples = check_int("samples", samples, 2)
    points = check_int("points", points, 1)
    n_lag = int(round(check_positive("max_lag", max_lag) / params.dt))
    stride = max(1, int(round(check_positive("lag_step", lag_step) / params.dt)))
    rng = block_generator(check_seed("seed", seed), "diagnostics", 1)
    pts = rng.uniform(0, params.L, (points, 2))
    W = _linear_maps(params, pts)
    lags = np.arange(0, n_lag + 1, stride)
    fields = np.empty((samples, lags.size, points, 6))
    for i in range(samples):
        A = ou_series(rng, n_lag, params.sigma, params.decay, params.noise)[lags].reshape(lags.size, 8)
        fields[i] = np.einsum("la,pak->lpk", A, W)
    u0 = fields[:, 0]
    ux, uy = u0[..., 0], u0[..., 1]
    omega = u0[..., 4] - u0[..., 3]
    trace = u0[..., 2] + u0[..., 5]
    k = 2 * np.pi / params.L

    def stat(x, promise, name):
        mean, stderr = mean_stderr(x.mean(axis=-1))  # over the independent samples
        return {"name": name, "mean": float(mean), "stderr": float(stderr), "promise": float(promise)}

    rows = [
        stat(ux**2, params.u_rms**2, r"$\langle u_x^2\rangle$"),
        stat(uy**2, params.u_rms**2, r"$\langle u_y^2\rangle$"),
        stat(ux * uy, 0.0, r"$\langle u_x u_y\rangle$"),
        stat(omega**2 / k**2, 3 * params.u_rms**2, r"$\langle \omega^2\rangle / k_0^2$"),
        stat(u0[..., 2], 0.0, r"$\langle G_{xx}\rangle$"),
    ]
    prod = fields[:, :, :, 0] * fields[:, :1, :, 0] / params.u_rms**2  # (samples, lags, points)
    corr, corr_se = mean_stderr(prod.mean(axis=2), axis=0)
    return {"rows": rows, "lags": lags * params.dt, "corr": corr, "corr_stderr": corr_se,
            "corr_promise": np.exp(-lags * params.dt / params.tau_f), "max_abs_trace": float(np.abs(trace).max()),
            "samples": samples, "points": points, "seed": seed, "params": params}


def generalized_exponent(gamma, T: float, q: float = 1.0) -> tuple[float, float]:
    """(L_T(q), stderr): the finite-time generalized Lyapunov exponent of order q from FTLE samples.

    L_T(q) = (1/T) ln < exp(q T gamma_T) > = (1/T) ln < [delta(T)/delta(0)]^q >, with
    ``gamma`` the finite-time exponents gamma_T of independent pairs over the time T
    (chapter 2).  L_T(0) = 0, dL/dq at q = 0 is the mean of gamma_T, and L_T(1) >= that
    mean (Jensen); for Gaussian gamma_T of variance v, L_T(q) = q <gamma_T> + q^2 v T / 2.
    The stderr is first order (delta method: stderr of the mean of exp(q T gamma) over
    that mean, over T); the estimate is dominated by the fastest pairs, so for large
    q T its error is larger than this first-order value suggests.
    """
    g = np.asarray(gamma, dtype=float)
    if g.ndim != 1 or g.size < 2:
        raise ValueError("gamma must be a 1-d array of at least 2 finite-time exponents")
    T = check_positive("T", T)
    x = q * T * g
    shift = x.max()                      # ln <e^x> computed without overflow
    w = np.exp(x - shift)
    mean, se = mean_stderr(w)
    return float((np.log(mean) + shift) / T), float(se / mean / T)


def statistics_figure(stats: dict) -> plt.Figure:
    """Left: each measured one-point statistic minus its promise, in units of its stderr.
    Right: the Eulerian time correlation of u_x against exp(-t / tau_f)."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    rows = stats["rows"]
    z = [(r["mean"] - r["promise"]) / r["stderr"] if r["stderr"] > 0 else 0.0 for r in rows]
    ax1.axhspan(-2, 2, color="0.9")
    ax1.axhline(0, color="k", lw=0.8)
    ax1.plot(range(len(rows)), z, "o", color="tab:blue")
    ax1.set_xticks(range(len(rows)))
    ax1.set_xticklabels([r["name"] for r in rows], rotation=20)
    ax1.set_ylabel("(measured - promised) / stderr")
    ax1.text(0.02, 0.97, "shaded: within 2 stderr", transform=ax1.transAxes, va="top", fontsize=8, color="0.35")
    ax1.set_ylim(-5, 5)
    ax1.set_title(f"one-point statistics ({stats['samples']} flows)")
    p = stats["params"]
    t = stats["lags"]
    ax2.plot(t, stats["corr_promise"], "k-", label=r"promise $e^{-t/\tau_f}$")
    ax2.errorbar(t, stats["corr"], yerr=stats["corr_stderr"], fmt="o", ms=3, color="tab:blue",
                 label="measured")
    ax2.set_xlabel(r"$t$")
    ax2.set_ylabel(r"$\langle u_x(\mathbf{x},0)\,u_x(\mathbf{x},t)\rangle / u_{rms}^2$")
    ax2.set_title(rf"Eulerian time correlation, $\tau_f$ = {p.tau_f:g}")
    ax2.legend()
    errorbars.label(ax2)
    return fig


def tracers_figure(paths, params: FlowParams = FlowParams(), amps_final=None) -> plt.Figure:
    """Tracer trajectories (n+1, P, 2), unwrapped, over the periodic cells they visit; the start marked by a dot.

    If ``amps_final`` is given, the vorticity at the last time is drawn in the cell
    that holds the first tracer's start.
    """
    L = params.L
    lo = np.floor(paths.reshape(-1, 2).min(0) / L) * L
    hi = np.ceil(paths.reshape(-1, 2).max(0) / L) * L
    width, height = hi - lo
    scale = 7.0 / max(width, height)
    fig, ax = plt.subplots(figsize=(max(3.5, width * scale) + 0.8, max(3.0, height * scale) + 0.6),
                           constrained_layout=True)
    if amps_final is not None:
        X, Y, omega = vorticity_grid(amps_final, params, n=64)
        cx, cy = np.floor(paths[0, 0] / L) * L
        vmax = _omega_scale(params)
        ax.pcolormesh(X + cx, Y + cy, omega, cmap="RdBu_r", vmin=-vmax, vmax=vmax, shading="nearest", alpha=0.6)
    for x in np.arange(lo[0], hi[0] + L / 2, L):
        ax.axvline(x, color="0.7", lw=0.6)
    for y in np.arange(lo[1], hi[1] + L / 2, L):
        ax.axhline(y, color="0.7", lw=0.6)
    colors = plt.cm.tab10(np.arange(paths.shape[1]) % 10)
    for j in range(paths.shape[1]):
        ax.plot(paths[:, j, 0], paths[:, j, 1], color=colors[j], lw=1.0)
        ax.plot(*paths[0, j], "o", color=colors[j], ms=4)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    T = (paths.shape[0] - 1) * params.dt
    ax.set_title(f"{paths.shape[1]} tracers over t = {T:g} (grey lines: periodic cells)")
    return fig


# ---------------------------------------------------------------------------
# chapter 2
# ---------------------------------------------------------------------------

def separation_figure(hist: dict, lam: float | None = None, n_show: int = 12) -> plt.Figure:
    """ln delta(t) of tracer pairs (``lyapunov.separation_histories``): a few pairs, the mean, and ln delta0 + lambda t."""
    t = hist["t"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    ax = axes[0]
    colors = plt.cm.viridis(np.linspace(0, 0.85, len(hist["delta0s"])))
    for c, d0, logs in zip(colors, hist["delta0s"], hist["log_sep"]):
        for row in logs[:n_show]:
            ax.plot(t, row / np.log(10), color=c, lw=0.4, alpha=0.5)
        mean, se = mean_stderr(logs, axis=0)
        ax.plot(t, mean / np.log(10), color=c, lw=2.2, label=rf"$\delta_0$ = {d0:.0e}: mean")
        ax.fill_between(t, (mean - se) / np.log(10), (mean + se) / np.log(10), color=c, alpha=0.3)
        if lam is not None:
            line = np.log(d0) + lam * t
            keep = line < 0.0
            ax.plot(t[keep], line[keep] / np.log(10), "k--", lw=0.8)
    ax.axhline(np.log10(1 / (2 * np.pi)), color="tab:red", lw=0.8, ls=":")
    ax.text(t[-1], np.log10(1 / (2 * np.pi)), r" $L/2\pi$", color="tab:red", va="bottom", ha="right")
    ax.set_xlabel("t")
    ax.set_ylabel(r"$\log_{10}\,\delta(t)/L$")
    title = f"{hist['samples']} pairs per $\\delta_0$"
    if lam is not None:
        title += rf"; dashed: $\ln\delta_0 + \lambda t$, $\lambda$ = {lam:.3f}"
    ax.set_title(title)
    ax.legend(fontsize=8, loc="lower right")
    errorbars.label(ax, text="bands: \u00b11 s.e. of the mean over pairs (independent flows)")
    ax = axes[1]
    for j, (c, d0, logs) in enumerate(zip(colors, hist["delta0s"], hist["log_sep"])):
        dev = np.abs(logs - np.log(d0) - hist["log_tangent"])
        ax.plot(t, np.median(dev, 0), color=c, label=rf"$\delta_0$ = {d0:.0e}: median")
        ax.plot(t, np.quantile(dev, 0.9, 0), color=c, ls="--", lw=0.8, label="dashed: 90 % quantile" if j == 0 else None)
    ax.set_yscale("log")
    ax.set_xlabel("t")
    ax.set_ylabel(r"$|\ln[\delta(t)/\delta_0] - \ln|\mathbf{R}(t)||$")
    ax.set_title("departure from the tangent (linear) prediction")
    ax.axvline(cv.T_MAX, color="0.5", ls="--", lw=0.8)
    ax.text(cv.T_MAX, 0.03, r" $T_{max}$", color="0.4", va="bottom", transform=ax.get_xaxis_transform())
    ax.legend(fontsize=8)
    return fig


def ftle_figure(gamma, lam: float | None = None, T_max: float = cv.T_MAX, horizons=None, gamma_T=None) -> plt.Figure:
    """Histogram of the FTLE over T_max with a Gaussian of the same mean and std; optionally mean and
    std of gamma_T against T (``gamma_T`` (samples, H) at ``horizons``)."""
    two = horizons is not None and gamma_T is not None
    fig, axes = plt.subplots(1, 2 if two else 1, figsize=(11 if two else 5.5, 4), constrained_layout=True)
    axes = np.atleast_1d(axes)
    ax = axes[0]
    g = np.asarray(gamma)
    ax.hist(g, bins=60, density=True, color="tab:blue", alpha=0.6, label=f"{g.size} tracers")
    xs = np.linspace(g.min(), g.max(), 300)
    m, s = g.mean(), g.std(ddof=1)
    ax.plot(xs, np.exp(-0.5 * ((xs - m) / s) ** 2) / (s * np.sqrt(2 * np.pi)), "k-", lw=1, label="Gaussian, same mean/std")
    ax.axvline(m, color="tab:blue", lw=1.5, label=rf"mean {m:.3f}")
    if lam is not None:
        ax.axvline(lam, color="k", ls="--", lw=1, label=rf"$\lambda$ = {lam:.3f}")
    ax.set_xlabel(rf"$\gamma_{{T}}$, T = {T_max:g}")
    ax.set_ylabel("density")
    ax.set_title(r"finite-time Lyapunov exponent over $T_{max}$")
    ax.legend(fontsize=8)
    if two:
        ax = axes[1]
        h = np.asarray(horizons)
        gm, gse = mean_stderr(gamma_T, axis=0)
        ax.errorbar(h, gm, yerr=gse, fmt="o-", ms=3, color="tab:blue", label=r"mean $\gamma_T$")
        if lam is not None:
            ax.axhline(lam, color="k", ls="--", lw=1, label=r"$\lambda$")
        ax.set_xlabel("T")
        ax.set_ylabel(r"$\langle\gamma_T\rangle$", color="tab:blue")
        ax2 = ax.twinx()
        sd = gamma_T.std(0, ddof=1)
        ax2.plot(h, sd * np.sqrt(h), "s-", ms=3, color="tab:orange", label=r"std$(\gamma_T)\sqrt{T}$")
        ax2.set_ylabel(r"std$(\gamma_T)\,\sqrt{T}$", color="tab:orange")
        ax2.set_ylim(0, None)
        ax.set_title(r"$\langle\gamma_T\rangle \to \lambda$, std $\sim T^{-1/2}$")
        lines = ax.get_legend_handles_labels()
        lines2 = ax2.get_legend_handles_labels()
        ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=8, loc="center right")
        errorbars.label(ax)
    return fig


def convergence_figure(conv: dict, lam: float | None = None, lam_se: float | None = None) -> plt.Figure:
    """lambda against dt for each integrator (``lyapunov.convergence_study``), with +-1 stderr bars and band."""
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    dts = conv["dts"]
    for b, name in enumerate(conv["integrators"]):
        color, marker = _INTEGRATOR_STYLE.get(name, ("k", "o"))
        shift = 1 + 0.04 * (b - 1)
        ax.errorbar(dts * shift, conv["lam"][:, b], yerr=conv["stderr"][:, b], fmt=marker + "-", color=color,
                    ms=5, capsize=2, label=name)
    if lam is not None:
        ax.axhline(lam, color="k", ls="--", lw=0.8, label="default estimate")
        if lam_se is not None:
            ax.axhspan(lam - lam_se, lam + lam_se, color="0.85")
    ax.axvline(cv.DT, color="0.5", ls=":", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("dt")
    ax.set_ylabel(r"$\lambda$")
    ax.set_title(f"{conv['samples']} trajectories of {conv['time']:g} time units per point")
    ax.legend(fontsize=8)
    errorbars.label(ax)
    return fig


def _mark_separations(ax, delta0, rejected, window) -> list:
    """Shade the passing window, mark the chosen delta0 (dashed) and a rejected one (dotted); returns the artists."""
    marks = []
    if window is not None and len(window):
        marks.append(ax.axvspan(np.min(window), np.max(window), color="tab:green", alpha=0.12, lw=0,
                                label=f"window {np.min(window):.0e} .. {np.max(window):.0e}"))
    marks.append(ax.axvline(delta0, color="0.4", ls="--", lw=0.8, label=f"conventions.DELTA0 = {delta0:.0e}"))
    if rejected is not None:
        marks.append(ax.axvline(rejected, color="tab:red", ls=":", lw=1.0, label=f"rejected: {rejected:.0e}"))
    return marks


def linear_regime_figure(res: dict, verdicts=None, delta0: float = cv.DELTA0, tol: float = 0.01, *,
                         rejected: float | None = None, window=None) -> plt.Figure:
    """Deviation of ln delta(T_max) from the tangent prediction against delta0 (``sensitivity.linear_regime``).

    ``delta0`` (default ``conventions.DELTA0``) is marked dashed; optionally a ``rejected``
    separation dotted, and the passing ``window`` (``sensitivity.linear_window`` output) shaded.
    """
    d0 = res["delta0s"]
    dev = np.abs(res["dev"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    ax = axes[0]
    for q, style in ((0.5, "o-"), (0.9, "s-"), (0.99, "^-")):
        ax.plot(d0, np.quantile(dev, q, axis=1), style, ms=4, label=f"{int(q * 100)} % of pairs below")
    ax.plot(d0, np.sqrt((dev**2).mean(1)), "k.--", lw=0.8, label="rms")
    ax.axhline(tol, color="tab:red", lw=0.8, ls=":")
    ax.text(d0[-1], tol, f"tolerance {tol:g} ", color="tab:red", va="bottom", ha="right")
    marks = _mark_separations(ax, delta0, rejected, window)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\delta_0 / L$")
    ax.set_ylabel(r"$|\ln[\delta(T_{max})/\delta_0] - \ln|\mathbf{R}(T_{max})||$")
    ax.set_title(f"pair vs tangent over $T_{{max}}$ = {res['T_max']:g} ({res['samples']} flows)")
    curves = [h for h in ax.get_legend_handles_labels()[0] if h not in marks]
    ax.add_artist(ax.legend(handles=curves, fontsize=8, loc="lower right"))
    ax.legend(handles=marks, fontsize=7, loc="upper left")
    ax = axes[1]
    ms = res["max_sep"]
    for q, style in ((0.5, "o-"), (0.99, "^-"), (1.0, "kx-")):
        ax.plot(d0, np.quantile(ms, q, axis=1), style, ms=4, label="largest" if q == 1.0 else f"{int(q * 100)} % quantile")
    ax.axhline(1 / (2 * np.pi), color="tab:red", lw=0.8, ls=":")
    ax.text(d0[0], 1 / (2 * np.pi), r" $L/2\pi$", color="tab:red", va="bottom")
    for mark in _mark_separations(ax, delta0, rejected, window):
        mark.set_label("_nolegend_")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\delta_0 / L$")
    ax.set_ylabel(r"$\max_{t\leq T_{max}} \delta(t) / L$")
    ax.set_title("largest separation reached")
    ax.legend(fontsize=8)
    return fig
