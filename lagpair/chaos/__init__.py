"""Lagrangian chaos: the Lyapunov exponent of the flow and the tau -> 0 theory of the controlled pair.

``lyapunov`` (tangent dynamics, tracer pairs, finite-time exponents) and
``theory`` (the linear frontier of Sec. 4.2).
"""

import lazy_loader as _lazy  # noqa: E402

# the modules load on first use (``lagpair.chaos.<module>``), so that importing the layer costs nothing
__getattr__, __dir__, _modules = _lazy.attach(__name__, submodules=["lyapunov", "theory"])
