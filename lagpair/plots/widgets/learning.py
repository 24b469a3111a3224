"""ipywidgets explorer of MORL studies (chapter 7): a thin wrapper around :func:`lagpair.plots.learning.beta_panel_figure`.

Choose beta (and tau, when studies at several tau are given, and the observation
model, when sets of studies of several are given, :func:`lagpair.plots.widgets.sets.study_sets`):
the best learned policy's table, its point among all learned policies and heuristics,
and its learning curve are redrawn from the precomputed :class:`~lagpair.study.result.Study`
objects -- no simulation happens in the widget.  A burst of slider events draws
once (:class:`lagpair.plots.widgets.redraw.Redraw`; the box's ``redraw.count``).
"""
from __future__ import annotations

from lagpair.plots.learning import beta_panel_figure
from lagpair.plots.widgets.redraw import Redraw
from lagpair.plots.widgets.sets import study_sets

__all__ = ["learning_explorer"]


def _beta_options(study):
    return [(f"{b:g}", i) for i, b in enumerate(study.betas)]


def learning_explorer(studies):
    """An ipywidgets box: ``studies`` is one Study, {tau: Study} or {label: {tau: Study}} (sets of studies of one
    observation model each; an "observation" dropdown chooses the set)."""
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    sets = study_sets(studies)
    labels = list(sets)
    obs_w = widgets.Dropdown(options=labels, value=labels[0], description="observation",
                             disabled=len(labels) == 1)
    taus = list(sets[labels[0]])
    tau_w = widgets.Dropdown(options=taus, value=taus[0], description="tau", disabled=len(taus) == 1)
    beta_w = widgets.SelectionSlider(options=_beta_options(sets[labels[0]][taus[0]]), value=0,
                                     description="beta", continuous_update=False)
    out = widgets.Output()

    def redraw(*_):
        # replace the Output widget's contents directly (no capture context): robust under nbclient too
        study = sets[obs_w.value][tau_w.value]
        fig = beta_panel_figure(study, min(beta_w.value, study.betas.size - 1))
        out.outputs = ()
        out.append_display_data(fig)
        plt.close(fig)

    coalesced = Redraw(redraw)

    def set_quietly(widget, handler, **values):
        """New options/value for a control without the draws they would trigger: the caller draws once."""
        widget.unobserve(handler, names="value")
        for key, value in values.items():
            setattr(widget, key, value)
        widget.observe(handler, names="value")

    def new_beta_options():  # the same beta index where the new study has it (as the static explorer)
        study = sets[obs_w.value][tau_w.value]
        keep = min(beta_w.value, study.betas.size - 1)
        set_quietly(beta_w, coalesced, options=_beta_options(study), value=keep)

    def new_tau(_):
        new_beta_options()
        coalesced()

    def new_observation(change):
        group = sets[change["new"]]
        set_quietly(tau_w, new_tau, options=list(group),
                    value=tau_w.value if tau_w.value in group else next(iter(group)))
        tau_w.disabled = len(group) == 1
        new_beta_options()
        coalesced()

    obs_w.observe(new_observation, names="value")
    tau_w.observe(new_tau, names="value")
    beta_w.observe(coalesced, names="value")
    coalesced.now()
    controls = [obs_w, tau_w, beta_w] if len(labels) > 1 else [tau_w, beta_w]
    box = widgets.VBox([widgets.HBox(controls), out])
    box.redraw = coalesced
    return box
