"""Figures of chapters 6-7: learning curves (Fig. 4), the learned front (Fig. 5), <R_tot> vs beta and policy tables (Fig. 6).

Every function takes results -- a :class:`lagpair.control.learning.LearningRun` or a
:class:`lagpair.study.result.Study` -- and returns a matplotlib Figure; the
caption-like title says which scale (runs, episodes, validation flows) made it.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import FancyArrowPatch, Rectangle
from matplotlib.ticker import MaxNLocator, StrMethodFormatter

from lagpair.model.actions import AGENT_DIRECTIONS
from lagpair.control.learning import (SCHEDULE_EXPONENT, SCHEDULE_SCALE, LearningRun, exploration_rate,
                        learning_rate)
from lagpair.control.pareto import nondominated
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, check_policy
from lagpair.model.rewards import total_reward
from lagpair.extensions.observations import counter_rotation, table_cells
from lagpair.model.states import N_LEVELS, N_STATES
from lagpair.chaos.theory import linear_law

__all__ = [
    "running_mean",
    "learning_curve_figure",
    "study_curve_figure",
    "front_figure",
    "R_tot_vs_beta_figure",
    "policy_table",
    "policies_figure",
    "beta_panel_figure",
    "schedules_figure",
    "selection_bias_figure",
    "q0_figure",
    "PAR_LEVELS",
    "PERP_LEVELS",
    "learned_front",
    "scale_text",
]

COLOR_TOT, COLOR_LAMBDA, COLOR_E = "tab:blue", "tab:red", "tab:blue"
COLOR_LEARNED = "#56b4e9"
COLOR_ACW_COUNTER, COLOR_CW_COUNTER = "#b7e4b0", "#fdd0a2"  # green, orange (paper Fig. 6)
PAR_LEVELS = ("strong contr.", "weak contr.", "weak exp.", "strong exp.")
PERP_LEVELS = ("strong CW", "weak CW", "weak ACW", "strong ACW")


def running_mean(x, window: int) -> np.ndarray:
    """Running average over ``window`` consecutive entries of the last axis ('valid' part only)."""
    x = np.asarray(x, dtype=float)
    window = int(min(max(1, window), x.shape[-1]))
    c = np.cumsum(np.concatenate([np.zeros(x.shape[:-1] + (1,)), x], axis=-1), axis=-1)
    return (c[..., window:] - c[..., :-window]) / window


def scale_text(study) -> str:
    """One line naming the study's scale and protocol, for a figure's title."""
    return (f"{study.scale} scale, tau = {study.tau:g}: {study.seeds} runs x {study.episodes:,} episodes per beta; best run chosen on "
            f"{study.validate:,} flows, shown on {study.test.n:,} others")


def learning_curve_figure(run: LearningRun, b: int = 0, window: int = 1500, title: str | None = None,
                          figsize=(8, 4.6)):
    """Fig. 4: R_tot of one learning run: running average over ``window`` episodes and the band of single episodes.

    Inset: the running averages of R_lambda (red) and R_E (blue) (Eqs. Rtot, rE).
    """
    tot = run.R_tot[b]
    E = tot.size
    window = min(window, E)
    ep = np.arange(1, E + 1)
    centre = ep[window - 1:] - (window - 1) / 2
    fig, ax = plt.subplots(figsize=figsize)
    # the band of single episodes: 5-95% range of R_tot in bins of window/6 episodes
    width = max(1, window // 6)
    nb = max(1, E // width)
    binned = tot[: nb * width].reshape(nb, -1)
    lo_b, hi_b = np.percentile(binned, [5, 95], axis=1)
    x_b = (np.arange(nb) + 0.5) * width
    ax.fill_between(x_b, lo_b, hi_b, color="0.85", lw=0, label="single episodes (5-95%)")
    ax.plot(centre, running_mean(tot, window), color=COLOR_TOT, lw=2, label=f"running average ({window} episodes)")
    lo, hi = lo_b.min(), hi_b.max()
    ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.6 * (hi - lo))
    ax.set_xlabel("episode")
    ax.set_ylabel(r"$R_{tot}$")
    ax.legend(loc="lower right", fontsize=8)
    ins = ax.inset_axes([0.56, 0.7, 0.4, 0.25])
    ins.plot(centre, running_mean(run.R_lambda[b], window), color=COLOR_LAMBDA, lw=1.5)
    ins.plot(centre, running_mean(run.R_E[b], window), color=COLOR_E, lw=1.5)
    ins.set_title(r"$R_\lambda$ (red), $R_E$ (blue)", fontsize=8)
    ins.tick_params(labelsize=7)
    if title is None:
        title = (f"learning at beta = {run.betas[b]:g}, tau = {run.params.tau:g}: run {run.run} of seed {run.seed}, "
                 f"{E:,} episodes, Q0 = {run.q0[b]:g}")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def _study_curve(ax, study, b, window, inset=True):
    cb = study.curve_bin
    curves = study.curves[b].astype(float)  # bins x (mean R_tot, mean R_lambda, mean R_E, std R_tot)
    nb = curves.shape[0]
    ep = (np.arange(nb) + 0.5) * cb
    w = max(1, int(round(window / cb)))
    centre = running_mean(ep, w)
    mean = running_mean(curves[:, 0], w)
    std = np.sqrt(np.maximum(running_mean(curves[:, 3] ** 2 + curves[:, 0] ** 2, w) - mean**2, 0.0))
    ax.fill_between(centre, mean - std, mean + std, color="0.85", lw=0, label="single episodes: mean +- std")
    ax.plot(centre, mean, color=COLOR_TOT, lw=2, label=f"running average ({w * cb} episodes)")
    ax.set_xlabel("episode")
    ax.set_ylabel(r"$R_{tot}$")
    ax.xaxis.set_major_locator(MaxNLocator(4))  # 400,000-episode runs: labels that do not collide
    ax.xaxis.set_major_formatter(StrMethodFormatter("{x:,.0f}"))
    if inset:
        ins = ax.inset_axes([0.5, 0.12, 0.3, 0.28])
        ins.plot(centre, running_mean(curves[:, 1], w), color=COLOR_LAMBDA, lw=1.3)
        ins.plot(centre, running_mean(curves[:, 2], w), color=COLOR_E, lw=1.3)
        ins.set_title(r"$R_\lambda$ (red), $R_E$ (blue)", fontsize=7)
        ins.tick_params(labelsize=6)


def study_curve_figure(study, b: int, window: int = 1500, figsize=(8, 4.4)):
    """Fig. 4 from a study's stored curve of the best run at beta index ``b`` (bins of ``study.curve_bin``)."""
    k = int(study.best_run[b])
    fig, ax = plt.subplots(figsize=figsize)
    _study_curve(ax, study, b, window)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"learning curve, beta = {study.betas[b]:g}, run {k}\n{scale_text(study)}", fontsize=9)
    fig.tight_layout()
    return fig


