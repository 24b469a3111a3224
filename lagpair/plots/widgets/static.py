"""Kernel-free explorers for the HTML book: sliders over data computed at build time, drawn in SVG by a small script.

:func:`static_heuristics_explorer` shows what :mod:`lagpair.plots.widgets.heuristics`
shows (the 81 heuristics, their front, the best heuristic at (tau, beta) with
its line of constant <R_tot>, the 81 lines <R_tot>(beta), the text line) and
:func:`static_learning_explorer` what :mod:`lagpair.plots.widgets.learning` shows
(the best learned policy's table, its point among learned policies and
heuristics, its learning curve).  Each returns a :class:`StaticExplorer`, which
a notebook displays as one self-contained ``text/html`` output: a ``<div>``,
the drawing script ``static.js`` (shipped inline, 21 kB) and the
numbers as JSON.  Nothing is loaded from the network and no kernel is needed,
so the sliders move in the built book, offline.

Hovering a point or a curve shows its values (a native SVG ``<title>``, set as
text): tau, beta, <R_lambda>, <R_E> and <R_tot> with their standard errors.
The standard error of <R_tot> = <R_lambda> + beta <R_E> at any beta of the
slider is computed by the script from three numbers per heuristic, the two
standard errors and the correlation rho of R_lambda and R_E over the flows
(:func:`_stderr_parts`): se(beta)^2 = se_lambda^2 + 2 beta rho se_lambda se_E
+ beta^2 se_E^2, the formula of ``stats.CoMoments.weighted``.

Why data and not pictures: a picture per slider position (8 tau x 151 beta
for chapter 4) would weigh tens of megabytes; the numbers of every position
weigh 0.24 MB (chapter 4: 8 tau x 151 beta) and 0.63 MB (chapter 7 at the paper's
shape: 6 tau x 12 beta, 100 runs), measured in tests/test_static_explorers.py.  Every number is computed here from the
studies; the script only scales and draws them.
"""
from __future__ import annotations

import hashlib
import html
import json
from importlib.resources import files

import numpy as np

from lagpair.model.actions import AGENT_DIRECTIONS
from lagpair.plots.learning import PAR_LEVELS, PERP_LEVELS, learned_front, running_mean, scale_text
from lagpair.plots.pareto import code_label
from lagpair.extensions.observations import counter_rotation, observation_label, table_cells
from lagpair.chaos.theory import linear_law
from lagpair._runtime.checks import fail
from lagpair.plots.widgets.heuristics import BETA_MAX, HeuristicsExplorer
from lagpair.plots.widgets.sets import by_tau, observation, study_sets

__all__ = ["StaticExplorer", "static_heuristics_explorer", "static_learning_explorer", "BETAS", "CURVE_POINTS"]

#: The beta positions of the static heuristics explorer: those of the live slider (0 to BETA_MAX by 0.01).
BETAS = tuple(round(0.01 * i, 2) for i in range(int(round(BETA_MAX / 0.01)) + 1))
#: Points kept of each learning curve (its running average is smooth on that scale; a page stays light).
CURVE_POINTS = 160
#: Digits kept of the plotted numbers: far below a pixel and below every standard error of the book.
_DIGITS = 6
#: The learning curve's running average, in episodes (that of :func:`lagpair.plots.learning.beta_panel_figure`).
_WINDOW = 1500


class StaticExplorer:
    """A kernel-free explorer: ``kind`` ("heuristics" or "learning") and ``data``, the numbers it draws.

    Displayed by a notebook as HTML (:meth:`_repr_html_`); :meth:`save` writes
    it as a standalone page; ``nbytes`` is the size of its HTML in bytes.
    """

    def __init__(self, kind: str, data: dict, first_text: str = ""):
        self.kind = kind
        self.data = data
        self.first_text = first_text

    def _repr_html_(self) -> str:
        return _html(self.kind, self.data, self.first_text)

    @property
    def nbytes(self) -> int:
        return len(self._repr_html_().encode())

    def save(self, path) -> None:
        """Write a standalone HTML page holding the explorer (for a browser, or to share)."""
        from pathlib import Path

        Path(path).write_text(f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>lagpair {self.kind} '
                              f'explorer</title></head><body>\n{self._repr_html_()}\n</body></html>\n')

    def __repr__(self) -> str:
        return f"<lagpair static {self.kind} explorer, {self.nbytes:,} bytes of HTML>"


