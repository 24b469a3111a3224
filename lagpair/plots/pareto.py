"""Figures of chapters 4-5: Pareto dominance (Fig. 3), the 81 heuristics and their fronts (Figs. 6 left, 7), tau -> 0.

Every function takes results -- a :class:`lagpair.control.heuristics.HeuristicStudy`,
a dict {tau: HeuristicStudy}, a :class:`lagpair.chaos.theory.TimeBudget`, ... -- and
returns a matplotlib Figure whose title says which budget (flows, seed) made it.
Points are objective vectors, rows (<R_lambda>, <R_E>) as everywhere in the
package; they are drawn in the plane x = <R_E>, y = <R_lambda>.  Both are
maximized, so "better" is up and to the right.  The values behind chapter 5's efficiency
figure and table (:func:`efficiency_curves`, :func:`efficiency_table`) are computed here too.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from lagpair.analyses.tables import Table
from lagpair.control.pareto import nondominated
from lagpair.chaos.theory import beta_c, lambda_c_estimate, linear_law, swimming_efficiency
from lagpair._runtime.checks import check_finite, check_int, check_seed, fail
from lagpair.control.pareto import hypervolume_stderr
from lagpair.control.stats import ratio_stderr
from lagpair.plots import errorbars

__all__ = [
    "illustrative_points",
    "dominance_figure",
    "heuristics_figure",
    "R_tot_lines_figure",
    "fronts_by_tau_figure",
    "explorer_figure",
    "tau_dt_fit_figure",
    "time_budget_figure",
    "efficiency_figure",
    "efficiency_curves",
    "efficiency_table",
    "bending_figure",
    "hypervolume_figure",
    "hypervolume_table",
    "code_label",
]

COLOR_NAIVE, COLOR_PASSIVE, COLOR_BEST = "tab:red", "tab:blue", "tab:orange"
_TAU_COLORS = ("black", "tab:purple", "tab:green", "tab:orange", "tab:brown", "tab:pink", "tab:cyan", "tab:olive")
_TAU_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "h")


def code_label(code) -> str:
    """A heuristic code as a 4-digit string, e.g. (2, 2, 0, 0) -> '2200' (levels of sigma_par, contraction first)."""
    return "".join(str(int(v)) for v in code)


def _budget(study) -> str:
    return f"{study.n_flows:,} flows, seed {study.seed}, {study.model} model"


def _new_axes(ax, figsize=(5.5, 4.2)):
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, layout="constrained")
        return fig, ax
    return ax.figure, ax


def _plane_labels(ax):
    ax.set_xlabel(r"$\langle R_E\rangle$ (energy; larger = less swimming)")
    ax.set_ylabel(r"$\langle R_\lambda\rangle$ (separation; larger = slower)")


def _front_line(points, front, ax, **kw):
    """Join the ``front`` rows of ``points`` (R_lambda, R_E) in the (R_E, R_lambda) plane, by increasing R_E."""
    f = front[np.argsort(points[front, 1])]
    return ax.plot(points[f, 1], points[f, 0], **kw)


def _uncontrolled_exponent(study):
    """lambda = -<R_lambda>_passive on the study's flows (see lagpair.chaos.theory for the two lambdas)."""
    return -float(study.R_lambda[study.passive_index])


def _tau0_line(ax, study, x_range, **kw):
    p = study.params
    lam = _uncontrolled_exponent(study)
    x = np.linspace(*x_range, 2)
    kw = {"color": "black", "ls": "--", "lw": 1, **kw}
    ax.plot(x, linear_law(x, lam, p.f, p.lam_norm), **kw)


# ---------------------------------------------------------------------------
# Fig. 3: dominance and the front, on illustrative points
# ---------------------------------------------------------------------------

def illustrative_points(n: int = 40, seed: int = 0) -> np.ndarray:
    """``n`` made-up objective vectors (R_lambda, R_E) shaped like a heuristic cloud, for teaching Pareto dominance.

    R_E uniform on [-3, 0]; R_lambda below a bent frontier -1.4 + 0.9 (1 - e^R_E) by an
    exponential distance of mean 0.2.  Not a simulation.
    """
    n = check_int("n", n, 1)
    rng = np.random.default_rng(check_seed("seed", seed))
    R_E = -3.0 * rng.random(n)
    R_lambda = -1.4 + 0.9 * (1.0 - np.exp(R_E)) - rng.exponential(0.2, n)
    return np.column_stack([R_lambda, R_E])