def learned_front(study):
    """The Pareto front of all learned policies and the heuristics: objective vectors (R_lambda, R_E), by R_E."""
    pts = np.vstack([study.test.mean.reshape(-1, 2), study.test.heuristic_mean])
    front = pts[nondominated(pts)]
    return front[np.argsort(front[:, 1])]


def _beta_labels(ax, x, y, betas):
    """Label each best point with its beta: betas sharing a point share one label ("0.8, 1"); labels of points
    closer than a label's size go to alternate sides, so that none hides another."""
    groups = []
    for i in np.argsort(x):
        if groups and np.isclose(x[i], x[groups[-1][0]]) and np.isclose(y[i], y[groups[-1][0]]):
            groups[-1].append(i)
        else:
            groups.append([i])
    span_x = np.ptp(np.concatenate([x, [0.0]])) or 1.0
    span_y = np.ptp(y) or 1.0
    side, prev = 1, None
    for g in groups:
        i = g[0]
        near = prev is not None and abs(x[i] - x[prev]) < 0.06 * span_x and abs(y[i] - y[prev]) < 0.06 * span_y
        side = -side if near else 1
        ax.annotate(", ".join(f"{betas[j]:g}" for j in sorted(g, key=lambda j: betas[j])), (x[i], y[i]),
                    xytext=(6, 6) if side > 0 else (-8, -13), textcoords="offset points", fontsize=7,
                    ha="left" if side > 0 else "right")
        prev = i


