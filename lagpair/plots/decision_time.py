"""Figures of the decision-time chapter: where in tau the learned policies beat the heuristics.

Every function takes a grid {tau: Study} (or the outputs of :mod:`lagpair.analyses.decision_time`) and returns a
matplotlib Figure; all values are on the test flows, error bars +- 1 standard error.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import TwoSlopeNorm

from lagpair.analyses.decision_time import bend, bends, front_points, hypervolumes, improvement

__all__ = ["improvement_map_figure", "improvement_curves_figure", "hypervolume_figure", "fronts_figure",
           "bend_figure"]


def _scale(grid) -> str:
    st = next(iter(grid.values()))
    return (f"{st.scale} scale: {st.seeds} runs x {st.episodes:,} episodes per (tau, beta); "
            f"{st.validate:,} selection, {st.test.n:,} test flows")


def _lyapunov(ax, lyapunov_time, vertical=True):
    if lyapunov_time is not None:
        (ax.axvline if vertical else ax.axhline)(lyapunov_time, color="k", ls=":", lw=1)


def improvement_map_figure(grid, z: float = 3.0, lyapunov_time=None, figsize=(9, 4.8)):
    """Map over (beta, tau) of best learned - best heuristic <R_tot> (colour), each cell annotated with its size
    in paired standard errors; cells below ``z`` stderr are hatched (not resolved)."""
    imp = improvement(grid)
    taus, betas, diff, zz = imp["taus"], imp["betas"], imp["diff"], imp["z"]
    fig, ax = plt.subplots(figsize=figsize)
    vmax = max(float(np.abs(diff).max()), 1e-9)
    im = ax.imshow(diff, origin="lower", aspect="auto", cmap="RdBu", norm=TwoSlopeNorm(0.0, -vmax, vmax))
    for i in range(taus.size):
        for b in range(betas.size):
            text = "=" if imp["stderr"][i, b] == 0 and diff[i, b] == 0 else f"{zz[i, b]:.0f}"
            ax.text(b, i, text, ha="center", va="center", fontsize=7,
                    color="k" if abs(diff[i, b]) < 0.6 * vmax else "w")
            if abs(zz[i, b]) <= z:
                ax.add_patch(plt.Rectangle((b - 0.5, i - 0.5), 1, 1, fill=False, hatch="///", ec="0.6", lw=0))
    ax.set_xticks(range(betas.size), [f"{b:g}" for b in betas], fontsize=8)
    ax.set_yticks(range(taus.size), [f"{t:g}" for t in taus], fontsize=8)
    if lyapunov_time is not None:
        y = np.interp(lyapunov_time, taus, np.arange(taus.size))
        ax.axhline(y, color="k", ls=":", lw=1.2)
        ax.annotate(r"$\tau = 1/\lambda$", (betas.size - 0.5, y), xytext=(-4, 3), textcoords="offset points",
                    ha="right", fontsize=8)
    ax.set_xlabel(r"$\beta$")
    ax.set_ylabel(r"$\tau$")
    fig.colorbar(im, ax=ax, label=r"best learned $-$ best heuristic $\langle R_{tot}\rangle$")
    ax.set_title(f"improvement over the best heuristic (numbers: in paired stderr; hatched: within {z:g})\n"
                 f"{_scale(grid)}", fontsize=9)
    fig.tight_layout()
    return fig


def improvement_curves_figure(grid, betas=(0.0, 0.2, 0.3, 0.4, 0.5), lyapunov_time=None, figsize=(8, 4.5)):
    """Best learned - best heuristic <R_tot> against tau for a few betas, +- 1 paired stderr (log tau axis)."""
    imp = improvement(grid)
    fig, ax = plt.subplots(figsize=figsize)
    for beta in betas:
        b = int(np.argmin(np.abs(imp["betas"] - beta)))
        ax.errorbar(imp["taus"], imp["diff"][:, b], yerr=imp["stderr"][:, b], fmt="o-", ms=4, capsize=2,
                    label=rf"$\beta$ = {imp['betas'][b]:g}")
    ax.axhline(0, color="0.5", lw=0.8)
    _lyapunov(ax, lyapunov_time)
    if lyapunov_time is not None:
        ax.annotate(r"$1/\lambda$", (lyapunov_time, ax.get_ylim()[1]), xytext=(3, -12), textcoords="offset points",
                    fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel(r"decision time $\tau$")
    ax.set_ylabel(r"best learned $-$ best heuristic $\langle R_{tot}\rangle$")
    ax.set_title(f"where in tau learning pays (+- 1 paired stderr)\n{_scale(grid)}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def hypervolume_figure(grid, hv=None, lyapunov_time=None, figsize=(8, 4.2)):
    """Left: hypervolume of the heuristic front and of the heuristics with the best learned policies vs tau;
    right: their difference (+- 1 stderr, :func:`lagpair.analyses.decision_time.hypervolumes`)."""
    hv = hypervolumes(grid) if hv is None else hv
    fig, (a, b) = plt.subplots(1, 2, figsize=figsize)
    a.errorbar(hv["taus"], hv["heuristics"], yerr=hv["heuristics_stderr"], fmt="^-", ms=4, capsize=2, color="k",
               label="81 heuristics")
    a.errorbar(hv["taus"], hv["with_learned"], yerr=hv["with_learned_stderr"], fmt="o-", ms=4, capsize=2,
               color="#56b4e9", label="with the best learned")
    b.errorbar(hv["taus"], hv["gain"], yerr=hv["gain_stderr"], fmt="o-", ms=4, capsize=2, color="#56b4e9")
    b.axhline(0, color="0.5", lw=0.8)
    for ax in (a, b):
        ax.set_xscale("log")
        ax.set_xlabel(r"$\tau$")
        _lyapunov(ax, lyapunov_time)
    a.set_ylabel("hypervolume")
    b.set_ylabel("hypervolume gained by learning")
    a.legend(fontsize=8)
    fig.suptitle(f"hypervolume above (R_lambda, R_E) = (-1.6, -3) (+- 1 stderr)\n{_scale(grid)}", fontsize=9)
    fig.tight_layout()
    return fig


def fronts_figure(grid, figsize=(12, 5)):
    """The fronts at every tau: heuristics alone (left) and with the best learned policies (right), each
    labelled with its bend (:func:`lagpair.analyses.decision_time.bend`)."""
    fig, axes = plt.subplots(1, 2, figsize=figsize, sharey=True)
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(grid)))
    for ax, learned in zip(axes, (False, True)):
        for color, tau in zip(colors, sorted(grid)):
            f = front_points(grid[tau], learned=learned)
            ax.plot(f[:, 1], f[:, 0], "o-", ms=3, lw=1, color=color, label=f"tau = {tau:g}: bend {bend(f):+.3f}")
        ax.set_xlabel(r"$\langle R_E\rangle$")
        ax.legend(fontsize=7, loc="lower right")
        ax.set_title("Pareto front of the 81 heuristics" + (" and the best learned policies" if learned else ""),
                     fontsize=9)
    axes[0].set_ylabel(r"$\langle R_\lambda\rangle$")
    se = max(float(max(st.test.heuristic_stderr.max(), st.test.stderr.max())) for st in grid.values())
    fig.suptitle(f"fronts over tau (test flows; every point's stderr at most {se:.1g})\n{_scale(grid)}", fontsize=9)
    fig.tight_layout()
    return fig


def bend_figure(grid, heuristics=None, lyapunov_time=None, figsize=(7, 4)):
    """The bend (concavity) of the heuristic front and of the front with the best learned policies vs tau
    (:func:`lagpair.analyses.decision_time.bends`): 0 for a straight front, > 0 for one bulging toward better values."""
    b = bends(grid, heuristics)
    fig, ax = plt.subplots(figsize=figsize)
    ax.plot(b["heuristic_taus"], b["heuristic"], "^-", color="k", label="81 heuristics")
    ax.plot(b["taus"], b["learned"], "o-", color="#56b4e9", label="with the best learned policies")
    ax.axhline(0, color="0.5", lw=0.8)
    _lyapunov(ax, lyapunov_time)
    ax.set_xscale("log")
    ax.set_xlabel(r"$\tau$")
    ax.set_ylabel("bend of the front")
    ax.legend(fontsize=8)
    ax.set_title(f"concavity of the Pareto fronts (test flows)\n{_scale(grid)}", fontsize=9)
    fig.tight_layout()
    return fig