def dominance_figure(points=None, seed: int = 0):
    """Paper Fig. 3: (a) A and B dominate C but not each other; (b) the front of a cloud of points.

    ``points``: objective vectors, rows (R_lambda, R_E) (default: :func:`illustrative_points`).
    """
    pts = illustrative_points(40, seed) if points is None else np.asarray(points, dtype=float)
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(10, 4.2), layout="constrained")
    # panel (a) is drawn in the plane (x, y) = (R_E, R_lambda)
    A, B, C = np.array([-2.0, -0.75]), np.array([-0.8, -1.15]), np.array([-2.3, -1.3])
    lo = np.array([-3.2, -1.7])
    for P, name, color in ((A, "A", "tab:green"), (B, "B", "tab:purple")):
        ax_a.fill_between([lo[0], P[0]], lo[1], P[1], color=color, alpha=0.15, lw=0)
        ax_a.plot(*P, "o", color=color, ms=9)
        ax_a.annotate(name, P, xytext=(6, 6), textcoords="offset points", fontsize=12)
    ax_a.plot(*C, "o", color="0.4", ms=9)
    ax_a.annotate("C", C, xytext=(6, 6), textcoords="offset points", fontsize=12)
    ax_a.annotate("", xy=(-0.3, -0.35), xytext=(-0.9, -0.35), arrowprops={"arrowstyle": "->"})
    ax_a.annotate("", xy=(-0.3, -0.35), xytext=(-0.3, -0.75), arrowprops={"arrowstyle": "->"})
    ax_a.text(-0.6, -0.3, "better", ha="center", va="bottom")
    ax_a.text(-1.5, -1.6, "shaded: the points A (green) or B (purple) dominate", ha="center", fontsize=8)
    ax_a.set(xlim=(lo[0], 0), ylim=(lo[1], -0.2), title="(a) A and B dominate C; A, B incomparable")
    _plane_labels(ax_a)
    front = nondominated(pts)
    dominated = np.setdiff1d(np.arange(len(pts)), front)
    ax_b.plot(pts[dominated, 1], pts[dominated, 0], "o", color="0.7", ms=6, label="dominated")
    _front_line(pts, front, ax_b, color="black", lw=1, ls="-", zorder=1)
    ax_b.plot(pts[front, 1], pts[front, 0], "o", color="black", ms=7, label="Pareto front (non-dominated)")
    ax_b.set(title=f"(b) the front of {len(pts)} illustrative points")
    ax_b.legend(loc="lower left", fontsize=8)
    _plane_labels(ax_b)
    return fig


# ---------------------------------------------------------------------------
# the 81 heuristics at one tau
# ---------------------------------------------------------------------------

def _draw_study(ax, study, *, errorbars=True, tau0_line=True, label_front=False, highlight=None):
    x, y = study.R_E, study.R_lambda
    front = study.front
    if errorbars:
        ax.errorbar(x, y, xerr=study.R_E_stderr, yerr=study.R_lambda_stderr, fmt="none",
                    ecolor="0.75", lw=0.8, zorder=1)
    ax.plot(x, y, "^", color="0.35", ms=5, label="81 heuristics", zorder=2)
    _front_line(study.points, front, ax, color="black", lw=1, zorder=2)
    ax.plot(x[front], y[front], "o", mfc="none", mec="black", ms=9, label="their Pareto front", zorder=3)
    n, p = study.naive_index, study.passive_index
    ax.plot(x[n], y[n], "s", color=COLOR_NAIVE, ms=9, label="naive (2222)", zorder=4)
    ax.plot(x[p], y[p], "p", color=COLOR_PASSIVE, ms=11, label="passive (0000)", zorder=4)
    if tau0_line:
        lo = min(x.min(), -2 * study.params.lam_norm)
        _tau0_line(ax, study, (lo - 0.1, 0.1), label=r"$\tau\to 0$ law, Eq. (linearity)")
    if label_front:
        for i in study.supported:
            ax.annotate(code_label(study.codes[i]), (x[i], y[i]), xytext=(6, 8), textcoords="offset points",
                        fontsize=7, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
                        zorder=6)
    if highlight is not None:
        ax.plot(x[highlight], y[highlight], "*", color=COLOR_BEST, ms=18, mec="black", zorder=5,
                label=f"best at this beta: {code_label(study.codes[highlight])}")
    _plane_labels(ax)


