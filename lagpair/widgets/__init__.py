"""ipywidgets explorers: thin wrappers around the functions of :mod:`lagpair.plots`.

heuristics  tau and beta sliders over the 81 heuristics and their front (chapter 4)
learning    beta (and tau) over learned policies, fronts and learning curves (chapter 7)
"""
