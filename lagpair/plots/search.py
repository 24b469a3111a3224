"""Figures of chapter 8: local search around the learned policies (:mod:`lagpair.analyses.search`).

Every function takes results -- a :class:`lagpair.analyses.search.HeldOut` (tables
evaluated on held-out flows) and :class:`lagpair.analyses.search.SearchResult` s -- and
returns a matplotlib Figure whose title says which flows and which scale made it.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from lagpair.control.policies import check_policies, passive
from lagpair.model.states import N_LEVELS
from lagpair.chaos.theory import linear_law
from lagpair.plots.learning import COLOR_LEARNED, policy_table

__all__ = ["search_front_figure", "gain_check_figure", "moves_figure", "verdicts_figure", "LABEL_STYLE"]

#: Marker and colour of each kind of starting table.
LABEL_STYLE = {"learned": ("*", "tab:red"), "heuristic": ("D", "tab:green"), "random": ("X", "tab:purple")}


def _kind(label: str) -> str:
    """The kind of start of a search from its label, e.g. "random 1, beta = 0.3" -> "random"."""
    words = label.split(",")[0].split()
    return words[0] if words else "other"


def _style(label: str):
    return LABEL_STYLE.get(_kind(label), ("o", "0.3"))


def search_front_figure(held, learned, searched, heuristics, params, scale: str = "", figsize=(8.5, 6)):
    """<R_lambda> vs <R_E> on the held-out flows: the 81 heuristics, the best learned policies (their front,
    joined by beta), the searched tables and the tau -> 0 line of Eq. (linearity_Rlambda_Re); error bars: one
    standard error of each mean on the held-out flows (often smaller than the markers).

    ``learned`` (B, 16) the best learned policy per beta; ``searched``: the
    :class:`~lagpair.analyses.search.SearchResult` s, drawn by the label of their start
    (:data:`LABEL_STYLE`), those from the learned tables joined as the searched
    front; ``heuristics`` (81, 16).  lambda of the line is minus the passive
    policy's held-out <R_lambda> (passive must be among the evaluated tables).
    """
    fig, ax = plt.subplots(figsize=figsize)
    h = held.objectives(check_policies(heuristics, "heuristics"))
    ax.plot(h[:, 1], h[:, 0], "^", color="0.45", ms=5, label=f"{h.shape[0]} heuristics")
    lp, lse = held.objectives(learned), held.objectives_stderr(learned)
    order = np.argsort(lp[:, 1])
    ax.errorbar(lp[order, 1], lp[order, 0], xerr=lse[order, 1], yerr=lse[order, 0], fmt="o-",
                color=COLOR_LEARNED, mec="k", mew=0.5, ms=8, lw=1, capsize=2, label="best learned per beta")
    seen = set()
    from_learned = []
    for r in searched:
        marker, color = _style(r.label)
        kind = _kind(r.label)
        x, xe = held.objectives(r.final[None])[0], held.objectives_stderr(r.final[None])[0]
        ax.errorbar(x[1], x[0], xerr=xe[1], yerr=xe[0], fmt=marker, color=color,
                    ms=10 if kind == "learned" else 7, mec="k", mew=0.5, capsize=2, alpha=0.9,
                    label=f"searched from {kind}" if kind not in seen else None)
        seen.add(kind)
        if kind == "learned":
            from_learned.append(x)
    if from_learned:
        f = np.array(from_learned)
        f = f[np.argsort(f[:, 1])]
        ax.plot(f[:, 1], f[:, 0], ":", color="tab:red", lw=1)
    lam = -held.objectives(passive()[None])[0, 0]
    xs = np.linspace(min(h[:, 1].min(), lp[:, 1].min()) * 1.05, 0, 2)
    ax.plot(xs, linear_law(xs, lam, params.f, params.lam_norm), "k--", lw=1,
            label=(rf"$\tau\to 0$: $-\lambda-(f/\lambda_{{norm}})\langle R_E\rangle$, "
                   rf"$f = {params.f:g}$, $\lambda_{{norm}} = {params.lam_norm:g}$"))
    ax.set_xlabel(r"$\langle R_E\rangle$ (held-out flows)")
    ax.set_ylabel(r"$\langle R_\lambda\rangle$ (held-out flows)")
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(f"searched vs learned, tau = {params.tau:g}; held out: {held.describe()}\n{scale}", fontsize=9)
    fig.tight_layout()
    return fig


def gain_check_figure(reports, scale: str = "", figsize=(11, 4.4)):
    """Selection noise: each accepted move's gain on the selection flows (x) against its paired gain on the
    held-out flows (y, with its standard error); left the moves of the searches from learned tables, right
    the others (heuristic and random starts).  On the diagonal a move's gain is real; below it, selected noise.
    """
    fig, axes = plt.subplots(1, 2, figsize=figsize)
    groups = ([r for r in reports if _kind(r.label) == "learned"],
              [r for r in reports if _kind(r.label) != "learned"])
    titles = ("moves from the learned tables", "moves from heuristic and random tables")
    for ax, group, title in zip(axes, groups, titles):
        seen = set()
        allx = [0.0]
        for r in group:
            if r.n_moves == 0:
                continue
            marker, color = _style(r.label)
            kind = _kind(r.label)
            ax.errorbar(r.selection_move_gain, r.move_gain, yerr=r.move_gain_stderr, fmt=marker, color=color,
                        ms=6, mec="k", mew=0.4, capsize=2, lw=0.8, alpha=0.85,
                        label=kind if kind not in seen else None)
            seen.add(kind)
            allx.extend(r.selection_move_gain.tolist())
            allx.extend((r.move_gain + r.move_gain_stderr).tolist())
        hi = max(allx) * 1.1 or 1.0
        ax.plot([0, hi], [0, hi], "k--", lw=0.8, label="held-out = selection")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_xlabel(r"gain of the move in $\langle R_{tot}\rangle$, selection flows")
        ax.set_ylabel("its gain on the held-out flows")
        ax.set_title(title, fontsize=9)
        if seen:
            ax.legend(fontsize=7, loc="upper left")
        else:
            ax.text(0.5, 0.5, "no moves", transform=ax.transAxes, ha="center")
    fig.suptitle(f"is the search's gain real?  {scale}", fontsize=9)
    fig.tight_layout()
    return fig


def moves_figure(results, scale: str = "", per_row: int = 2, figsize=None):
    """The start and the final table of each search in ``results`` side by side (``per_row`` pairs a row), the
    changed states boxed in red (cell colours: counter-rotation, as :func:`lagpair.plots.learning.policy_table`)."""
    n = len(results)
    per_row = max(1, min(per_row, n))
    rows = int(np.ceil(n / per_row))
    figsize = figsize or (3.3 * 2 * per_row, 3.4 * rows)
    fig, axes = plt.subplots(rows, 2 * per_row, figsize=figsize, squeeze=False)
    for ax in axes.ravel()[2 * n:]:
        ax.set_axis_off()
    for i, r in enumerate(results):
        pair = axes[i // per_row, 2 * (i % per_row): 2 * (i % per_row) + 2]
        policy_table(r.start, ax=pair[0], title=f"{r.label.split(',')[0]} table, beta = {r.beta:g}")
        policy_table(r.final, ax=pair[1], title=f"after {r.n_moves} move(s)")
        for s in r.changed_states:
            lp, lq = divmod(int(s), N_LEVELS)
            for ax in pair:
                ax.add_patch(Rectangle((lq, N_LEVELS - 1 - lp), 1, 1, fill=False, ec="tab:red", lw=2.2, zorder=5))
    fig.suptitle(f"what the search changes (red boxes; green/orange: ACW/CW counter-rotation); {scale}", fontsize=9)
    fig.tight_layout()
    return fig


#: Colour of each answer of a local-optimum verdict (the best single change minus the table).
ANSWER_COLOR = {"no": "tab:red", "yes": "tab:blue"}


def verdicts_figure(verdicts, scale: str = "", figsize=(7.5, 4.2)):
    """The best single change minus the learned table, per beta, on the held-out flows: each point the paired
    <R_tot> difference (Eq. totreward) of a :class:`~lagpair.analyses.verdicts.Verdict`, its bar +- z stderr
    (the detectable size); red where a change is detectably better (not a local optimum), blue where it is
    detectably worse, grey where the difference is within the detectable size.  ``verdicts``: beta -> Verdict."""
    betas = np.array(sorted(verdicts), dtype=float)
    fig, ax = plt.subplots(figsize=figsize)
    ax.axhline(0.0, color="0.3", lw=0.8)
    for b in betas:
        v = verdicts[b]
        color = ANSWER_COLOR.get(v.answer, "0.5")
        ax.errorbar([b], [v.effect], yerr=[v.detectable], fmt="o", color=color, ms=6, capsize=3)
    for answer, color in (("no: a single change is better", "tab:red"), ("yes: every change is worse", "tab:blue"),
                          ("not resolved", "0.5")):
        ax.plot([], [], "o", color=color, label=answer)
    ax.set_xlabel(r"weight $\beta$ of the energy objective", fontsize=11)
    ax.set_ylabel(r"best single change $-$ learned," "\n" r"held-out $\langle R_{tot}\rangle$", fontsize=11)
    ax.tick_params(labelsize=10)
    ax.legend(fontsize=9, loc="lower left", title="a local optimum?", title_fontsize=9)
    ax.set_title(f"is the learned table a local optimum? bars: $\\pm z$ stderr\n{scale}", fontsize=10)
    fig.tight_layout()
    return fig