def heuristics_figure(study, ax=None, tau0_line: bool = True, label_front: bool = True):
    """The 81 heuristics in the (<R_E>, <R_lambda>) plane with error bars, their front and the baselines.

    The dashed line is the tau -> 0 law <R_lambda> = -lambda - (f/lam_norm) <R_E> with
    lambda = -<R_lambda>_passive measured on the same flows.  Codes of the
    supported front points (the best for some beta) are written next to them.
    """
    fig, ax = _new_axes(ax, (6.5, 4.8))
    _draw_study(ax, study, tau0_line=tau0_line, label_front=label_front)
    ax.set_title(f"81 heuristics at tau = {study.tau:g} ({_budget(study)})", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    errorbars.label(ax)
    return fig


def _draw_lines(ax, study, betas, beta=None, min_label_share: float = 0.0):
    lines = study.lines(betas)
    best = study.best_codes(betas)
    for i in range(lines.shape[0]):
        ax.plot(betas, lines[i], color="0.75", lw=0.7, zorder=1)
    ax.plot(betas, lines[study.naive_index], color=COLOR_NAIVE, lw=2, label="naive (2222)", zorder=3)
    ax.plot(betas, lines[study.passive_index], color=COLOR_PASSIVE, lw=2, label="passive (0000)", zorder=3)
    ax.plot(betas, lines[best, np.arange(betas.size)], color="black", lw=1.5, ls="--",
            label="best heuristic (upper envelope)", zorder=4)
    # name each heuristic that is the best over an interval of beta, at the middle of its interval;
    # intervals narrower than min_label_share of the range are left to the zoomed inset (labels would overlap)
    change = np.flatnonzero(np.diff(best)) + 1
    for lo, hi in zip(np.r_[0, change], np.r_[change, betas.size]):
        if hi - lo < min_label_share * betas.size:
            continue
        mid = (lo + hi - 1) // 2
        ax.annotate(code_label(study.codes[best[mid]]), (betas[mid], lines[best[mid], mid]), xytext=(0, 6),
                    textcoords="offset points", ha="center", fontsize=7,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8}, zorder=6)
    if beta is not None:
        ax.axvline(beta, color=COLOR_BEST, lw=1.5)
    ax.set_xlabel(r"$\beta$")
    ax.set_ylabel(r"$\langle R_{tot}\rangle = \langle R_\lambda\rangle + \beta\langle R_E\rangle$")
    ax.set_xlim(betas[0], betas[-1])
    envelope = lines[best, np.arange(betas.size)]
    ax.set_ylim(envelope.min() - 0.6, envelope.max() + 0.15)


