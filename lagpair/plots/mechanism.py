"""Figures of the counter-rotation mechanism (chapter 7): where the learned tables counter-rotate, in all 16
states, and how much closer their action holds the separation to the compressing direction than naive's.

Every function takes results -- a :class:`lagpair.analyses.mechanism.Mechanism` (or its parts) -- and returns a
matplotlib Figure whose title says which scale (runs, flows) made it.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from lagpair.analyses.mechanism import Alignment, CounterRotationTable, Mechanism
from lagpair.model.states import N_LEVELS, N_STATES
from lagpair._runtime.checks import check_choice, fail
from lagpair.plots.learning import COLOR_ACW_COUNTER, COLOR_CW_COUNTER

__all__ = ["counter_rotation_figure", "mechanism_figure"]

_WHAT_LABEL = {"alignment": r"$\Delta a$ (cos$^2$ to compressing dir.)",
               "sigma_par": r"$\Delta\sigma_\parallel$", "growth": r"$\Delta\ln|R|$ over the interval"}


def _state_ticks(ax):
    ax.set_xticks(range(N_STATES))
    ax.set_xticklabels([f"{s}\n({s // N_LEVELS},{s % N_LEVELS})" for s in range(N_STATES)], fontsize=7)
    ax.set_xlim(-0.6, N_STATES - 0.4)
    ax.axvline(2 * N_LEVELS - 0.5, color="0.4", lw=0.8, ls=":")


def _counter_colors():
    # a counter-move is ACW (green) where the flow turns the pair CW (level_perp 0, 1), CW (orange) elsewhere
    return [COLOR_ACW_COUNTER if s % N_LEVELS < 2 else COLOR_CW_COUNTER for s in range(N_STATES)]


def _share_panel(ax, table: CounterRotationTable, b: int):
    share, se = table.share[b], table.share_stderr[b]
    best = table.best[b] != 0
    x = np.arange(N_STATES)
    ax.bar(x, share, yerr=se, color=_counter_colors(), edgecolor=np.where(best, "k", "0.6"),
           linewidth=np.where(best, 1.6, 0.6), capsize=2, error_kw={"lw": 0.8})
    for s in np.flatnonzero(best):
        ax.annotate("best", (s, share[s] + se[s]), xytext=(0, 2), textcoords="offset points", ha="center",
                    fontsize=6)
    ax.set_ylim(0, 1.22)
    ax.set_ylabel(f"share of the {table.K} runs\ncounter-rotating")
    ax.text(2 * N_LEVELS - 0.7, 1.13, "contracting", ha="right", fontsize=7, color="0.3")
    ax.text(2 * N_LEVELS - 0.3, 1.13, "expanding", ha="left", fontsize=7, color="0.3")
    _state_ticks(ax)


def counter_rotation_figure(table: CounterRotationTable, beta: float, figsize=(8, 3.2)):
    """Per state, the share of the runs at ``beta`` that counter-rotate (bars, +- binomial stderr; green ACW
    against a CW flow, orange CW against an ACW flow, paper Fig. 6's colours), the best run's states outlined."""
    if not isinstance(table, CounterRotationTable):
        fail("table", "must be a CounterRotationTable (mechanism.counter_rotation_table)", type(table).__name__)
    b = table.beta_index(beta)
    fig, ax = plt.subplots(figsize=figsize)
    _share_panel(ax, table, b)
    ax.set_xlabel("state (level_par, level_perp)")
    ax.set_title(f"counter-rotation at beta = {table.betas[b]:g}, tau = {table.tau:g}: {table.K} runs "
                 f"(+- binomial stderr); outlined: the best table", fontsize=9)
    fig.tight_layout()
    return fig


def _gain_panel(ax, al: Alignment, p: int, what: str, naive_row):
    x = np.arange(N_STATES)
    m, se = al.per_state(p, what, "counterfactual")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.errorbar(x - 0.12, m, yerr=se, fmt="o", ms=5, color="tab:blue", capsize=2,
                label="its action - naive's, same R (counterfactual)")
    if naive_row is not None and what != "growth":
        m2 = np.full(N_STATES, np.nan)
        se2 = np.full(N_STATES, np.nan)
        with np.errstate(invalid="ignore"):
            for s in range(N_STATES):
                if al.counts[p][:, s].sum() and al.counts[naive_row][:, s].sum():
                    m2[s], se2[s] = al.conditional_difference(p, naive_row, (s,), what)
        ax.errorbar(x + 0.12, m2, yerr=se2, fmt="s", ms=4, mfc="none", color="tab:red", capsize=2,
                    label="own trajectory - naive's, same state")
    ax.set_ylabel(_WHAT_LABEL[what] + "\nlearned - naive")
    ax.legend(fontsize=7, loc="best")
    _state_ticks(ax)


def mechanism_figure(mechanism: Mechanism, beta: float, what: str = "alignment", figsize=(8.5, 5.6)):
    """Two panels per state at ``beta``: the counter-rotation share of the runs (top, as
    :func:`counter_rotation_figure`) and the gain of the best table over naive (bottom, +- paired stderr
    clustered by flow): its action's interval average of ``what`` ("alignment" a, "sigma_par" or "growth")
    minus the naive action's from the same R on the same flow, and, for a and sigma_par, its own
    trajectory's mean in the state minus naive's (open squares).  States the table never reaches are
    blank; where its action is naive's the counterfactual is exactly 0."""
    if not isinstance(mechanism, Mechanism):
        fail("mechanism", "must be a Mechanism (mechanism.mechanism_summary)", type(mechanism).__name__)
    check_choice("what", what, tuple(_WHAT_LABEL))
    table, al = mechanism.table, mechanism.alignment
    b = table.beta_index(beta)
    p = mechanism.row(beta)
    naive_row = al.labels.index("naive") if "naive" in al.labels else None
    fig, (top, bottom) = plt.subplots(2, 1, figsize=figsize, sharex=True)
    _share_panel(top, table, b)
    _gain_panel(bottom, al, p, what, naive_row)
    bottom.set_xlabel("state at the decision (level_par, level_perp)")
    top.set_title(f"beta = {table.betas[b]:g}, tau = {table.tau:g}: counter-rotation share over {table.K} runs "
                  f"(+- binomial stderr, outlined: the best table)\nand its gain over naive on {al.scale} "
                  f"(+- paired stderr)", fontsize=9)
    fig.tight_layout()
    return fig