def _script() -> str:
    return files(__package__).joinpath("static.js").read_text()


def _json(data) -> str:
    """JSON safe inside a <script>: no "<", ">" or "&" (a string holding "</script>" cannot end the script)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _html(kind, data, first_text) -> str:
    payload = _json(data)
    uid = "lagpair-" + hashlib.sha256(payload.encode()).hexdigest()[:12]
    return (f'<div class="lagpair-static" data-lagpair="{uid}" data-kind="{kind}" '
            f'style="font:13px sans-serif;max-width:1000px">'
            f'<div class="lp-controls"></div><div class="lp-text" style="margin:4px 0">{html.escape(first_text)}</div>'
            f'<div class="lp-figure"></div></div>\n'
            f'<script>{_script()}</script>\n'
            f'<script>window.lagpairStatic.mount("{uid}", "{kind}", {payload});</script>')


def _r(x):
    """Numbers rounded to :data:`_DIGITS` decimals, as (nested) lists of floats for JSON."""
    return np.round(np.asarray(x, dtype=float), _DIGITS).tolist()


def _stderr_parts(stderr, M2):
    """(se_lambda, se_E, rho) of each policy, for the script's stderr of <R_tot> at any beta (module docstring).

    ``stderr`` (P, 2): the standard errors of (<R_lambda>, <R_E>); ``M2`` (P, 2, 2): the centred sums of
    products over the flows.  rho is 0 where an objective does not vary (the passive pair's R_E = 0).
    """
    M2 = np.asarray(M2, dtype=float)
    scale = np.sqrt(M2[:, 0, 0] * M2[:, 1, 1])
    rho = np.divide(M2[:, 0, 1], scale, out=np.zeros(len(M2)), where=scale > 0)
    return {"se_lambda": _r(stderr[:, 0]), "se_E": _r(stderr[:, 1]), "rho": _r(np.clip(rho, -1.0, 1.0))}


# ---------------------------------------------------------------------------
# chapter 4: the 81 heuristics
# ---------------------------------------------------------------------------

def _heuristics_frame(explorer, tau, st, betas):
    """The numbers drawn at one tau: the plane and the lines panels, and per beta the best heuristic and text."""
    R_E, R_l = st.R_E, st.R_lambda
    p = st.params
    lam = -float(R_l[st.passive_index])
    line_x = [min(R_E.min(), -2 * p.lam_norm) - 0.1, 0.1]  # the tau -> 0 law as explorer_figure draws it
    pad = 0.1 * np.ptp(R_l)
    lines = st.lines(np.array(betas))
    best = st.best_codes(np.array(betas))
    envelope = lines[best, np.arange(len(betas))]
    change = np.flatnonzero(np.diff(best)) + 1
    labels = []
    for lo, hi in zip(np.r_[0, change], np.r_[change, len(betas)]):
        mid = (lo + hi - 1) // 2
        labels.append([int(best[mid]), betas[mid], float(envelope[mid])])
    front = st.front[np.argsort(R_E[st.front])]
    per_beta = []
    for beta, b in zip(betas, best):
        mean, se = st.R_tot(beta)
        per_beta.append([int(b), float(mean[b]), float(se[b]), explorer.describe(tau, beta)])
    ev = st.evaluation
    centred = np.stack([ev.R_lambda - ev.R_lambda.mean(axis=1, keepdims=True),
                        ev.R_E - ev.R_E.mean(axis=1, keepdims=True)], axis=1)  # (81, 2, V)
    M2 = np.einsum("pav,pbv->pab", centred, centred)
    return {
        "tau": tau, "R_E": _r(R_E), "R_lambda": _r(R_l), "front": front.tolist(),
        **_stderr_parts(np.column_stack([st.R_lambda_stderr, st.R_E_stderr]), M2),
        "supported": st.supported.tolist(),
        "law": [_r(line_x), _r(linear_law(np.array(line_x), lam, p.f, p.lam_norm))],
        "xlim": _r([R_E.min() - 0.2, 0.1]), "ylim": _r([R_l.min() - pad, R_l.max() + pad]),
        "lines_ylim": _r([envelope.min() - 0.6, envelope.max() + 0.15]),
        "envelope": _r(envelope), "labels": [[i, b, round(y, _DIGITS)] for i, b, y in labels],
        "best": [row[0] for row in per_beta], "mean": _r([row[1] for row in per_beta]),
        "stderr": _r([row[2] for row in per_beta]), "text": [row[3] for row in per_beta],
        "title": f"81 heuristics at tau = {tau:g} ({st.n_flows:,} flows, seed {st.seed}, {st.model} model)",
    }


def static_heuristics_explorer(studies: dict, betas=BETAS, beta: float = 0.3) -> StaticExplorer:
    """The kernel-free heuristics explorer of chapter 4: sliders over the taus of ``studies`` and over ``betas``.

    ``studies``: {tau: HeuristicStudy} (one HeuristicStudy is taken as a grid of one tau);
    ``betas``: the positions of the beta slider, increasing, in [0, BETA_MAX]; ``beta``:
    the starting one (the nearest of ``betas``); the tau slider starts at the tau nearest 0.3,
    as the live one.  The text line is that of the live explorer
    (:meth:`HeuristicsExplorer.describe`), shown as text, never parsed as HTML.
    Size (measured in tests/test_static_explorers.py): chapter 4's grid of 8 taus x 151
    betas is 237 kB of HTML (about 0.2 kB per position, the script included), whatever
    the number of flows.
    """
    from lagpair.control.heuristics import HeuristicStudy

    studies = by_tau("studies", studies, HeuristicStudy)
    betas = _check_betas(betas)
    explorer = HeuristicsExplorer(studies)
    taus = list(studies)
    data = {
        "taus": taus, "betas": betas, "codes": [code_label(c) for c in next(iter(studies.values())).codes],
        "naive": int(next(iter(studies.values())).naive_index),
        "passive": int(next(iter(studies.values())).passive_index),
        "start": [int(np.argmin(np.abs(np.array(taus) - 0.3))), int(np.argmin(np.abs(np.array(betas) - beta)))],
        "frames": [_heuristics_frame(explorer, tau, studies[tau], betas) for tau in taus],
    }
    t0, b0 = data["start"]
    return StaticExplorer("heuristics", data, data["frames"][t0]["text"][b0])


def _check_betas(betas) -> list:
    try:
        arr = np.asarray(betas, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if arr.ndim != 1 or arr.size < 2 or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0) \
            or arr[0] < 0 or arr[-1] > BETA_MAX:
        fail("betas", f"must be at least 2 increasing numbers in [0, {BETA_MAX:g}]", betas)
    return [float(b) for b in arr]


# ---------------------------------------------------------------------------
# chapter 7: learned policies
# ---------------------------------------------------------------------------

def _curve(study, b):
    """The learning curve of the best run at beta index b as beta_panel_figure draws it, thinned to CURVE_POINTS."""
    cb = study.curve_bin
    curves = study.curves[b].astype(float)
    ep = (np.arange(curves.shape[0]) + 0.5) * cb
    w = max(1, int(round(_WINDOW / cb)))
    centre = running_mean(ep, w)
    mean = running_mean(curves[:, 0], w)
    std = np.sqrt(np.maximum(running_mean(curves[:, 3] ** 2 + curves[:, 0] ** 2, w) - mean**2, 0.0))
    keep = np.unique(np.linspace(0, centre.size - 1, min(CURVE_POINTS, centre.size)).round().astype(int))
    return {"x": _r(centre[keep]), "mean": _r(mean[keep]), "std": _r(std[keep]), "window": w * cb}


def _learning_frame(tau, study, prefix=""):
    obs = study.config.observation
    per_beta = []
    for b, beta in enumerate(study.betas):
        best = study.best(b)
        per_beta.append({
            "beta": float(beta), "run": best["run"], "policy": best["policy"],
            "counter": counter_rotation(best["policy"], obs).tolist(),
            "point": _r([best["R_E"], best["R_lambda"], best["R_E_stderr"], best["R_lambda_stderr"]]),
            "R_tot": round(best["R_tot"], _DIGITS), "R_tot_stderr": round(best["R_tot_stderr"], _DIGITS),
            "curve": _curve(study, b),
            "text": (f"{prefix}tau = {tau:g}, beta = {beta:g}: best learned policy of run {best['run']}, "
                     f"<R_tot> = {best['R_tot']:.4f} +- {best['R_tot_stderr']:.4f} "
                     f"(<R_lambda> = {best['R_lambda']:.3f}, <R_E> = {best['R_E']:.3f})"),
        })
    front = learned_front(study)
    test = study.test
    return {"tau": tau, "heuristics": _r(test.heuristic_mean[:, ::-1]),
            "heuristics_stderr": _stderr_parts(test.heuristic_stderr, test.heuristic_M2),
            "learned": _r(test.mean.reshape(-1, 2)[:, ::-1]),
            # <R_tot> stderr of learned point k * B + b at its own beta b (for the hover values)
            "learned_stderr": _r(test.R_tot_stderr.reshape(-1)), "front": _r(front[:, ::-1]),
            "episodes": study.episodes, "scale": scale_text(study), "betas": per_beta}


def static_learning_explorer(studies, beta: float = 0.3) -> StaticExplorer:
    """The kernel-free explorer of chapter 7: sliders over tau (the keys of ``studies``) and the betas of each study.

    ``studies``: one :class:`~lagpair.study.result.Study`, {tau: Study}, or {label: {tau: Study}}
    (:func:`lagpair.plots.widgets.sets.study_sets`): sets of studies of one observation model each, chosen by
    an "observation" slider (the text line then starts with the set's label); the first set
    and its first tau are shown first, the beta slider at the beta nearest ``beta``.  For each
    (set, tau, beta): the best learned policy's table (green/orange: counter-rotation; a richer
    observation's states inside their paper states' cells, :func:`lagpair.extensions.observations.table_cells`,
    each cell's hover text its state, :func:`lagpair.extensions.observations.observation_label`, and action), its
    point with error bars and its line of constant <R_tot> among all learned policies, the 81
    heuristics and their joint front, and its learning curve (running average over 1500
    episodes, +- the std of single episodes), as :func:`lagpair.plots.learning.beta_panel_figure`.
    Points are (<R_E>, <R_lambda>), as drawn.  Size (measured in tests/test_static_explorers.py): 6 taus
    x 12 betas at the paper's 100 runs is 0.63 MB of HTML (about 8 kB per (tau, beta): the
    thinned curve, and 34 bytes per learned point, its two means and the stderr of its <R_tot>).
    """
    sets = study_sets(studies)
    multi = len(sets) > 1
    data_sets = []
    for label, group in sets.items():
        obs = observation(group)
        cells = table_cells(obs)
        data_sets.append({
            "label": label, "observation": obs, "taus": list(group), "cells": _r(cells),
            "states": [observation_label(obs, s) for s in range(len(cells))],
            "frames": [_learning_frame(tau, s, f"{label}: " if multi else "") for tau, s in group.items()]})
    first = data_sets[0]["frames"][0]
    b0 = int(np.argmin(np.abs(np.array([f["beta"] for f in first["betas"]]) - beta)))
    first_group = next(iter(sets.values()))
    data = {"sets": data_sets, "start": [0, 0, b0],
            "codes": [code_label(c) for c in next(iter(first_group.values())).heuristic_codes],
            "directions": AGENT_DIRECTIONS.tolist(), "par_levels": list(PAR_LEVELS),
            "perp_levels": list(PERP_LEVELS)}
    return StaticExplorer("learning", data, first["betas"][b0]["text"])