def R_tot_lines_figure(study, betas=None, ax=None, beta: float | None = None, zoom: bool = True):
    """<R_tot> vs beta (Eq. totreward) for the 81 heuristics: 81 straight lines (paper Fig. 6, left).

    Each heuristic is a line of intercept <R_lambda> and slope <R_E>; the upper
    envelope (dashed) is the best heuristic for each beta, labelled by its code.
    With ``zoom``, an inset magnifies the range of beta where the best heuristic changes.
    """
    betas = np.linspace(0.0, 1.5, 301) if betas is None else np.asarray(betas, dtype=float)
    fig, ax = _new_axes(ax, (7, 4.8))
    best = study.best_codes(betas)
    change = np.flatnonzero(np.diff(best)) + 1
    zoomed = zoom and change.size >= 2
    _draw_lines(ax, study, betas, beta, min_label_share=0.12 if zoomed else 0.0)
    ax.set_title(f"<R_tot> vs beta, tau = {study.tau:g} ({_budget(study)})", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    if zoomed:
        lo, hi = betas[change[0]], betas[change[-1]]
        pad = 0.25 * (hi - lo) + 0.01
        fine = np.linspace(max(betas[0], lo - pad), min(betas[-1], hi + pad), 301)
        inset = ax.inset_axes([0.47, 0.5, 0.5, 0.46], zorder=10)
        _draw_lines(inset, study, fine, beta)
        env = study.lines(fine)[study.best_codes(fine), np.arange(fine.size)]
        inset.set_ylim(env.min() - 0.04, env.max() + 0.04)
        inset.set_xlabel("")
        inset.set_ylabel("")
        inset.tick_params(labelsize=7)
        ax.indicate_inset_zoom(inset, edgecolor="0.4")
    return fig


def fronts_by_tau_figure(studies: dict, ax=None, tau0_line: bool = True):
    """Paper Fig. 7: the 81 heuristics (small filled) and their front (empty, joined) for each tau.

    ``studies`` = {tau: HeuristicStudy}.  The dashed line is the tau -> 0 law with
    lambda = -<R_lambda>_passive (passive rewards do not depend on tau).
    """
    if not studies:
        raise ValueError("studies must hold at least one HeuristicStudy")
    fig, ax = _new_axes(ax, (7, 5))
    taus = sorted(studies)
    for k, tau in enumerate(taus):
        st = studies[tau]
        front = st.front
        color, marker = _TAU_COLORS[k % len(_TAU_COLORS)], _TAU_MARKERS[k % len(_TAU_MARKERS)]
        ax.plot(st.R_E, st.R_lambda, marker, color=color, ms=3, alpha=0.45, zorder=1)
        ax.errorbar(st.R_E[front], st.R_lambda[front], xerr=st.R_E_stderr[front], yerr=st.R_lambda_stderr[front],
                    fmt="none", ecolor=color, lw=0.7, alpha=0.8, zorder=2)
        _front_line(st.points, front, ax, color=color, lw=1, zorder=2)
        ax.plot(st.R_E[front], st.R_lambda[front], marker, mfc="white", mec=color, ms=7, zorder=3,
                label=f"tau = {tau:g} (front: {len(front)} of 81)")
    first = studies[taus[0]]
    if tau0_line:
        _tau0_line(ax, first, (-2 * first.params.lam_norm - 0.1, 0.1),
                   label=rf"$\tau\to 0$ law ($\lambda$ = {_uncontrolled_exponent(first):.3f})")
    _plane_labels(ax)
    budgets = {(s.n_flows, s.seed, s.model) for s in studies.values()}
    text = "; ".join(f"{n:,} flows, seed {s}, {m}" for n, s, m in sorted(budgets))
    ax.set_title(f"Heuristic fronts for several tau ({text})", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    errorbars.label(ax)
    return fig


def explorer_figure(study, beta: float, betas=None):
    """Two panels for one (tau, beta): the plane with the best heuristic and its iso-<R_tot> line; the 81 lines.

    Used by the static figure of chapter 4 and by :mod:`lagpair.plots.widgets.heuristics`.
    On the left the best heuristic maximizes <R_lambda> + beta <R_E>: it is where a
    line of slope -beta first touches the cloud from the upper right.
    """
    beta = check_finite("beta", beta)
    betas = np.linspace(0.0, 1.5, 151) if betas is None else np.asarray(betas, dtype=float)
    best = study.best(beta)
    mean, se = study.R_tot(beta)
    fig, (ax_p, ax_l) = plt.subplots(1, 2, figsize=(11, 4.4), layout="constrained")
    _draw_study(ax_p, study, errorbars=False, tau0_line=True, highlight=best)
    x = np.array([study.R_E.min() - 0.2, 0.1])
    ax_p.plot(x, mean[best] - beta * x, color=COLOR_BEST, lw=1.2, label=r"$\langle R_{tot}\rangle$ = const")
    pad = 0.1 * np.ptp(study.R_lambda)
    ax_p.set_ylim(study.R_lambda.min() - pad, study.R_lambda.max() + pad)
    ax_p.set_xlim(x[0], x[1])
    ax_p.legend(loc="lower left", fontsize=7)
    _draw_lines(ax_l, study, betas, beta)
    ax_l.plot(beta, mean[best], "*", color=COLOR_BEST, ms=14, mec="black", zorder=5)
    ax_l.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"tau = {study.tau:g}, beta = {beta:.2f}: best heuristic {code_label(study.codes[best])}, "
                 f"<R_tot> = {mean[best]:.3f} +- {se[best]:.3f}  ({_budget(study)})", fontsize=10)
    return fig


# ---------------------------------------------------------------------------
# chapter 5: the tau -> 0 line, the time budget, the efficiency of a frozen push
# ---------------------------------------------------------------------------

def tau_dt_fit_figure(study, fit, paired=None):
    """The 81 points at small tau with the fitted line (left) and the residuals from it (right).

    ``fit``: a :class:`lagpair.chaos.theory.LineFit` of <R_lambda> vs <R_E>.  Residual error
    bars are the stderrs of the paired differences R_lambda - R_lambda(passive) on the
    same flows (the common part of the noise moves all points together and only
    shifts the intercept).
    """
    R_E, R_l = study.R_E, study.R_lambda
    p = study.params
    fig, (ax, ax_r) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    ax.plot(R_E, R_l, "^", color="0.35", ms=5, label="81 heuristics")
    x = np.linspace(R_E.min() - 0.1, 0.05, 2)
    ax.plot(x, fit(x), color="tab:red", lw=1.2,
            label=f"fit: slope {fit.slope:.4f} +- {fit.slope_err:.4f}, intercept {fit.intercept:.3f} "
                  f"+- {fit.intercept_err:.3f}")
    # the law with lambda = lam_norm, the paper's value of the exponent
    ax.plot(x, linear_law(x, p.lam_norm, p.f, p.lam_norm), "k--", lw=1,
            label=f"slope -f/lam_norm = {-beta_c(p.f, p.lam_norm):.2f}, intercept -{p.lam_norm:g}")
    _plane_labels(ax)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(f"tau = {study.tau:g}: the heuristics on a line ({_budget(study)})", fontsize=10)
    pas = study.passive_index
    err = np.array([study.evaluation.paired_difference(i, pas, what="R_lambda")[1] for i in range(R_E.size)])
    resid = R_l - fit(R_E)
    ax_r.errorbar(R_E, resid, yerr=err, fmt="^", color="0.35", ms=4, ecolor="0.7", lw=0.8)
    ax_r.axhline(0, color="tab:red", lw=1)
    ax_r.set_xlabel(r"$\langle R_E\rangle$")
    ax_r.set_ylabel(r"residual $\langle R_\lambda\rangle$ - fit")
    ax_r.set_title("residuals from the fit", fontsize=10)
    errorbars.label(ax_r, paired=True)
    return fig


def time_budget_figure(budget, codes, lam: float, order=None):
    """Left: T_0, T_1, T_2 of each policy (stacked, sorted by <R_E>); right: lambda_c estimate vs measured.

    ``budget``: a :class:`lagpair.chaos.theory.TimeBudget` of the policies whose codes are
    ``codes``; ``lam``: the uncontrolled exponent used in the estimate.
    """
    p = budget.params
    T, _ = budget.mean_times()
    ev = budget.as_evaluation()
    R_l, R_l_se = ev.mean("R_lambda")
    R_E = ev.mean("R_E")[0]
    order = np.argsort(-R_E) if order is None else np.asarray(order)
    fig, (ax_t, ax_c) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    xs = np.arange(len(order))
    bottom = np.zeros(len(order))
    for k, color in enumerate(("0.8", "tab:cyan", "tab:red")):
        ax_t.bar(xs, T[order, k], bottom=bottom, color=color, width=1.0, label=f"$T_{k}$")
        bottom += T[order, k]
    ax_t.set(xlim=(-0.5, len(order) - 0.5), xlabel="heuristic, sorted by <R_E> (passive left, naive right)",
             ylabel="time (mean over flows)")
    ax_t.axhline(p.T_max, color="black", lw=0.8)
    ax_t.legend(loc="upper left", fontsize=8, ncols=3)
    ax_t.set_title(f"T_0 + T_1 + T_2 = T_max = {p.T_max:g} (tau = {p.tau:g}, {budget.n_flows:,} flows)",
                   fontsize=10)
    est = lambda_c_estimate(T[:, 1], T[:, 2], lam, p.f, p.T_max)
    ax_c.errorbar(est, -R_l, yerr=R_l_se, fmt="^", color="0.35", ms=4, ecolor="0.7")
    lim = np.array([min(est.min(), (-R_l).min()) - 0.05, max(est.max(), (-R_l).max()) + 0.05])
    ax_c.plot(lim, lim, "k--", lw=1, label="equality")
    ax_c.set(xlabel=r"estimate $\lambda - f(2T_2+T_1)/T_{max}$", ylabel=r"measured $\lambda_c = -\langle R_\lambda\rangle$")
    ax_c.legend(loc="upper left", fontsize=8)
    ax_c.set_title(f"lambda_c: estimate (lambda = {lam:.3f}) vs measurement", fontsize=10)
    errorbars.label(ax_c)
    return fig


def _heuristic_index(study, code) -> int:
    hit = np.flatnonzero((np.asarray(study.codes) == np.asarray(code)).all(axis=1))
    if hit.size == 0:
        fail("codes", "must be heuristic codes of the studies (4 integers in {0, 1, 2})", code)
    return int(hit[0])


def _check_sweep(sweep):
    if not isinstance(sweep, dict) or not sweep:
        fail("sweep", "must be a non-empty dict {tau: HeuristicStudy}", sweep)


def efficiency_curves(sweep: dict, codes: dict) -> dict:
    """{label: (eta (T,), stderr (T,))}: the swimming efficiency of each heuristic of ``codes`` {label: code}
    at every tau of ``sweep`` {tau: HeuristicStudy}, in increasing tau (chapter 5).

    eta is :func:`lagpair.chaos.theory.swimming_efficiency`, the gain over passive in <R_lambda> relative to
    the tau -> 0 law of Eq. (linearity_Rlambda_Re), paired on each study's flows; the input of
    :func:`efficiency_figure` with ``taus = sorted(sweep)``.
    """
    _check_sweep(sweep)
    out = {}
    for label, code in codes.items():
        vals = [swimming_efficiency(sweep[t].evaluation, _heuristic_index(sweep[t], code), sweep[t].passive_index)
                for t in sorted(sweep)]
        out[label] = (np.array([v[0] for v in vals]), np.array([v[1] for v in vals]))
    return out


def efficiency_table(sweep: dict, codes: dict, taus, n_flows: int, of: str = "the heuristics"):
    """The swimming efficiency eta +- its paired stderr of each heuristic of ``codes`` {label: code} (columns)
    at each tau of ``taus`` (rows, studies of ``sweep``), as a :class:`~lagpair.analyses.tables.Table` whose
    caption names ``of`` and the ``n_flows`` per tau (chapter 5)."""
    _check_sweep(sweep)
    n_flows = check_int("n_flows", n_flows, 1)
    rows = []
    for tau in taus:
        if tau not in sweep:
            fail("taus", f"must be taus of the sweep ({sorted(sweep)})", tau)
        s = sweep[tau]
        cells = [swimming_efficiency(s.evaluation, _heuristic_index(s, c), s.passive_index) for c in codes.values()]
        rows.append([f"{tau:g}", *(f"{e:.3f} ± {se:.3f}" for e, se in cells)])
    return Table(["$\\tau$", *codes], rows,
                 caption=f"swimming efficiency of {of} ({n_flows} flows per $\\tau$, paired ± 1 stderr)")


def efficiency_figure(taus, efficiencies: dict, lam: float, memory=None, n_flows: int | None = None):
    """How much of the tau -> 0 gain a push frozen for a time tau delivers, vs lambda * tau.

    ``efficiencies`` = {label: (eta array, stderr array)} over ``taus`` (from
    :func:`lagpair.chaos.theory.swimming_efficiency`); ``memory``: an optional
    :class:`lagpair.chaos.theory.DirectionMemory` whose first-order prediction is drawn,
    with its alignment and push curves in a second panel.
    """
    taus = np.asarray(taus, dtype=float)
    ncols = 2 if memory is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.5 * ncols, 4.2), layout="constrained", squeeze=False)
    ax = axes[0, 0]
    colors = (COLOR_NAIVE, "tab:green", "tab:purple", "tab:brown")
    for k, (label, (eta, se)) in enumerate(efficiencies.items()):
        ax.errorbar(lam * taus, eta, yerr=se, fmt=_TAU_MARKERS[k % len(_TAU_MARKERS)] + "-",
                    color=colors[k % len(colors)], ms=5, label=label)
    if memory is not None:
        grid = taus[lam * taus <= lam * memory.lags[-1] + 1e-12]
        ax.plot(lam * grid, [memory.predicted_efficiency(t) for t in grid], "k:", lw=1.5,
                label="push share along the separation (passive flows)")
    ax.axvline(1.0, color="0.5", lw=0.8)
    ax.set(xscale="log", ylim=(0, 1.05), xlabel=r"$\lambda\tau$",
           ylabel=r"$\eta$ = gain / ($\tau\to 0$ gain)")
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title("swimming efficiency vs decision time" + (f" ({n_flows:,} flows)" if n_flows else ""),
                 fontsize=10)
    errorbars.label(ax, paired=True)
    if memory is not None:
        ax2 = axes[0, 1]
        s = lam * memory.lags
        ax2.fill_between(s, memory.alignment - memory.alignment_err, memory.alignment + memory.alignment_err,
                         color="tab:green", alpha=0.3, lw=0)
        ax2.plot(s, memory.alignment, color="tab:green", label=r"$\langle n(t)\cdot n(t+s)\rangle$")
        ax2.plot(s, memory.push, color="black",
                 label=r"$\langle (|R(t)|/|R(t+s)|)\, n(t)\cdot n(t+s)\rangle$")
        ax2.plot(s, np.exp(-s), color="0.5", ls="--", lw=1, label=r"$e^{-\lambda s}$ (growth only, no turning)")
        ax2.axvline(1.0, color="0.5", lw=0.8)
        ax2.axhline(0.0, color="0.5", lw=0.5)
        ax2.set(xlabel=r"$\lambda s$", ylabel="memory")
        ax2.legend(loc="upper right", fontsize=8)
        ax2.set_title(f"memory of the separation direction ({memory.n_flows:,} passive flows)", fontsize=10)
        errorbars.label(ax2)
    return fig


