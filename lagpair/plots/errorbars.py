"""The book's one error-bar convention, and the two estimators behind bars that no other module computes.

Every error bar and every shaded band in the figures of chapters 1-6 is **+-1
standard error of the mean over independent flow realizations**: the standard
deviation of the per-flow values over sqrt(number of flows).  Where a figure
shows a *paired* difference (two policies or two models on the same flows),
the per-flow value is the difference, so the bar is the standard error of the
mean difference.  The introduction states the convention once; every figure
with bars says so in its legend or title (:func:`label`).

Two quantities are not plain means over flows and need a stated method:

* a **ratio of means**, such as the beta at which two policies tie,
  (<R_lambda>_i - <R_lambda>_j) / (<R_E>_j - <R_E>_i): :func:`ratio_stderr`, the
  first-order (delta-method) standard error from the per-flow values;
* the **hypervolume** of a set of means (Eq. (eq-ch4-hypervolume) of chapter 4), a
  non-smooth function of all the means at once: :func:`hypervolume_stderr`,
  the spread over independent batches of flows.
"""
from __future__ import annotations

import numpy as np

from ..pareto import hypervolume_2d
from ..validation import check_int

__all__ = ["CONVENTION", "LEGEND_TITLE", "label", "ratio_stderr", "hypervolume_stderr"]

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


def ratio_stderr(numerator, denominator) -> tuple[float, float]:
    """(mean(numerator) / mean(denominator), its first-order standard error) from per-flow values.

    With r = <x> / <y> over N flows, the delta method gives
    stderr(r) = std(x - r y) / (sqrt(N) |<y>|), the error of the ratio of the
    two means as the flows fluctuate together (``numerator`` and
    ``denominator`` are 1-d arrays over the same flows).
    """
    x = np.asarray(numerator, dtype=float)
    y = np.asarray(denominator, dtype=float)
    if x.ndim != 1 or x.shape != y.shape or x.size < 2:
        raise ValueError("numerator and denominator must be 1-d arrays over the same >= 2 flows")
    my = y.mean()
    if my == 0.0:
        raise ValueError("denominator: its mean is zero, the ratio is undefined")
    r = x.mean() / my
    return float(r), float(np.std(x - r * y, ddof=1) / (np.sqrt(x.size) * abs(my)))


def hypervolume_stderr(R_lambda, R_E, reference, n_batches: int = 8) -> tuple[float, float, np.ndarray]:
    """Hypervolume of the mean points and its standard error from independent batches of flows.

    ``R_lambda``, ``R_E``: per-flow rewards (P policies, N flows), as in
    :class:`lagpair.evaluation.Evaluation`; ``reference`` = (R_lambda, R_E).
    Returns (hv, stderr, hv_batches): ``hv`` is the hypervolume of the P mean
    points over all N flows; the flows are split into ``n_batches`` consecutive
    groups of (nearly) equal size, the hypervolume is recomputed from each
    group's means, and stderr = std(hv_batches) / sqrt(n_batches): the spread of
    the estimate over independent samples of N / n_batches flows, scaled to N
    flows as for a mean.  It is a first-order error: the hypervolume of noisy
    means is biased (a front of noisy points sticks out a little), by an amount
    that shrinks with N; the batches, each smaller, carry more of it, so compare
    hv with the batch mean to see that the bias is small.
    """
    R_l = np.asarray(R_lambda, dtype=float)
    R_e = np.asarray(R_E, dtype=float)
    if R_l.ndim != 2 or R_l.shape != R_e.shape:
        raise ValueError("R_lambda and R_E must be arrays (policies, flows) of the same shape")
    n_batches = check_int("n_batches", n_batches, minimum=2)
    if R_l.shape[1] < 2 * n_batches:
        raise ValueError(f"n_batches: {n_batches} batches need at least {2 * n_batches} flows, got {R_l.shape[1]}")

    def hv(cols):
        return hypervolume_2d(np.column_stack([R_l[:, cols].mean(axis=1), R_e[:, cols].mean(axis=1)]), reference)

    groups = np.array_split(np.arange(R_l.shape[1]), n_batches)
    batches = np.array([hv(g) for g in groups])
    return float(hv(slice(None))), float(batches.std(ddof=1) / np.sqrt(n_batches)), batches