def front_figure(study, lam: float | None = None, figsize=(8.5, 6)):
    """Fig. 5: <R_lambda> vs <R_E> of every learned policy, the best per beta, the 81 heuristics,
    the tau -> 0 line <R_lambda> = -lambda - (f/lam_norm) <R_E> (Eq. linearity_Rlambda_Re) and the Pareto front.

    All on the test flows (the best run of each beta chosen on the selection flows).
    ``lam`` defaults to minus the passive policy's <R_lambda> (the measured
    Lyapunov exponent lambda); f and the normalization lambda_norm of Eq. (rE) are those of the
    study's configuration.  Inset: relative improvement of the best learned <R_tot>
    over naive and over passive vs beta (+- 1 paired standard error).
    """
    hm = study.test.heuristic_mean
    lam = -float(hm[PASSIVE_ROW, 0]) if lam is None else float(lam)
    config = study.config
    fig, ax = plt.subplots(figsize=figsize)
    lm = study.test.mean
    ax.plot(lm[..., 1].ravel(), lm[..., 0].ravel(), "o", ms=5, mfc="none", mec=COLOR_LEARNED, alpha=0.6,
            label="learned policies")
    ax.plot(hm[:, 1], hm[:, 0], "^", color="k", ms=5, label="81 heuristics")
    best = lm[study.best_run, np.arange(study.betas.size)]
    ax.plot(best[:, 1], best[:, 0], "o", ms=10, color=COLOR_LEARNED, mec="k", mew=0.6,
            label="best learned per beta")
    _beta_labels(ax, best[:, 1], best[:, 0], study.betas)
    for row, name, marker in ((NAIVE_ROW, "naive", "s"), (PASSIVE_ROW, "passive", "p")):
        R_l, R_E = hm[row]
        ax.plot(R_E, R_l, marker, ms=9, mfc="none", mec="k", mew=1.3)
        ax.annotate(name, (R_E, R_l), xytext=(6, -10), textcoords="offset points", fontsize=8)
    x = np.linspace(-2 * config.lam_norm, 0, 50)
    ax.plot(x, linear_law(x, lam, config.f, config.lam_norm), "k--", lw=1,
            label=r"$\tau\to 0$: $-\lambda-(f/\lambda_{norm})R_E$")
    front = learned_front(study)
    ax.plot(front[:, 1], front[:, 0], "--", color="tab:blue", lw=1.2, label="Pareto front")
    ax.set_xlabel(r"$\langle R_E\rangle$")
    ax.set_ylabel(r"$\langle R_\lambda\rangle$")
    ax.legend(loc="lower left", fontsize=8)
    se = study.test.stderr[study.best_run, np.arange(study.betas.size)]
    ax.set_title(f"Fig. 5: {scale_text(study)}\n(+- 1 stderr of the best points: at most "
                 f"{se[:, 1].max():.1g} in R_E, {se[:, 0].max():.1g} in R_lambda, smaller than the markers)",
                 fontsize=9)
    ins = ax.inset_axes([0.66, 0.6, 0.32, 0.33])
    for row, color, marker, name in ((NAIVE_ROW, "tab:red", "s", "vs naive"), (PASSIVE_ROW, "tab:blue", "p",
                                                                                  "vs passive")):
        rel = np.array([study.best_minus(b, row)["relative"] for b in range(study.betas.size)])
        se = np.array([study.best_minus(b, row)["R_tot_stderr"] for b in range(study.betas.size)])
        base = np.abs([study.heuristic_R_tot(beta)[0][row] for beta in study.betas])
        ins.errorbar(study.betas, 100 * rel, yerr=100 * se / base, fmt=marker, color=color, ms=4, capsize=2,
                     label=name)
    ins.axhline(0, color="0.5", lw=0.8)
    ins.set_xlabel(r"$\beta$", fontsize=8)
    ins.set_ylabel(r"improvement of $\langle R_{tot}\rangle$ (%)", fontsize=7)
    ins.tick_params(labelsize=7)
    ins.legend(fontsize=6, loc="upper center")
    fig.tight_layout()
    return fig