def _beta_stars(st):
    """(beta*, its stderr, beta of naive = passive, its stderr) of one study; see :func:`bending_figure`."""
    ev = st.evaluation
    gain = ev.R_lambda - ev.R_lambda[st.passive_index]        # per flow, paired with passive
    swims = np.flatnonzero(st.R_E < 0)
    ratios = (st.R_lambda[swims] - st.R_lambda[st.passive_index]) / -st.R_E[swims]
    i = swims[int(np.argmax(ratios))]
    b_star, se_star = ratio_stderr(gain[i], -ev.R_E[i])
    n = st.naive_index
    b_naive, se_naive = ratio_stderr(gain[n], -ev.R_E[n])
    return b_star, se_star, b_naive, se_naive


def bending_figure(studies: dict):
    """How the front bends as tau grows: fronts in units of the tau -> 0 line (left), beta* vs lambda tau (right).

    Left: x = -<R_E> / (2 lam_norm), the share of the naive policy's energy;
    y = (<R_lambda> - <R_lambda>_passive) / (2 f), the gain in units of the naive
    gain at tau -> 0.  The tau -> 0 law is the diagonal y = x.  Error bars: +-1
    stderr of x and of the paired gain.  Right: beta* = max_i gain_i / (-<R_E>_i),
    the largest beta at which some swimming heuristic beats the passive one, and
    the beta at which naive and passive tie, each with the delta-method stderr of
    its ratio of means (:func:`lagpair.control.stats.ratio_stderr`; for beta*,
    that of the maximizing heuristic); both equal beta_c = f / lam_norm on the line.
    """
    if not studies:
        raise ValueError("studies must hold at least one HeuristicStudy")
    taus = sorted(studies)
    fig, (ax, ax_b) = plt.subplots(1, 2, figsize=(11, 4.4), layout="constrained")
    stars = []
    colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(taus)))
    for k, tau in enumerate(taus):
        st = studies[tau]
        p = st.params
        gain = st.R_lambda - st.R_lambda[st.passive_index]
        x = -st.R_E / (2 * p.lam_norm)
        y = gain / (2 * p.f)
        front = st.front[np.argsort(x[st.front])]
        x_se = st.R_E_stderr[front] / (2 * p.lam_norm)
        y_se = np.array([st.evaluation.paired_difference(i, st.passive_index, what="R_lambda")[1]
                         for i in front]) / (2 * p.f)
        color, marker = colors[k], _TAU_MARKERS[k % len(_TAU_MARKERS)]
        ax.errorbar(x[front], y[front], xerr=x_se, yerr=y_se, fmt=marker + "-", color=color, ms=4, lw=1,
                    mfc="white", elinewidth=0.7, label=f"tau = {tau:g}")
        stars.append(_beta_stars(st))
    ax.plot([0, 1], [0, 1], "k--", lw=1, label=r"$\tau\to 0$ law")
    ax.set(xlabel=r"energy share $-\langle R_E\rangle / (2\lambda_{norm})$",
           ylabel=r"gain $(\langle R_\lambda\rangle - \langle R_\lambda\rangle_{passive}) / (2f)$",
           xlim=(-0.02, 1.02), ylim=(-0.02, 1.05))
    ax.legend(loc="upper left", fontsize=7, ncols=2)
    errorbars.label(ax, paired=True)
    first = studies[taus[0]]
    flows = sorted({s.n_flows for s in studies.values()})
    ax.set_title(f"heuristic fronts in units of the tau -> 0 line ({' or '.join(f'{n:,}' for n in flows)} flows)",
                 fontsize=10)
    lam = _uncontrolled_exponent(first)
    lt = lam * np.asarray(taus)
    b_star, se_star, b_naive, se_naive = (np.array(v) for v in zip(*stars))
    ax_b.errorbar(lt, b_star, yerr=se_star, fmt="o-", color="black", ms=5, capsize=2,
                  label=r"$\beta^*$: best swimming heuristic = passive")
    ax_b.errorbar(lt, b_naive, yerr=se_naive, fmt="s-", color=COLOR_NAIVE, ms=4, capsize=2,
                  label="naive = passive")
    ax_b.axhline(beta_c(first.params.f, first.params.lam_norm), color="0.5", ls="--", lw=1,
                 label=r"$\beta_c = f/\lambda_{norm}$")
    ax_b.axvline(1.0, color="0.5", lw=0.8)
    ax_b.set(xscale="log", xlabel=rf"$\lambda\tau$ ($\lambda$ = {lam:.3f})", ylabel=r"$\beta$", ylim=(0, 0.6))
    ax_b.legend(loc="lower left", fontsize=8)
    errorbars.label(ax_b, paired=True)
    ax_b.set_title("above these beta, not swimming is best", fontsize=10)
    return fig


