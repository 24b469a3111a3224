"""Explorers: ipywidgets wrappers around the functions of :mod:`lagpair.plots`, and their kernel-free versions.

heuristics  tau and beta sliders over the 81 heuristics and their front (chapter 4)
learning    beta, tau and the observation model over learned policies, fronts and learning curves (chapter 7)
sets        what the explorers take: studies by tau, and sets of them by observation model
redraw      a burst of slider events draws once (used by both live explorers)
static      the same two explorers as self-contained HTML + script, for the built book (no kernel, offline)
"""

import lazy_loader as _lazy  # noqa: E402

# the modules load on first use (``lagpair.plots.widgets.<module>``), so that importing the layer costs nothing
__getattr__, __dir__, _modules = _lazy.attach(__name__, submodules=["heuristics", "learning", "redraw", "sets", "static"])
