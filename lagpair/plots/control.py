"""Figures of chapter 3: the 15 joint actions (Fig. 1), the 16 states (Fig. 2), visitation, model and convention checks.

Every function takes results (or nothing, for the action pictures, which are
computed from :mod:`lagpair.model.actions`) and returns a matplotlib Figure.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.patches import FancyArrowPatch

from lagpair.model.actions import AGENT_DIRECTIONS, JOINT_ACTIONS, N_ACTIONS, RELATIVE, SINGLE_ACTIONS, SWIMMERS
from lagpair.analyses.sensitivity import final_separation
from lagpair.model.states import N_LEVELS, N_STATES
from lagpair._runtime.checks import check_positive
from lagpair.plots import errorbars

__all__ = [
    "action_kind",
    "actions_figure",
    "states_figure",
    "visitation_figure",
    "visitation_vs_c_figure",
    "sensitivity_figure",
    "model_comparison_figure",
    "delta0_figure",
]

_AGENT_COLORS = ("tab:blue", "tab:orange")


def action_kind(action: int) -> str:
    """What joint action ``action`` does to the pair, read off its relative motion U_2 - U_1 and N_a.

    'passive', 'closer', 'apart', 'CW', 'ACW' (or combinations such as 'closer+ACW'),
    or 'translate' when both agents swim the same way (no relative motion).
    """
    rel_par, rel_perp = RELATIVE[action]
    parts = []
    if rel_par < 0:
        parts.append("closer")
    elif rel_par > 0:
        parts.append("apart")
    if rel_perp > 0:
        parts.append("ACW")
    elif rel_perp < 0:
        parts.append("CW")
    if not parts:
        return "passive" if SWIMMERS[action] == 0 else "translate"
    return "+".join(parts)


def _draw_pair(ax, directions=None, arrow_len=0.55, names=True):
    """Agent 1 at (0, 0), agent 2 at (1, 0) (n_par along x, n_perp along y); arrows for their swimming."""
    ax.plot([0, 1], [0, 0], ls=":", color="0.5", lw=1, zorder=1)
    for alpha, (x, color) in enumerate(zip((0.0, 1.0), _AGENT_COLORS)):
        ax.plot(x, 0, "o", ms=9, color=color, zorder=3)
        if names:
            ax.annotate(f"{alpha + 1}", (x, 0), xytext=(0, -14), textcoords="offset points", ha="center",
                        va="center", fontsize=8)
        if directions is not None:
            dx, dy = directions[alpha]
            if dx or dy:
                ax.add_patch(FancyArrowPatch((x, 0), (x + arrow_len * dx, arrow_len * dy), arrowstyle="-|>",
                                             mutation_scale=10, color=color, lw=1.6, zorder=2))
    ax.set_xlim(-0.8, 1.8)
    ax.set_ylim(-0.8, 0.8)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def actions_figure(figsize=(13, 5.2)):
    """Fig. 1 rebuilt: the 5 single-agent actions (left) and the 15 joint actions (right).

    Computed from :data:`lagpair.model.actions.SINGLE_ACTIONS` and
    :data:`lagpair.model.actions.AGENT_DIRECTIONS`: each small panel draws both agents'
    swimming directions in the (n_par, n_perp) frame (n_par from agent 1 to
    agent 2, n_perp turned +90 degrees), with the action index, N_a of Eq. (rE)
    and the relative motion it produces (closer, apart, CW, ACW).
    """
    fig = plt.figure(figsize=figsize)
    grid = fig.add_gridspec(3, 7, width_ratios=[2.2, 0.1, 1, 1, 1, 1, 1], wspace=0.1, hspace=0.45)
    ax = fig.add_subplot(grid[:, 0])
    x2 = 1.7
    ax.plot([0, x2], [0, 0], ls=":", color="0.5", lw=1)
    ax.plot(0, 0, "o", ms=12, color=_AGENT_COLORS[0], zorder=3)
    ax.plot(x2, 0, "o", ms=12, color=_AGENT_COLORS[1], zorder=3)
    ax.annotate("agent 1", (0, 0), xytext=(-0.1, -0.3), ha="right", fontsize=9)
    ax.annotate("agent 2", (x2, 0), xytext=(x2, -0.3), ha="center", fontsize=9)
    for name, (dx, dy) in SINGLE_ACTIONS.items():
        if name == "passive":
            ax.annotate("or passive: F = 0", (0, 1.2), ha="center", fontsize=9, color="0.3")
            continue
        ax.add_patch(FancyArrowPatch((0, 0), (0.75 * dx, 0.75 * dy), arrowstyle="-|>", mutation_scale=14,
                                     color=_AGENT_COLORS[0], lw=2))
        sign, axis = name[0], name[1:]
        label = rf"${sign}\hat n_\parallel$" if axis == "par" else rf"${sign}\hat n_\perp$"
        ax.annotate(label, (0.75 * dx + 0.22 * dy, 0.75 * dy + 0.18 * abs(dx)), ha="center", va="center",
                    fontsize=11)
    ax.add_patch(FancyArrowPatch((0.5, -0.8), (1.2, -0.8), arrowstyle="-|>", mutation_scale=10, color="k"))
    ax.annotate(r"$\hat n_\parallel = (X_2 - X_1)/\delta X$", (0.85, -0.95), ha="center", va="top", fontsize=9)
    ax.set_xlim(-1.2, 2.1)
    ax.set_ylim(-1.4, 1.4)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("5 actions of one agent", fontsize=11)
    for a in range(N_ACTIONS):
        sub = fig.add_subplot(grid[a // 5, 2 + a % 5])
        _draw_pair(sub, AGENT_DIRECTIONS[a], names=False)
        sub.set_title(f"{a}: {action_kind(a)}\n$N_a$ = {SWIMMERS[a]}", fontsize=8.5)
        a1, a2 = JOINT_ACTIONS[a]
        sub.set_xlabel(f"1:{a1}  2:{a2}", fontsize=7, labelpad=1)
    fig.suptitle(f"Fig. 1 rebuilt: the {N_ACTIONS} joint actions, computed from the 25 pairs "
                 "by removing the agent-exchange symmetry", fontsize=11)
    return fig


def states_figure(sig_par, sig_perp, c: float, lim: float = 9.0, bins: int = 72, title: str | None = None,
                  figsize=(6.4, 5.6)):
    """Fig. 2 rebuilt: the (sigma_par, sigma_perp) plane cut at (-c, 0, c) on each axis, with the 16 state labels.

    ``sig_par``, ``sig_perp``: sampled gradients (any shape; Eqs. long_vel, perp_vel),
    shown as a 2-D histogram (density, log colour scale) under the cuts.  Each
    cell is labelled with its state index 4 * level_par + level_perp and (level_par, level_perp).
    """
    c = check_positive("c", c)
    x = np.ravel(sig_par)
    y = np.ravel(sig_perp)
    fig, ax = plt.subplots(figsize=figsize)
    h = ax.hist2d(x, y, bins=bins, range=[[-lim, lim], [-lim, lim]], density=True, cmap="Greys",
                  norm=LogNorm(), rasterized=True)
    fig.colorbar(h[3], ax=ax, label="density of sampled $(\\sigma_\\parallel, \\sigma_\\perp)$")
    for cut in (-c, 0.0, c):
        ax.axvline(cut, color="tab:red", lw=1.2)
        ax.axhline(cut, color="tab:blue", lw=1.2)
    centers = np.array([-(c + lim) / 2, -c / 2, c / 2, (c + lim) / 2])
    for lp in range(N_LEVELS):
        for lq in range(N_LEVELS):
            ax.text(centers[lp], centers[lq], f"{N_LEVELS * lp + lq}\n({lp},{lq})", ha="center", va="center",
                    fontsize=9, color="darkred", bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7))
    ticks = [-c, 0.0, c]
    names = [f"$-c$\n{-c:g}", "0", f"$c$\n{c:g}"]
    ax.set_xticks(ticks, names)
    ax.set_yticks(ticks, [n.replace("\n", " = ") if n != "0" else n for n in names])
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel(r"$\sigma_\parallel$  (contraction $<0<$ expansion)")
    ax.set_ylabel(r"$\sigma_\perp$  (CW $<0<$ ACW)")
    ax.set_title(title or f"Fig. 2 rebuilt: 16 states, c = {c:g}", fontsize=10)
    return fig


def visitation_figure(freqs, labels, title: str = "", figsize=(9, 3.6), stderr=None):
    """Bar chart of the state visitation frequencies ``freqs`` (P, 16) for P policies named ``labels``.

    ``stderr`` (P, 16), optional: +-1 stderr of each frequency over episodes, drawn as error bars.
    """
    freqs = np.atleast_2d(freqs)
    fig, ax = plt.subplots(figsize=figsize)
    width = 0.8 / freqs.shape[0]
    states = np.arange(N_STATES)
    errs = [None] * freqs.shape[0] if stderr is None else np.atleast_2d(stderr)
    for p, (f, lab) in enumerate(zip(freqs, labels)):
        ax.bar(states + (p - (freqs.shape[0] - 1) / 2) * width, f, width=width, label=lab, yerr=errs[p],
               error_kw={"elinewidth": 0.8, "capsize": 1.5})
    ax.axhline(1 / N_STATES, color="k", ls="--", lw=1, label="uniform 1/16")
    ax.set_xticks(states, [f"{s}\n({s // N_LEVELS},{s % N_LEVELS})" for s in states], fontsize=8)
    ax.set_xlabel("state  (level of $\\sigma_\\parallel$, level of $\\sigma_\\perp$)")
    ax.set_ylabel("visitation frequency")
    ax.legend(fontsize=8, ncol=3)
    ax.set_title(title, fontsize=10)
    if stderr is not None:
        errorbars.label(ax, text=errorbars.LEGEND_TITLE.replace("flows", "episodes"))
    fig.tight_layout()
    return fig


def visitation_vs_c_figure(cs, freqs, labels, c_ref: float, title: str = "", figsize=(11, 3.8)):
    """Visitation (C, P, 16) versus the state constant c: all 16 states of policy 0 (left), the least visited (right)."""
    cs = np.asarray(cs, dtype=float)
    freqs = np.asarray(freqs)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=figsize)
    cmap = plt.get_cmap("viridis")
    for s in range(N_STATES):
        lp, lq = divmod(s, N_LEVELS)
        ax0.plot(cs, freqs[:, 0, s], color=cmap(lp / (N_LEVELS - 1)), ls=("-", "--", ":", "-.")[lq], lw=1.2)
    ax0.set_yscale("log")
    ax0.set_xlabel("c")
    ax0.set_ylabel("visitation frequency")
    ax0.set_title(f"16 states, {labels[0]} (colour: level of $\\sigma_\\parallel$, line: level of $\\sigma_\\perp$)",
                  fontsize=9)
    for p, lab in enumerate(labels):
        ax1.plot(cs, freqs[:, p].min(axis=-1), marker="o", ms=3, label=lab)
    for ax in (ax0, ax1):
        ax.axvline(c_ref, color="k", ls="--", lw=1)
    ax1.set_xlabel("c")
    ax1.set_ylabel("frequency of the least visited state")
    ax1.legend(fontsize=8)
    ax1.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def sensitivity_figure(sens, title: str | None = None, figsize=(11, 3.8)):
    """Paired differences variant - reference of <R_lambda> (left) and <R_E> (right), per policy, +-1 stderr bars.

    ``sens`` is a :class:`lagpair.analyses.sensitivity.Sensitivity`.
    """
    fig, axes = plt.subplots(1, 2, figsize=figsize, sharex=True)
    P = len(sens.labels)
    others = [k for k in range(len(sens.variants)) if k != sens.reference]
    width = 0.8 / max(len(others), 1)
    xs = np.arange(P)
    for ax, what, sym in zip(axes, ("R_lambda", "R_E"), (r"\langle R_\lambda\rangle", r"\langle R_E\rangle")):
        d, se = sens.difference(what)
        for i, k in enumerate(others):
            ax.errorbar(xs + (i - (len(others) - 1) / 2) * width, d[k], yerr=se[k], fmt="o", ms=4, capsize=3,
                        label=f"{sens.name} = {sens.variants[k]}")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(xs, sens.labels, rotation=30, fontsize=8)
        ax.set_ylabel(rf"$\Delta {sym}$ vs {sens.name} = {sens.variants[sens.reference]}")
    axes[0].legend(fontsize=8)
    errorbars.label(axes[0], paired=True)
    fig.suptitle(title or f"Sensitivity to {sens.name} (paired; {sens.budget})", fontsize=10)
    fig.tight_layout()
    return fig


def model_comparison_figure(sens, title: str | None = None, figsize=(11, 3.8)):
    """Linear versus two-particle model: <R_lambda> of both (left) and the paired difference (right), +-1 stderr bars.

    ``sens`` is :func:`lagpair.analyses.sensitivity.compare_models` output (variants linear, pair).
    """
    ml, sl = sens.mean("R_lambda")
    d, se = sens.difference("R_lambda")
    k = 1 - sens.reference
    xs = np.arange(len(sens.labels))
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=figsize)
    for i, v in enumerate(sens.variants):
        ax0.errorbar(xs + (i - 0.5) * 0.25, ml[i], yerr=sl[i], fmt="os"[i], ms=5, capsize=3, label=f"{v} model")
    ax0.set_ylabel(r"$\langle R_\lambda\rangle$")
    ax0.legend(fontsize=8)
    errorbars.label(ax0)
    ax1.errorbar(xs, d[k], yerr=se[k], fmt="o", ms=5, capsize=3, color="tab:green",
                 label=f"{sens.variants[k]} - {sens.variants[sens.reference]}")
    ax1.axhline(0, color="k", lw=0.8)
    ax1.set_ylabel(r"paired $\Delta\langle R_\lambda\rangle$")
    ax1.legend(fontsize=8)
    errorbars.label(ax1, paired=True)
    for ax in (ax0, ax1):
        ax.set_xticks(xs, sens.labels, rotation=30, fontsize=8)
    fig.suptitle(title or f"The two models on the same flows ({sens.budget})", fontsize=10)
    fig.tight_layout()
    return fig


def delta0_figure(sens, L: float = 1.0, T_max: float = 5.5, title: str | None = None, figsize=(11, 3.8), *,
                  default: float | None = None, rejected: float | None = None):
    """The two-particle model versus delta0: paired bias pair - linear of <R_lambda> (left) and, right,
    the fraction of episodes whose final separation delta0 exp(-T_max R_lambda) exceeds the flow scale L/(2 pi).

    ``sens`` is :func:`lagpair.analyses.sensitivity.sensitivity_delta0` output (variant 0 linear).
    Optionally marks the ``default`` separation (``conventions.DELTA0``, dashed) and a
    ``rejected`` one (dotted).
    """
    d0 = np.array([v for v in sens.variants if v != "linear"], dtype=float)
    ks = [k for k, v in enumerate(sens.variants) if v != "linear"]
    d, se = sens.difference("R_lambda")
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=figsize)
    for p, lab in enumerate(sens.labels):
        ax0.errorbar(d0, d[ks, p], yerr=se[ks, p], fmt="o-", ms=4, capsize=3, label=lab)
        frac = [(final_separation(sens.R_lambda[k, p], v, T_max) > L / (2 * np.pi)).mean() for k, v in zip(ks, d0)]
        ax1.plot(d0, frac, "o-", ms=4, label=lab)
    ax0.axhline(0, color="k", lw=0.8)
    ax0.set_xscale("log")
    ax0.set_xlabel(r"initial separation $\delta_0$ (units of L)")
    ax0.set_ylabel(r"paired $\langle R_\lambda\rangle_{pair} - \langle R_\lambda\rangle_{linear}$")
    ax0.legend(fontsize=8)
    errorbars.label(ax0, paired=True)
    ax1.set_xscale("log")
    ax1.set_xlabel(r"initial separation $\delta_0$ (units of L)")
    ax1.set_ylabel(r"fraction with $\delta X(T_{max}) > L/2\pi$")
    for ax in (ax0, ax1):
        if default is not None:
            ax.axvline(default, color="0.4", ls="--", lw=0.8)
            ax.text(default, 0.97, f" conventions.DELTA0 = {default:.0e}", color="0.3", rotation=90, va="top",
                    fontsize=8, transform=ax.get_xaxis_transform())
        if rejected is not None:
            ax.axvline(rejected, color="tab:red", ls=":", lw=1.0)
            ax.text(rejected, 0.97, f" rejected: {rejected:.0e}", color="tab:red", rotation=90, va="top",
                    fontsize=8, transform=ax.get_xaxis_transform())
    fig.suptitle(title or f"Two-particle model versus its linear limit ({sens.budget})", fontsize=10)
    fig.tight_layout()
    return fig
