"""lagpair: two active particles in a chaotic 2D flow learning to stay together cheaply.

A reproduction of Calascibetta, Biferale, Borra, Celani and Cencini, *Taming
Lagrangian Chaos with Multi-Objective Reinforcement Learning*, Eur. Phys. J. E
46, 9 (2023).  The names a first script needs are here::

    import lagpair as lp
    ev = lp.evaluate(lp.policies.naive()[None], lp.ControlParams(tau=0.3), n_flows=20_000, seed=1)

=====================  ===========================================================
``FlowParams``         the random flow's parameters (:mod:`lagpair.model.flow`)
``ControlParams``      tau, f, c, T_max, ... of the control problem (:mod:`lagpair.model.params`)
``policies``           naive, passive, the 81 heuristics as policy tables
``evaluate``           many policies on the same flows, with paired errors
``heuristic_study``    the 81 heuristics and their Pareto front at one tau
``learn``              tabular multi-objective Q-learning (Appendix A)
``lyapunov_estimate``  the flow's Lyapunov exponent with its error
``StudyConfig``        the run configuration of a MORL study
``run_study``          the paper's protocol (Sec. 3) at one tau
``Study``              a study's result, held as moments, and its file
``load_study``         a committed paper-scale study of the book
``register_envs``      the Gymnasium environments ``lagpair/Pair-v0``, ``lagpair/MOPair-v0``
=====================  ===========================================================

The package is in layers, each a subpackage; a layer imports only those below
it (:mod:`lagpair._runtime.layers` holds the table, ``tests/package/test_imports.py`` enforces it, and the
book's appendix "The package's architecture" draws it):

* ``model`` -- the flow, the swimmers' actions, states and rewards, the linear and two-particle dynamics;
* ``control`` -- policies, evaluation on common flows, Pareto tools, the learner;
* ``chaos`` -- the Lyapunov exponent and the tau -> 0 theory;
* ``study`` -- the protocol of Sec. 3: configuration, learning runs, held-out validation, the result file;
* ``analyses`` -- the book's analyses (mechanism, search, decision time, knowledge, claims, the results at a glance);
* ``envs`` -- Gymnasium environments;  ``plots``, ``widgets`` -- the book's figures and explorers;
* ``conventions`` -- every choice the paper leaves open, with its reason; ``_runtime`` -- private kernels and
  runtime (numba options, input checks, files, processes).

Names and subpackages load on first use (``lazy_loader``), so ``import lagpair``
is light and ``python -m lagpair --help`` answers without compiling anything.
"""

__version__ = "0.1.0"

import lazy_loader as _lazy  # noqa: E402

from lagpair._runtime.numba_cache import ensure_cache as _ensure_cache  # noqa: E402 - before numba loads

_ensure_cache()

__getattr__, __dir__, __all__ = _lazy.attach(
    __name__,
    submodules=["model", "control", "chaos", "study", "analyses", "envs", "plots", "extensions", "conventions"],
    submod_attrs={
        "model.flow": ["FlowParams"],
        "model.params": ["ControlParams"],
        "control": ["policies"],
        "control.heuristics": ["heuristic_study"],
        "extensions": ["learn", "evaluate"],
        "chaos.lyapunov": ["lyapunov_estimate"],
        "study.config": ["StudyConfig"],
        "study.protocol": ["run_study"],
        "study.result": ["Study"],
        "study.reproduce": ["load_study"],
        "envs": ["register_envs"],
    },
)
__all__ = [*__all__, "__version__"]
