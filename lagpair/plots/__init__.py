"""Figures of the book, one module per topic; each function takes results and returns a matplotlib Figure.

flow      the random flow and Lagrangian chaos (chapters 1-2)
control   agents, actions, states and the two models (chapter 3)
pareto    Pareto dominance, the 81 heuristics and their fronts (chapters 4-5)
learning  Q-learning curves, learned policies and the MORL results (chapters 6-7)
forecast  the one-interval clairvoyant reference against the learned policies (chapter 10)
mechanism counter-rotation over the 16 states and the alignment it buys (chapter 7)
search    local search from the learned policies and what it changes (chapter 8)
scaling   the reproduction's task graph simulated on a cluster (appendix A2)
architecture  the package's layers, drawn from its own source (appendix A3)
widgets   the explorers: ipywidgets wrappers around these functions, and their kernel-free versions
"""

import lazy_loader as _lazy  # noqa: E402

# the modules load on first use (``lagpair.plots.<module>``), so that importing the layer costs nothing
__getattr__, __dir__, _modules = _lazy.attach(
    __name__,
    submodules=[
        "architecture", "control", "decision_time", "errorbars", "flow", "forecast", "knowledge", "learning", "mechanism",
        "pareto", "scaling", "search", "widgets",
    ],
)