def hypervolume_table(studies: dict, reference, n_batches: int = 8) -> dict:
    """{tau: (hypervolume, stderr)} of the 81 heuristics of each study above ``reference`` = (R_lambda, R_E).

    The stderr is the spread over ``n_batches`` independent batches of the
    study's flows (:func:`lagpair.control.pareto.hypervolume_stderr`).
    """
    out = {}
    for tau in sorted(studies):
        ev = studies[tau].evaluation
        hv, se, _ = hypervolume_stderr(ev.R_lambda, ev.R_E, reference, n_batches)
        out[tau] = (hv, se)
    return out


def hypervolume_figure(studies: dict, reference, normalize: float | None = None, n_batches: int = 8):
    """Hypervolume of the 81 heuristics against tau, with +-1 stderr bars from independent batches of flows.

    ``reference`` = (R_lambda, R_E), the lower-left corner of Eq. (eq-ch4-hypervolume);
    ``normalize``: divide by this hypervolume (e.g. that of the tau -> 0 line).
    The stderr is that of :func:`hypervolume_table`.
    """
    table = hypervolume_table(studies, reference, n_batches)
    taus = np.array(sorted(table))
    hv, se = (np.array(v) for v in zip(*(table[t] for t in taus)))
    scale = 1.0 if normalize is None else float(normalize)
    fig, ax = plt.subplots(figsize=(5.5, 3.8), layout="constrained")
    ax.errorbar(taus, hv / scale, yerr=se / scale, fmt="o-", ms=5, capsize=3, color="black")
    flows = sorted({s.n_flows for s in studies.values()})
    ax.set(xscale="log", xlabel=r"$\tau$",
           ylabel="hypervolume" + ("" if normalize is None else r" / that of the $\tau\to 0$ line"))
    ax.set_title(f"81 heuristics, {' or '.join(f'{n:,}' for n in flows)} flows; reference "
                 f"({reference[1]:.2f}, {reference[0]:.3f})", fontsize=9)
    errorbars.label(ax, text=f"bars: \u00b11 s.e., from {n_batches} independent batches of flows")
    return fig
