"""What the explorers are given: studies by tau, and for the learning explorers sets of them by observation model.

:func:`by_tau` checks a {tau: study} mapping (one study is a grid of one tau);
:func:`study_sets` the learning explorers' argument: one :class:`~lagpair.study.result.Study`,
{tau: Study}, or {label: {tau: Study}} -- sets that the explorer's "observation" control
chooses between, each of studies of one observation model (``conventions.OBSERVATION``;
chapter 7 offers the paper's grid beside chapter 10's richer observations).
"""
from __future__ import annotations

import numpy as np

from lagpair.study.result import Study
from lagpair._runtime.checks import fail

__all__ = ["by_tau", "study_sets", "observation"]


def by_tau(name, studies, cls):
    """{tau: study} sorted by tau, each study of class ``cls`` at its key's tau; ValueError naming ``name``."""
    if isinstance(studies, cls):
        return {float(studies.tau): studies}
    if not isinstance(studies, dict) or not studies or not all(isinstance(s, cls) for s in studies.values()):
        fail(name, f"must be a {cls.__name__} or a non-empty dict {{tau: {cls.__name__}}}", studies)
    for tau, s in studies.items():
        if not np.isclose(float(tau), s.tau, rtol=1e-12, atol=0.0):
            fail(name, f"must map each tau to a study at that tau (key {tau:g} holds tau = {s.tau:g})", tau)
    return {float(t): studies[t] for t in sorted(studies)}


def study_sets(studies) -> dict:
    """{label: {tau: Study}}: a Study or {tau: Study} is one set, labelled by its observation model;
    {label: {tau: Study}} keeps its labels and order.  Every set holds studies of one observation model."""
    if isinstance(studies, dict) and studies and all(isinstance(k, str) for k in studies):
        sets = {k: by_tau("studies", v, Study) for k, v in studies.items()}
    else:
        one = by_tau("studies", studies, Study)
        sets = {next(iter(one.values())).config.observation: one}
    for label, group in sets.items():
        seen = sorted({s.config.observation for s in group.values()})
        if len(seen) > 1:
            fail("studies", f"must hold one observation model per set (set {label!r} mixes {', '.join(seen)})",
                 label)
    return sets


def observation(group: dict) -> str:
    """The observation model of a set of :func:`study_sets`."""
    return next(iter(group.values())).config.observation
