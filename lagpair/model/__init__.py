"""The physical model: the random flow, the two swimmers and what they see, do and earn.

``flow`` (the Ornstein-Uhlenbeck Fourier-mode flow), ``integrators`` (time
steppers), ``sampling`` (seeded blocks of flow realizations), ``actions`` (the
15 joint actions), ``states`` (the 16 states), ``rewards`` (r_lambda, r_E,
r_tot), ``params`` (the control parameters and the bundle the kernels take),
``linear`` (the exact tangent model of the pair) and ``pair`` (the
two-particle model).
"""

import lazy_loader as _lazy  # noqa: E402

# the modules load on first use (``lagpair.model.<module>``), so that importing the layer costs nothing
__getattr__, __dir__, _modules = _lazy.attach(
    __name__,
    submodules=[
        "actions", "flow", "integrators", "linear", "pair", "params", "rewards", "sampling", "states",
    ],
)