def R_tot_vs_beta_figure(study, ax=None, highlight=(), figsize=(7, 5)):
    """Fig. 6 (left): <R_tot> vs beta, the 81 heuristic straight lines and the best learned policy per beta.

    ``highlight``: beta indices to circle (those whose tables are drawn).
    """
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=figsize)
    else:
        fig = ax.figure
    bmax = float(study.betas.max()) if study.betas.max() > 0 else 1.0
    beta = np.linspace(0, bmax, 50)
    hm = study.test.heuristic_mean
    for q in range(hm.shape[0]):
        ax.plot(beta, total_reward(hm[q, 0], hm[q, 1], beta), color="0.7", lw=0.6, zorder=1)
    ax.plot(beta, total_reward(hm[NAIVE_ROW, 0], hm[NAIVE_ROW, 1], beta), color="tab:red", lw=1.5, label="naive",
            zorder=2)
    ax.plot(beta, total_reward(hm[PASSIVE_ROW, 0], hm[PASSIVE_ROW, 1], beta), color="tab:blue", lw=1.5,
            label="passive", zorder=2)
    ax.plot([], [], color="0.7", lw=0.6, label="81 heuristics")
    best = study.test.R_tot[study.best_run, np.arange(study.betas.size)]
    se = study.test.R_tot_stderr[study.best_run, np.arange(study.betas.size)]
    ax.errorbar(study.betas, best, yerr=se, fmt="o", color=COLOR_LEARNED, mec="k", mew=0.5, ms=7, zorder=3,
                label="best learned (+- 1 stderr, test flows)")
    for i, b in enumerate(highlight):
        ax.plot(study.betas[b], best[b], "o", ms=16, mfc="none", mec="k", zorder=4)
        ax.annotate("abcdefgh"[i], (study.betas[b], best[b]), xytext=(8, 8), textcoords="offset points")
    ax.set_xlabel(r"$\beta$")
    ax.set_ylabel(r"$\langle R_{tot}\rangle$")
    ax.set_xlim(0, bmax)
    lo = min(best.min(), hm[PASSIVE_ROW, 0]) - 0.3
    ax.set_ylim(lo, max(best.max(), (hm[:, 0]).max()) + 0.1)
    ax.legend(fontsize=8, loc="lower left")
    if own:
        ax.set_title(f"Fig. 6 (left): {scale_text(study)}", fontsize=9)
        fig.tight_layout()
    return fig


def policy_table(policy, ax=None, title: str | None = None, highlight: bool = True, observation: str = "paper"):
    """A learned policy as a table: rows the level of sigma_par, columns that of sigma_perp (the paper's 4 x 4).

    Each cell draws agent 1 (left) and agent 2 (right) on the n_par axis with
    arrows for their swimming directions (n_perp up); an empty pair is passive.
    Cells are green where the action turns the pair anticlockwise against a
    clockwise flow rotation and orange for the opposite counter-move
    (:func:`lagpair.extensions.observations.counter_rotation`).  A table of a richer
    ``observation`` (``conventions.OBSERVATION``) draws each of its states inside
    the cell of its paper state (:func:`lagpair.extensions.observations.table_cells`: 2 x 2 sub-cells
    for "fine", "vorticity" and "change", 4 x 4 for the 15 previous actions of
    "prev_action"), the paper's cells outlined.
    """
    cells = table_cells(observation)
    pol = check_policy(policy, n_states=len(cells))
    own = ax is None
    if own:
        side = 4.2 if len(cells) <= 64 else 6.5
        fig, ax = plt.subplots(figsize=(side, side))
    else:
        fig = ax.figure
    cr = counter_rotation(pol, observation)
    for s, a in enumerate(pol):
        col, row, size = cells[s]
        x0, y0 = col, N_LEVELS - row - size  # strong contraction on top
        face = "white"
        if highlight and cr[s] > 0:
            face = COLOR_ACW_COUNTER
        elif highlight and cr[s] < 0:
            face = COLOR_CW_COUNTER
        ax.add_patch(Rectangle((x0, y0), size, size, fc=face, ec="0.6", lw=0.8 * size))
        ax1, ax2 = x0 + 0.3 * size, x0 + 0.7 * size
        yc = y0 + 0.5 * size
        ax.plot([ax1, ax2], [yc, yc], ls=":", color="0.5", lw=0.8 * size)
        for alpha, (xa, color) in enumerate(zip((ax1, ax2), ("tab:blue", "tab:orange"))):
            ax.plot(xa, yc, "o", ms=5 * size, color=color, zorder=3)
            dx, dy = AGENT_DIRECTIONS[a, alpha]
            if dx or dy:
                ax.add_patch(FancyArrowPatch((xa, yc), (xa + 0.26 * size * dx, yc + 0.34 * size * dy),
                                             arrowstyle="-|>", mutation_scale=9 * size, color=color,
                                             lw=1.6 * size, zorder=4))
        if size >= 0.5:
            ax.text(x0 + 0.04 * size, y0 + 0.9 * size, str(int(a)), fontsize=6, va="top", color="0.3")
    if len(cells) > N_STATES:
        for k in range(N_LEVELS + 1):
            ax.axhline(k, color="0.2", lw=1.2)
            ax.axvline(k, color="0.2", lw=1.2)
    ax.set_xlim(0, N_LEVELS)
    ax.set_ylim(0, N_LEVELS)
    ax.set_aspect("equal")
    ax.set_xticks(np.arange(N_LEVELS) + 0.5, PERP_LEVELS, fontsize=6, rotation=30)
    ax.set_yticks(np.arange(N_LEVELS) + 0.5, PAR_LEVELS[::-1], fontsize=6)
    ax.tick_params(length=0)
    if title:
        ax.set_title(title, fontsize=8)
    if own:
        fig.tight_layout()
    return fig


