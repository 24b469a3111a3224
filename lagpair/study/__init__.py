"""A MORL study as the paper runs it: configuration, learning runs, selection and test flows, the result file.

``config`` (the run configuration and its named scales), ``protocol`` (the
learning protocol of Sec. 3 as tasks), ``validation`` (learned policies and
the 81 heuristics scored on held-out selection and test flows), ``result``
(the study held as moments, and its file), ``reproduce`` (every study the book
loads), ``cluster`` (a task graph simulated on W workers) and ``bench`` (the
speed benchmark).
"""

import lazy_loader as _lazy  # noqa: E402

# the modules load on first use (``lagpair.study.<module>``), so that importing the layer costs nothing
__getattr__, __dir__, _modules = _lazy.attach(
    __name__,
    submodules=[
        "bench", "cluster", "config", "protocol", "reproduce", "result", "validation",
    ],
)
