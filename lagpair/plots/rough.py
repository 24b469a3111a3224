"""The rough flow's laws and its controlled pair's heuristics: the figures and numbers of chapter 11.

Every function reads the dict of :func:`lagpair.extensions.rough_study.load_rough_book_data` (re-exported
here as :func:`load`); nothing is computed but differences, their stderrs and ranks of stored means.
"""
from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW
from lagpair.extensions.rough_study import LAW_NAMES, load_rough_book_data

__all__ = ["load", "laws_table", "laws_figure", "front_figure", "growth_figure", "pipeline_numbers", "LAW_NAMES"]

load = load_rough_book_data

_LAW_LABELS = {"spectrum": ("E(k)", "$k$", "$E(k)$"), "s2": ("S2(r)", "$r$", "$S_2(r)$"),
               "fsle": ("FSLE", r"$\delta$", r"$\lambda(\delta)$"),
               "dispersion": ("<r^2(t)>", "$t$", r"$\langle r^2(t)\rangle$")}


def laws_table(data: dict) -> str:
    """A Markdown table: each law's fitted exponent with its error, the expected one, the fit's range."""
    rows = ["| law | exponent | expected | fit range | decades |", "|---|---|---|---|---|"]
    for name in LAW_NAMES:
        lo, hi = data[f"{name}_x_min"], data[f"{name}_x_max"]
        rows.append(f"| {_LAW_LABELS[name][0]} | {data[f'{name}_exponent']:.3f} +- {data[f'{name}_exponent_err']:.3f} "
                    f"| {data[f'{name}_expected']:.3f} | [{lo:.3g}, {hi:.3g}] | {math.log10(hi / lo):.2f} |")
    return "\n".join(rows)


