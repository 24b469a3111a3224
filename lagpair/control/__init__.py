"""Control: policies, the heuristics, their evaluation on common flows, Pareto tools and the learner.

``policies`` (naive, passive, the 81 heuristics as tables), ``evaluation``
(many policies on the same flows), ``stats`` (means, paired standard errors,
streaming co-moments), ``pareto`` (dominance, fronts, hypervolume),
``heuristics`` (the 81 heuristics at one or several decision times) and
``learning`` (tabular multi-objective Q-learning, Appendix A).
"""

import lazy_loader as _lazy  # noqa: E402

# the modules load on first use (``lagpair.control.<module>``), so that importing the layer costs nothing
__getattr__, __dir__, _modules = _lazy.attach(
    __name__,
    submodules=[
        "evaluation", "heuristics", "learning", "pareto", "policies", "stats",
    ],
)
