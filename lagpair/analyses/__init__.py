"""The book's analyses on top of the studies: mechanism, policy search, decision time, knowledge, claims.

``verdicts`` and ``headlines`` (answers with their errors), ``claims`` (the
paper's claims checked), ``mechanism`` (counter-rotation), ``search`` (local
search over policy tables; ``search_record``, its paper-scale run, stored),
``decision_time`` (where in tau learning pays),
``forecast`` (the one-interval clairvoyant reference), ``knowledge`` (what
richer observations add), ``sensitivity`` (the open choices),
``diagnostics`` (per-decision traces), ``tables`` (text tables) and
``results`` (every claim of the paper and finding of the book, with the
agreement of our intervals with the paper's values).
"""

import lazy_loader as _lazy  # noqa: E402

# the modules load on first use (``lagpair.analyses.<module>``), so that importing the layer costs nothing
__getattr__, __dir__, _modules = _lazy.attach(
    __name__,
    submodules=[
        "claims", "decision_time", "diagnostics", "estimates", "forecast", "headlines", "knowledge", "mechanism",
        "results", "search", "search_record", "sensitivity", "tables", "verdicts",
    ],
)
