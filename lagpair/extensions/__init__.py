"""What the book adds to the paper's model: richer observation models and coarse coding, with their kernels.

observations  "fine", "vorticity", "prev_action", "change", "ahead": what each shows the agents (kernels and NumPy)
coding        coarse coding of Q(s, a) over two tilings for the richer observations
kernels       one compiled learner and evaluation per extension, added to the core's tables on import
rough         the rough flow: a synthetic Kolmogorov flow of many shells, the pair in its inertial range and
              the scaling laws measured on it (the step the paper's Conclusions name)

The core (``lagpair.model``, ``lagpair.control``, ``lagpair.chaos``) holds the paper's 16 states and its
table learner and never imports this layer.  :func:`learn` and :func:`evaluate` here are the core's drivers,
reached after this layer has added its kernels, so they take every ``ControlParams(observation=...)`` and
coding of ``conventions``; :func:`learn_taus` and :func:`evaluate_taus` also take decision times of several
observation models, one flow pass per model.
"""

from lagpair.control import evaluation as _evaluation
from lagpair.control import learning as _learning
from lagpair.control.evaluation import evaluate
from lagpair.control.learning import learn
from lagpair.extensions import kernels as _kernels  # noqa: F401 - adds the extensions' kernels to the core's tables
from lagpair.model.params import ControlParams

__all__ = ["learn", "learn_taus", "evaluate", "evaluate_taus"]


def _by_observation(params_list, run, *lists):
    """``run(params, *lists)`` once per observation model of ``params_list`` (in order of appearance), the
    results put back in the order of ``params_list``; ``lists`` (one entry per params) split alike."""
    params_list = list(params_list) if isinstance(params_list, (list, tuple)) else params_list
    groups = {}
    for t, p in enumerate(params_list if isinstance(params_list, list) else ()):
        groups.setdefault(getattr(p, "observation", None), []).append(t)
    if len(groups) <= 1 or any(not isinstance(x, (list, tuple)) or len(x) != len(params_list) for x in lists):
        return run(params_list, *lists)  # one model (or input the core refuses with its own message)
    out = [None] * len(params_list)
    for ts in groups.values():
        for t, r in zip(ts, run([params_list[t] for t in ts], *[[x[t] for t in ts] for x in lists])):
            out[t] = r
    return out


def learn_taus(betas, params_list, *args, **kwargs) -> list:
    """``control.learning.learn_taus`` for decision times of any observation models: one flow pass per model,
    result ``i`` bit for bit ``learn(betas, params_list[i], ...)``."""
    return _by_observation(params_list, lambda ps: _learning.learn_taus(betas, ps, *args, **kwargs))


def evaluate_taus(policies_list, params_list, *args, **kwargs) -> list:
    """``control.evaluation.evaluate_taus`` for decision times of any observation models: one flow pass per
    model, result ``t`` bit for bit ``evaluate(policies_list[t], params_list[t], ...)``.  With several models
    every table is checked first, so that a bad one is named by its place in ``policies_list``, not in its
    model's group."""
    if isinstance(params_list, (list, tuple)) and all(isinstance(p, ControlParams) for p in params_list) \
            and len({p.observation for p in params_list}) > 1:
        _evaluation.check_policies_list(policies_list, params_list)
    return _by_observation(params_list, lambda ps, pols: _evaluation.evaluate_taus(pols, ps, *args, **kwargs),
                           policies_list)