def policies_figure(study, betas_idx=None, figsize=None):
    """Fig. 6: <R_tot> vs beta (left) and the tables of the best learned policies at ``betas_idx`` (right)."""
    if betas_idx is None:
        betas_idx = _default_table_betas(study)
    n = len(betas_idx)
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    figsize = figsize or (7 + 3.2 * cols, max(5, 3.3 * rows))
    fig = plt.figure(figsize=figsize)
    gs = fig.add_gridspec(rows, 2 + cols, width_ratios=[1.1, 1.1] + [1] * cols)
    R_tot_vs_beta_figure(study, ax=fig.add_subplot(gs[:, :2]), highlight=betas_idx)
    for i, b in enumerate(betas_idx):
        ax = fig.add_subplot(gs[i // cols, 2 + i % cols])
        best = study.best(b)
        policy_table(best["policy"], ax=ax, observation=study.config.observation,
                     title=f"{'abcdefgh'[i]}) beta = {study.betas[b]:g}: "
                                                   f"<R_tot> = {best['R_tot']:.3f} +- {best['R_tot_stderr']:.3f}")
    fig.suptitle(f"Fig. 6: {scale_text(study)}; green/orange: ACW/CW counter-rotation", fontsize=9)
    fig.tight_layout()
    return fig


def _default_table_betas(study):
    """Four betas spread over the transition (the paper shows 4 tables around beta = 0.3)."""
    targets = (0.0, 0.2, 0.3, 0.4)
    return [int(np.argmin(np.abs(study.betas - t))) for t in targets][: study.betas.size]


def beta_panel_figure(study, b: int, figsize=(13, 4.2)):
    """One beta of a study at a glance (the widget's view): policy table, its point on the front, learning curve."""
    fig, axes = plt.subplots(1, 3, figsize=figsize, gridspec_kw={"width_ratios": [1, 1.3, 1.5]})
    best = study.best(b)
    policy_table(best["policy"], ax=axes[0], observation=study.config.observation,
                 title=f"best learned, beta = {study.betas[b]:g} (run {best['run']})")
    ax = axes[1]
    lm, hm = study.test.mean, study.test.heuristic_mean
    ax.plot(hm[:, 1], hm[:, 0], "^", color="0.5", ms=4, label="heuristics")
    ax.plot(lm[..., 1].ravel(), lm[..., 0].ravel(), "o", ms=4, mfc="none", mec=COLOR_LEARNED, alpha=0.5,
            label="learned")
    front = learned_front(study)
    ax.plot(front[:, 1], front[:, 0], "--", color="tab:blue", lw=1)
    ax.errorbar(best["R_E"], best["R_lambda"], xerr=best["R_E_stderr"], yerr=best["R_lambda_stderr"], fmt="o",
                ms=10, color="tab:red", mec="k", label=f"best at beta = {study.betas[b]:g}")
    x = np.linspace(ax.get_xlim()[0], ax.get_xlim()[1], 2)
    ax.plot(x, best["R_tot"] - study.betas[b] * x, ":", color="tab:red", lw=1, label=r"$R_{tot}$ = const")
    ax.set_xlabel(r"$\langle R_E\rangle$")
    ax.set_ylabel(r"$\langle R_\lambda\rangle$")
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title(f"<R_tot> = {best['R_tot']:.4f} +- {best['R_tot_stderr']:.4f}", fontsize=8)
    _study_curve(axes[2], study, b, 1500, inset=False)
    axes[2].set_title(f"its learning curve ({study.episodes:,} episodes)", fontsize=8)
    fig.suptitle(scale_text(study), fontsize=9)
    fig.tight_layout()
    return fig


def selection_bias_figure(*studies, figsize=(8, 4)):
    """The selection bias of each study vs beta, +- 1 stderr (:meth:`lagpair.study.result.Study.selection_bias`):
    the best learned policy's margin over passive (paired, common flows) on the selection flows that chose it
    minus the same on the independent test flows; the dashed line of each colour is the offset of the two
    sets of flows (passive's <R_tot> on the selection minus on the test flows), common to every policy."""
    fig, ax = plt.subplots(figsize=figsize)
    for i, study in enumerate(studies):
        rows = [study.selection_bias(b) for b in range(study.betas.size)]
        keep = np.array([np.any(study.best_policies[b] != 0) for b in range(study.betas.size)])
        bias = np.array([r["paired"]["bias"] for r in rows])[keep]
        se = np.array([r["paired"]["bias_stderr"] for r in rows])[keep]
        shift = (i - (len(studies) - 1) / 2) * 0.008
        ax.errorbar(study.betas[keep] + shift, bias, yerr=se, fmt="o", ms=5, capsize=2, color=f"C{i}",
                    label=f"{study.scale} scale: best of {study.seeds} runs, {study.validate:,} flows per set")
        ax.axhline(rows[0]["offset"]["bias"], color=f"C{i}", ls="--", lw=1,
                   label=f"{study.scale} scale: offset of the two sets of flows (passive)")
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel(r"$\beta$")
    ax.set_ylabel(r"(best $-$ passive) on selection $-$ on test")
    ax.set_title("selection bias of the best learned policy (betas where it swims; +- 1 stderr)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def schedules_figure(tau: float = 0.3, n_max: float = 2e5, figsize=(7, 3.6)):
    """Eqs. (alpha) and (eps): the learning rate and the exploration vs the visit counts, for tau."""
    n = np.logspace(0, np.log10(n_max), 200)
    fig, ax = plt.subplots(figsize=figsize)
    ax.loglog(n, learning_rate(n, tau), label=r"$\alpha$ vs $n(s,a)$")
    ax.loglog(n, exploration_rate(n, tau), "--", label=r"$\epsilon$ vs $n(s)$")
    # the large-n law of both: alpha ~ 5 (tau n)^(-gamma)
    ax.loglog(n, SCHEDULE_SCALE * (tau * n) ** -SCHEDULE_EXPONENT, ":", color="0.5", label=r"$5(\tau n)^{-4/5}$")
    ax.set_ylim(learning_rate(n_max, tau) / 2, 0.05)
    ax.set_xlabel("visits n")
    ax.set_ylabel("rate")
    ax.legend(fontsize=8)
    ax.set_title(f"schedules of Appendix A at tau = {tau:g} (identical formulas; both start at 5/200)", fontsize=9)
    fig.tight_layout()
    return fig


def q0_figure(run: LearningRun, R_tot, stderr, baselines: dict | None = None, window: int = 1500,
              figsize=(12, 4.2)):
    """What the optimistic initial value does: learners that differ only by Q0 (same beta, flows, exploration).

    Left: running average of the training R_tot of each learner of ``run``.
    Right: validated <R_tot> (with stderr) of the greedy policy at each checkpoint of
    ``run.extra["checkpoints"]``; ``R_tot``, ``stderr`` have shape (C, B).
    ``baselines``: {name: <R_tot>} drawn as horizontal lines (e.g. naive, best heuristic).
    """
    marks = run.extra["checkpoints"]
    R_tot, stderr = np.asarray(R_tot), np.asarray(stderr)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=figsize)
    w = min(window, run.episodes)
    centre = np.arange(w, run.episodes + 1) - (w - 1) / 2
    colors = plt.cm.viridis(np.linspace(0, 0.9, run.betas.size))
    for b in range(run.betas.size):
        label = f"Q0 = {run.q0[b]:g}"
        ax.plot(centre, running_mean(run.R_tot[b], w), color=colors[b], lw=1.5, label=label)
        bx.errorbar(marks, R_tot[:, b], yerr=stderr[:, b], fmt="o-", color=colors[b], ms=4, capsize=2, label=label)
    for (name, value), ls in zip((baselines or {}).items(), ("--", ":", "-.")):
        bx.axhline(value, color="k", ls=ls, lw=1, label=name)
        ax.axhline(value, color="k", ls=ls, lw=1)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"training $R_{{tot}}$, running average over {w}")
    ax.legend(fontsize=8)
    bx.set_xscale("log")
    bx.set_xlabel("episodes of learning")
    bx.set_ylabel(r"validated $\langle R_{tot}\rangle$ of the greedy policy")
    bx.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"the optimistic start: beta = {run.betas[0]:g}, tau = {run.params.tau:g}, run {run.run} of seed "
                 f"{run.seed}, {run.episodes:,} episodes (same flows and exploration numbers for every Q0)",
                 fontsize=9)
    fig.tight_layout()
    return fig
