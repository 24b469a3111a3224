"""Explorer of the 81 heuristics: sliders for tau and beta over :func:`lagpair.plots.pareto.explorer_figure`.

The tau slider takes the values of a grid.  Each tau is evaluated once (81
heuristics on the same flows) and cached, so moving the beta slider only
redraws, and returning to a tau already seen is immediate.  A burst of slider
events (keys held down) draws once (:class:`lagpair.plots.widgets.redraw.Redraw`);
the returned box's ``redraw.count`` says how many draws were made.  Pass the studies
already computed in the notebook (``studies={tau: HeuristicStudy}``) to start
with a full cache.
"""
from __future__ import annotations

import html

from lagpair.control.heuristics import FIG7_TAUS, heuristic_study
from lagpair.plots.pareto import code_label, explorer_figure
from lagpair._runtime.checks import check_finite, check_in_range, check_int, check_seed
from lagpair.plots.widgets.redraw import Redraw

__all__ = ["HeuristicsExplorer", "heuristics_explorer"]

#: The beta slider's range is [0, BETA_MAX]: a starting beta outside it is refused, not clamped by the slider.
BETA_MAX = 1.5


class HeuristicsExplorer:
    """Cache of heuristic studies per tau and the widget that shows them.

    ``taus``: the grid of the tau slider (default: the taus of ``studies``, else
    Fig. 7's); ``n_flows``, ``seed``: the budget of studies computed on demand.
    """

    def __init__(self, studies: dict | None = None, taus=None, n_flows: int = 1024, seed: int = 0,
                 beta: float = 0.3):
        self.cache = dict(studies or {})
        grid = taus if taus is not None else (sorted(self.cache) or FIG7_TAUS)
        self.taus = sorted(float(check_finite("taus", t)) for t in grid)
        self.n_flows = check_int("n_flows", n_flows, 2)
        self.seed = check_seed("seed", seed)
        self.beta = check_in_range("beta", beta, 0.0, BETA_MAX)

    def get(self, tau: float):
        """The study at ``tau``, computed (and cached) if needed."""
        tau = float(tau)
        if tau not in self.cache:
            self.cache[tau] = heuristic_study(tau, self.n_flows, self.seed)
        return self.cache[tau]

    def figure(self, tau: float, beta: float):
        return explorer_figure(self.get(tau), beta)

    def describe(self, tau: float, beta: float) -> str:
        """One line: the best heuristic at (tau, beta) with its <R_tot> and stderr."""
        st = self.get(tau)
        best = st.best(beta)
        mean, se = st.R_tot(beta)
        return (f"tau = {tau:g}, beta = {beta:.2f}: best heuristic {code_label(st.codes[best])} "
                f"(<R_tot> = {mean[best]:.3f} +- {se[best]:.3f}); front {len(st.front)} of 81 "
                f"({st.n_flows:,} flows, seed {st.seed})")

    def widget(self):
        """An ipywidgets VBox: tau slider (grid values), beta slider, a text line and the figure.

        The box's attribute ``redraw`` is the :class:`~lagpair.plots.widgets.redraw.Redraw` of its sliders.
        """
        import ipywidgets as widgets
        import matplotlib.pyplot as plt

        tau_slider = widgets.SelectionSlider(options=[(f"{t:g}", t) for t in self.taus],
                                             value=min(self.taus, key=lambda t: abs(t - 0.3)), description="tau",
                                             continuous_update=False)
        beta_slider = widgets.FloatSlider(value=self.beta, min=0.0, max=BETA_MAX, step=0.01, description="beta",
                                          continuous_update=False, readout_format=".2f")
        text = widgets.HTML()
        out = widgets.Output()

        def redraw(_=None):
            tau, beta = tau_slider.value, beta_slider.value
            if tau not in self.cache:
                text.value = _as_html(f"evaluating the 81 heuristics at tau = {tau:g} on {self.n_flows:,} flows ...")
            fig = self.figure(tau, beta)
            text.value = _as_html(self.describe(tau, beta))
            # set the Output's content directly: `with out: display(fig)` can stall a
            # non-interactive kernel (nbconvert, the book build) until the cell times out
            out.outputs = ()
            out.append_display_data(fig)
            plt.close(fig)

        coalesced = Redraw(redraw)
        tau_slider.observe(coalesced, names="value")
        beta_slider.observe(coalesced, names="value")
        coalesced.now()
        box = widgets.VBox([widgets.HBox([tau_slider, beta_slider]), text, out])
        box.redraw = coalesced
        return box


def _as_html(text: str) -> str:
    """``text`` for an HTML widget: "<R_tot>" would otherwise be read as a tag and vanish."""
    return html.escape(text)


def heuristics_explorer(studies: dict | None = None, taus=None, n_flows: int = 1024, seed: int = 0,
                        beta: float = 0.3):
    """The explorer widget (see :class:`HeuristicsExplorer`); ``studies`` pre-fill the cache."""
    return HeuristicsExplorer(studies, taus, n_flows, seed, beta).widget()

