"""The book's one error-bar convention, stated on every figure with bars.

Every error bar and every shaded band in the figures of chapters 1-6 is **+-1
standard error of the mean over independent flow realizations**: the standard
deviation of the per-flow values over sqrt(number of flows).  Where a figure
shows a *paired* difference (two policies or two models on the same flows),
the per-flow value is the difference, so the bar is the standard error of the
mean difference.  The introduction states the convention once; every figure
with bars says so in its legend or title (:func:`label`).

Two quantities are not plain means over flows and need a stated method: a
**ratio of means**, such as the beta at which two policies tie
(:func:`lagpair.control.stats.ratio_stderr`, the delta method), and the
**hypervolume** of a set of means (:func:`lagpair.control.pareto.hypervolume_stderr`,
the spread over independent batches of flows).
"""
from __future__ import annotations

__all__ = ["CONVENTION", "LEGEND_TITLE", "label"]

CONVENTION = "error bars: \u00b11 standard error of the mean over independent flows"
LEGEND_TITLE = "bars: \u00b11 s.e. over flows"


def label(ax, paired: bool = False, text: str | None = None):
    """State the convention on ``ax``: as the title of its legend if it has one, else as a line under its title.

    ``paired`` says that the bars are those of paired differences on common flows;
    ``text`` replaces the standard wording where a figure's bars come from another
    stated method.  Call it after the legend is drawn.  Returns ``ax``.
    """
    if text is None:
        text = LEGEND_TITLE + (" (paired)" if paired else "")
    legend = ax.get_legend()
    if legend is not None:
        legend.set_title(text, prop={"size": 7})
    else:
        title = ax.get_title()
        ax.set_title(f"{title}\n({text})" if title else f"({text})", fontsize=ax.title.get_fontsize())
    return ax
