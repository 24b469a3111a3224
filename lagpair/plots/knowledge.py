"""Figures of chapter 10 (:mod:`lagpair.analyses.knowledge`): what each observation model gains, against tau; where it sits
between the best heuristic and the forecast reference; and how its greedy tables settle during learning."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from lagpair.conventions import OBSERVATIONS
from lagpair.analyses.knowledge import BASELINE, learner_of

__all__ = ["knowledge_gains_figure", "fraction_figure", "settling_figure", "ladder_figure"]


def _tau_axis(ax, taus, lyapunov_time):
    if lyapunov_time is not None:
        ax.axvline(lyapunov_time, color="k", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_xticks(taus, [f"{t:g}" for t in taus], fontsize=7)
    ax.minorticks_off()
    ax.set_xlabel(r"$\tau$")


def _styles(rows) -> dict:
    """A line style per row, the same in every figure: each observation model its colour and marker (by its
    place in ``conventions.OBSERVATIONS``), solid as a table, dashed with open markers under coarse coding."""
    out = {}
    for r in rows:
        if r in ("naive", "passive"):
            out[r] = dict(ls="--", color="0.5", marker="PX"[r == "passive"])
            continue
        observation, coding = learner_of(r)
        k = OBSERVATIONS.index(observation)
        out[r] = dict(color=f"C{k}", marker="os^vD"[k % 5],
                      **(dict(ls="-") if coding == "table" else dict(ls="--", mfc="white")))
    return out


def _panels(kn, figsize):
    fig, axes = plt.subplots(1, kn.betas.size, figsize=figsize or (4.2 * kn.betas.size, 3.6), squeeze=False,
                             sharey=True)
    return fig, axes[0]


def knowledge_gains_figure(kn, over: str = BASELINE, figsize=None, intervals: bool = False, rows=None):
    """<R_tot> of each observation model's best table minus ``over``'s (default the paper's 16 states) against
    tau (log axis), one panel per beta, +- 1 paired stderr on the common test flows; with ``intervals``, the
    bars are each learner's 95% intervals (:meth:`lagpair.analyses.knowledge.Knowledge.estimate`: the flow
    noise and the spread over its learning runs, simultaneous over its tau x beta cells); ``rows``: the
    learners drawn (default every one but ``over``); dotted: 1/lambda."""
    fig, axes = _panels(kn, figsize)
    rows = [o for o in kn.observations if o != over] if rows is None else list(rows)
    m = kn.taus.size * kn.betas.size
    styles = _styles(kn.observations)
    for ax, beta in zip(axes, kn.betas):
        ax.axhline(0.0, color="k", lw=1, label=over)
        for i, o in enumerate(rows):
            if intervals:
                es = [kn.estimate(o, over, t, beta, m) for t in kn.taus]
                g = np.array([[e.value, e.critical * e.stderr] for e in es])
            else:
                g = np.array([kn.gain(o, over, t, beta) for t in kn.taus])
            shift = 1 + 0.03 * (i - (len(rows) - 1) / 2)  # side by side on the log axis
            ax.errorbar(kn.taus * shift, g[:, 0], g[:, 1], ms=4, capsize=2, label=f"{o} ({kn.n_states[o]} states)",
                        **styles[o])
        _tau_axis(ax, kn.taus, kn.lyapunov_time)
        ax.set_title(rf"$\beta = {beta:g}$", fontsize=9)
    axes[0].set_ylabel(rf"$\langle R_{{tot}}\rangle - $ {over}")
    axes[-1].legend(fontsize=7)
    bars = "95% intervals, flows and runs" if intervals else "paired stderr"
    fig.suptitle(f"best learned table of each observation minus {over}'s, {kn.n_flows:,} test flows "
                 f"({bars})", fontsize=9)
    fig.tight_layout()
    return fig


def fraction_figure(kn, rows=None, figsize=None):
    """The fraction of the way from the best heuristic (0) to the forecast reference (1) against tau, one panel
    per beta, for ``rows`` (default every observation model, naive and passive), +- 1 stderr (delta method)."""
    rows = list(kn.observations) + ["naive", "passive"] if rows is None else list(rows)
    fig, axes = _panels(kn, figsize)
    styles = _styles(rows)
    lo, hi = -0.05, 0.05
    for ax, beta in zip(axes, kn.betas):
        ax.axhline(0.0, color="k", lw=1, label="best heuristic")
        for i, r in enumerate(rows):
            gaps = [kn.fraction(r, t, beta) for t in kn.taus]
            f = np.array([g.fraction[0] for g in gaps])
            s = np.array([g.stderr[0] for g in gaps])
            shift = 1 + 0.03 * (i - (len(rows) - 1) / 2)
            ax.errorbar(kn.taus * shift, f, s, ms=4, capsize=2, label=r, **styles[r])
            lo, hi = min(lo, np.min(f - s)), max(hi, np.max(f + s))
        _tau_axis(ax, kn.taus, kn.lyapunov_time)
        ax.set_title(rf"$\beta = {beta:g}$", fontsize=9)
    pad = 0.08 * (hi - lo)
    for ax in axes:
        ax.set_ylim(lo - pad, hi + pad)
        if hi + pad >= 1.0:
            ax.axhline(1.0, color="C3", lw=1, ls="--", label="forecast")
    axes[0].set_ylabel("fraction of the way to the forecast (1)")
    axes[-1].legend(fontsize=7, ncol=2)
    fig.suptitle(f"between the best heuristic (0) and the forecast reference (1), {kn.n_flows:,} test flows",
                 fontsize=9)
    fig.tight_layout()
    return fig


def settling_figure(settle: dict, betas, figsize=None):
    """Each checkpoint's greedy table minus the last one (paired, +- 1 stderr) against the episodes learned, one
    panel per beta, one line per observation model (:func:`lagpair.analyses.knowledge.settling`); the arrow marks
    where the table has settled (:func:`lagpair.analyses.knowledge.settled_at`)."""
    betas = list(betas)
    fig, axes = plt.subplots(1, len(betas), figsize=figsize or (4.2 * len(betas), 3.6), squeeze=False,
                             sharey=True)
    styles = _styles(settle)
    for b, (ax, beta) in enumerate(zip(axes[0], betas)):
        ax.axhline(0.0, color="k", lw=1)
        for i, (o, r) in enumerate(settle.items()):
            x = r["checkpoints"]
            ax.errorbar(x, r["minus_last"][:, b], r["minus_last_stderr"][:, b], ms=4, capsize=2,
                        label=f"{o} ({r['n_states']} states)", **styles[o])
            if r["settled"][b] is not None:
                ax.annotate("", (r["settled"][b], 0.0), (r["settled"][b], -0.04 - 0.01 * i),
                            arrowprops=dict(arrowstyle="->", color=styles[o]["color"]))
        ax.set_xscale("log")
        marks = next(iter(settle.values()))["checkpoints"]
        ax.set_xticks(marks, [f"{m / 1000:g}k" for m in marks], fontsize=7)
        ax.minorticks_off()
        ax.set_xlabel("episodes")
        ax.set_title(rf"$\beta = {beta:g}$", fontsize=9)
    axes[0, 0].set_ylabel(r"$\langle R_{tot}\rangle$ - last table's")
    axes[0, -1].legend(fontsize=7)
    fig.suptitle("greedy table at each checkpoint minus the last one (paired, validation flows)", fontsize=9)
    fig.tight_layout()
    return fig


def ladder_figure(ladder, kn=None, lower_bounds=None, figsize=None, linear_within: float = 0.05):
    """The ladder of knowledge: each rung's <R_tot> minus the best heuristic's against tau lambda (log axis), one
    panel per beta, with 95% intervals of the flow noise and the runs, simultaneous over each rung's tau x beta
    cells (:func:`lagpair.analyses.knowledge.ladder_gains`): the paper's 16 states, "ahead" (the 16 states of the
    gradient at the end of the coming interval) and the forecast reference, from the ladder's replay
    ``ladder``, and the two-interval forecast when it holds it; with ``kn`` (the replay of every learner, on the same test flows), each table of the present
    flow's richer observations as a thin grey line.  ``lower_bounds``: {learner: taus} where the learner had
    not settled, drawn with open markers (a lower bound); dotted: tau lambda = 1.  The gain axis is
    symmetric-logarithmic, linear within +- ``linear_within``, so that the learners' gains and the
    forecast's are read on one axis."""
    from lagpair.analyses.knowledge import AHEAD, ladder_gains

    g = ladder_gains(ladder)
    lower = {} if lower_bounds is None else lower_bounds
    fig, axes = _panels(ladder, figsize)
    x = ladder.taus / ladder.lyapunov_time
    rungs = (("paper", BASELINE, "C0", "o", "the present: 16 states"),
             ("over_heuristic", AHEAD, "C5", "s", "the coming interval, partially: ahead"),
             ("forecast", "forecast", "C3", "^", "the coming interval, fully: forecast"))
    if "forecast2" in g:
        rungs += (("forecast2", "forecast2", "C1", "v", "the next two intervals, fully: two-interval forecast"),)
    for b, (ax, beta) in enumerate(zip(axes, ladder.betas)):
        ax.axhline(0.0, color="k", lw=1, label="best heuristic")
        if kn is not None:
            m = kn.taus.size * kn.betas.size
            rich = [o for o in kn.observations if o != BASELINE and learner_of(o)[1] == "table"]
            for i, o in enumerate(rich):
                es = [kn.estimate(o, "heuristic", t, beta, m) for t in kn.taus]
                v = np.array([e.value for e in es])
                err = np.array([[e.value - e.low for e in es], [e.high - e.value for e in es]])
                ax.errorbar(kn.taus / kn.lyapunov_time * (1 + 0.025 * (i - 1.5)), v, err, color="0.65", lw=0.8,
                            marker=".", ms=3, capsize=1, label="the present, richer (each table)" if i == 0 else None)
        for k, (key, row, color, marker, label) in enumerate(rungs):
            es = [g[key][i][b] for i in range(ladder.taus.size)]
            v = np.array([e.value for e in es])
            err = np.array([[e.value - e.low for e in es], [e.high - e.value for e in es]])
            shift = 1 + 0.04 * (k - 1)
            ax.errorbar(x * shift, v, err, color=color, marker=marker, ms=5, capsize=2, label=label)
            low = [i for i, t in enumerate(ladder.taus) if any(np.isclose(t, u) for u in lower.get(row, ()))]
            if low:
                ax.plot(x[low] * shift, v[low], ls="none", marker=marker, ms=5, mfc="white", mec=color)
        ax.axvline(1.0, color="k", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_xticks(x, [f"{t:.2f}" for t in x], fontsize=7)
        ax.minorticks_off()
        ax.set_xlabel(r"$\tau\lambda$")
        ax.set_title(rf"$\beta = {beta:g}$", fontsize=9)
    for ax in axes:
        ax.set_yscale("symlog", linthresh=linear_within)
        ax.axhspan(-linear_within, linear_within, color="0.95", zorder=0)
        lo, hi = ax.get_ylim()
        ticks = [y for y in (-1.0, -0.2, -linear_within, 0.0, linear_within, 0.2, 1.0) if lo <= y <= hi]
        ax.set_yticks(ticks, [f"{y:g}" for y in ticks])
        ax.yaxis.set_minor_locator(plt.NullLocator())
    axes[0].set_ylabel(r"$\langle R_{tot}\rangle$ - best heuristic")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.suptitle(f"the ladder of knowledge, {ladder.n_flows:,} test flows (95% intervals; the axis linear "
                 f"within the grey band, +-{linear_within:g})", fontsize=9)
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    return fig
