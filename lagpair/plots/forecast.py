"""Figures of the forecast reference: the gains over the best heuristic, against tau, of a pair
that knows the coming interval's flow and of given policies (:mod:`lagpair.analyses.forecast`)."""
from __future__ import annotations

import matplotlib.pyplot as plt

from lagpair.analyses.forecast import gains

__all__ = ["forecast_gains_figure"]


def forecast_gains_figure(forecasts, betas=(0.0, 0.3), labels=(), n_heuristics: int = 81, matched: bool = False,
                          lyapunov_time=None, figsize=None):
    """<R_tot> minus the best heuristic's against tau (log axis), one panel per beta: the forecast reference and
    each policy beyond the first ``n_heuristics`` of the :class:`~lagpair.analyses.forecast.Forecast` objects
    ``forecasts`` (one per tau, from :func:`lagpair.analyses.forecast.forecast_taus`), named by ``labels``.

    Error bars +- 1 paired standard error; the best heuristic (the zero line) is chosen on the same flows at
    each (tau, beta).  The forecast's beta is each panel's (``forecasts`` must hold every beta of ``betas``).
    ``matched``: the policies are one per beta of ``betas`` (e.g. the learned policy of each beta), and each
    panel shows only its own, labelled ``labels[0]``.
    """
    betas = tuple(betas)
    fig, axes = plt.subplots(1, len(betas), figsize=figsize or (4.2 * len(betas), 3.6), squeeze=False,
                             sharey=True)
    n = forecasts[0].n_flows
    for b, (ax, beta) in enumerate(zip(axes[0], betas)):
        g = gains(forecasts, beta, n_heuristics)
        ax.axhline(0.0, color="k", lw=1, label="best heuristic")
        ax.errorbar(g["taus"], g["forecast"], g["forecast_stderr"], marker="o", ms=4, capsize=2, color="C3",
                    label="forecast (one interval ahead)")
        P = g["policies"].shape[1] if g["policies"].ndim == 2 else 0
        for p in range(P):
            if matched and p != b:
                continue
            k = 0 if matched else p
            label = labels[k] if k < len(labels) else f"policy {p}"
            ax.errorbar(g["taus"], g["policies"][:, p], g["policies_stderr"][:, p], marker="s", ms=3, capsize=2,
                        color="C0" if matched else f"C{p}", label=label)
        if lyapunov_time is not None:
            ax.axvline(lyapunov_time, color="k", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_xticks(g["taus"], [f"{t:g}" for t in g["taus"]], fontsize=7)
        ax.minorticks_off()
        ax.set_xlabel(r"$\tau$")
        ax.set_title(rf"$\beta = {beta:g}$", fontsize=9)
    axes[0, 0].set_ylabel(r"$\langle R_{tot}\rangle - $ best heuristic")
    axes[0, -1].legend(fontsize=7)
    fig.suptitle(f"gain over the best heuristic on {n:,} test flows (paired stderr)", fontsize=9)
    fig.tight_layout()
    return fig
