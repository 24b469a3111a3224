"""ipywidgets explorer of MORL studies (chapter 7): a thin wrapper around :func:`lagpair.plots.learning.beta_panel_figure`.

Choose beta (and tau, when studies at several tau are given): the best learned
policy's table, its point among all learned policies and heuristics, and its
learning curve are redrawn from the precomputed :class:`~lagpair.study.Study`
objects -- no simulation happens in the widget.  A burst of slider events draws
once (:class:`lagpair.widgets.redraw.Redraw`; the box's ``redraw.count``).
"""
from __future__ import annotations

from ..plots.learning import beta_panel_figure
from ..study import Study
from .redraw import Redraw

__all__ = ["learning_explorer"]


def learning_explorer(studies):
    """An ipywidgets box: ``studies`` is one Study or a dict {tau: Study}."""
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    if isinstance(studies, Study):
        studies = {studies.tau: studies}
    if not studies or not all(isinstance(s, Study) for s in studies.values()):
        raise ValueError("studies must be a Study or a non-empty dict {tau: Study}")
    taus = sorted(studies)
    tau_w = widgets.Dropdown(options=taus, value=taus[0], description="tau", disabled=len(taus) == 1)
    first = studies[taus[0]]
    beta_w = widgets.SelectionSlider(options=[(f"{b:g}", i) for i, b in enumerate(first.betas)],
                                     value=0, description="beta", continuous_update=False)
    out = widgets.Output()

    def redraw(*_):
        # replace the Output widget's contents directly (no capture context): robust under nbclient too
        study = studies[tau_w.value]
        fig = beta_panel_figure(study, min(beta_w.value, study.betas.size - 1))
        out.outputs = ()
        out.append_display_data(fig)
        plt.close(fig)

    coalesced = Redraw(redraw)

    def new_tau(change):
        study = studies[change["new"]]
        beta_w.unobserve(coalesced, names="value")  # the new options reset the value: one draw, not two
        beta_w.options = [(f"{b:g}", i) for i, b in enumerate(study.betas)]
        beta_w.value = 0
        beta_w.observe(coalesced, names="value")
        coalesced()

    tau_w.observe(new_tau, names="value")
    beta_w.observe(coalesced, names="value")
    coalesced.now()
    box = widgets.VBox([widgets.HBox([tau_w, beta_w]), out])
    box.redraw = coalesced
    return box