def laws_figure(data: dict, figsize=(11, 7.5)):
    """Four log-log panels: the measured points with their errors, the fitted law over its range (solid) and
    the range's points filled; the FSLE panel also draws the exponential regime's plateau."""
    fig, axes = plt.subplots(2, 2, figsize=figsize)
    for ax, name in zip(axes.ravel(), LAW_NAMES):
        x, y, e, inside = (data[f"{name}_{k}"] for k in ("x", "y", "y_err", "fitted"))
        ax.errorbar(x[~inside], y[~inside], e[~inside], fmt="o", mfc="none", color="0.5", ms=4)
        ax.errorbar(x[inside], y[inside], e[inside], fmt="o", color="C0", ms=4)
        xs = np.geomspace(data[f"{name}_x_min"], data[f"{name}_x_max"], 20)
        slope = data[f"{name}_exponent"]
        ax.plot(xs, np.exp(data[f"{name}_intercept"]) * xs**slope, color="C3",
                label=f"slope {slope:.3f} $\\pm$ {data[f'{name}_exponent_err']:.3f} "
                      f"(expected {data[f'{name}_expected']:.3f})")
        if name == "fsle":
            lam, err = data["fsle_lyapunov"], data["fsle_lyapunov_err"]
            ax.axhspan(lam - err, lam + err, color="C2", alpha=0.3)
            ax.axhline(lam, color="C2", lw=1, label=f"Lyapunov exponent {lam:.0f} $\\pm$ {err:.0f}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        title, xl, yl = _LAW_LABELS[name]
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def front_figure(data: dict, protocols=("fixed", "proportional"), figsize=(11, 4.2)):
    """<R_lambda> against <R_E> of the 81 heuristics for each protocol, with their stderrs: the non-dominated
    ones joined, passive and naive marked."""
    fig, axes = plt.subplots(1, len(protocols), figsize=figsize)
    for ax, p in zip(np.atleast_1d(axes), protocols):
        ml, sl, me, se = (data[f"{p}_{k}"] for k in ("R_lambda", "R_lambda_err", "R_E", "R_E_err"))
        ax.errorbar(me, ml, sl, xerr=se, fmt=".", color="0.6", ms=4, lw=0.6, label="the 81 heuristics")
        front = data[f"{p}_front"]
        order = front[np.argsort(me[front])]
        ax.plot(me[order], ml[order], "-o", color="C0", ms=4, label="non-dominated")
        ax.plot(me[PASSIVE_ROW], ml[PASSIVE_ROW], "s", color="C2", label="passive")
        ax.plot(me[NAIVE_ROW], ml[NAIVE_ROW], "D", color="C3", label="naive")
        ax.set_xlabel(r"$\langle R_E\rangle$")
        ax.set_ylabel(r"$\langle R_\lambda\rangle$")
        ax.set_title(f"{p} protocol")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def growth_figure(data: dict, protocols=("fixed", "proportional"), figsize=(11, 3.8)):
    """Histograms of ln(r(T)/delta0) of every episode of passive, naive and the best heuristic at beta = 0."""
    fig, axes = plt.subplots(1, len(protocols), figsize=figsize)
    for ax, p in zip(np.atleast_1d(axes), protocols):
        g = data[f"{p}_log_growth"]
        bins = np.linspace(g.min(), g.max(), 25)
        for row, label, color in zip(g, ("passive", "naive", "best heuristic at beta = 0"), ("C2", "C3", "C0")):
            ax.hist(row, bins, histtype="step", color=color, lw=1.5,
                    label=f"{label}: mean {row.mean():.2f} $\\pm$ {row.std(ddof=1) / math.sqrt(row.size):.2f}")
        ax.set_xlabel(r"$\ln[r(T)/\delta_0]$")
        ax.set_ylabel("episodes")
        ax.set_title(f"{p} protocol")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def pipeline_numbers(data: dict, protocol: str) -> dict:
    """The numbers the chapter states for one protocol: naive minus passive in <R_lambda> and the best heuristic
    at beta = 0 minus naive, with the stderr of each difference (independent samples: the episodes of two
    policies share no flow but the first of each block); naive's rank among the 81 at beta = 0 (1 = best);
    the front's and the supported points' sizes, whether naive and passive are on the front; the share of
    passive's decisions at a strong level of sigma_par (|sigma_par| > c_r); naive's <R_E>; the share of passive's
    episodes that end above the inertial range (r(T) > 1/k_0)."""
    ml, sl = data[f"{protocol}_R_lambda"], data[f"{protocol}_R_lambda_err"]
    best = int(data[f"{protocol}_rows"][2])
    front = set(int(i) for i in data[f"{protocol}_front"])
    visits = data[f"{protocol}_visits"][0].reshape(4, 4)
    return {"naive_minus_passive": float(ml[NAIVE_ROW] - ml[PASSIVE_ROW]),
            "naive_minus_passive_se": float(math.hypot(sl[NAIVE_ROW], sl[PASSIVE_ROW])),
            "best_minus_naive": float(ml[best] - ml[NAIVE_ROW]),
            "best_minus_naive_se": float(math.hypot(sl[best], sl[NAIVE_ROW])),
            "best_code": "".join(str(int(v)) for v in data["codes"][best]),
            "naive_rank": int((ml > ml[NAIVE_ROW]).sum()) + 1,
            "front_size": len(front), "supported_size": int(data[f"{protocol}_supported"].size),
            "naive_on_front": NAIVE_ROW in front, "passive_on_front": PASSIVE_ROW in front,
            "strong_share": float((visits[0].sum() + visits[3].sum()) / visits.sum()),
            "growth_per_eddy_time": float(-ml[PASSIVE_ROW]) if protocol == "proportional" else None,
            "naive_R_E": float(data[f"{protocol}_R_E"][NAIVE_ROW]),
            "above_range_share": float(np.mean(data[f"{protocol}_log_growth"][0] > math.log(
                data["constants"]["r_max"] / data[f"{protocol}_delta0"]))),
            "episodes": int(data[f"{protocol}_episodes"]), "cut": int(data[f"{protocol}_cut"])}
