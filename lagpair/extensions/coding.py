"""Coarse coding of Q(s, a) for the richer observation models (``conventions.CODING`` = "coarse").

Two tilings of different resolution (Sutton & Barto 2018, Sec. 9.5.3-9.5.4): Q(s, a) = W0(p(s), a) + W1(s, a),
p(s) the paper state of s (``extensions.observations.paper_state``).  The semi-gradient update of each weight
takes Appendix A's step of its own visit count, divided by the two tilings, with delta = target - Q(s, a):

.. math::  W_0(p, a) \\mathrel{+}= \\tfrac12\\,\\alpha(n(p, a))\\,\\delta, \\qquad
           W_1(s, a) \\mathrel{+}= \\tfrac12\\,\\alpha(n(s, a))\\,\\delta,

after which Q(c, a) = W0(p, a) + W1(c, a) for every state c of p.  Written as the ``tile`` and ``update``
functions of the core's learner (:func:`lagpair.control.learning.learn_flow_with`), whose ``coding`` argument
is a :class:`Tiling`, and once in plain NumPy (:func:`coarse_reference`).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lagpair._runtime.jit import jit_inline
from lagpair.model.actions import N_ACTIONS
from lagpair.model.states import N_STATES
from lagpair.extensions.observations import paper_state

__all__ = ["Tiling", "coarse_tile", "coarse_update", "coarse_state", "coarse_reference"]


class Tiling(NamedTuple):
    """What coarse coding keeps beside the learners' Q (the effective Q(s, a), kept up to date for every state).

    W0 (B, 16, 15) the weights of the paper states' tiling, W1 (B, S, 15) the richer states'; coarse_visits
    (B, 16, 15) the counts n(p, a); parent (S,) p(s); children (16, S / 16) the states of each paper state.
    """

    W0: np.ndarray
    W1: np.ndarray
    coarse_visits: np.ndarray
    parent: np.ndarray
    children: np.ndarray


@jit_inline
def coarse_tile(coding, s):
    """The rows of Q that an update in state s changes, named by one state: those of its paper state p(s)."""
    return coding.parent[s]


@jit_inline
def coarse_update(lr, coding, b, s, a, alpha, target):
    """The semi-gradient update of the two tilings (module docstring): ``alpha`` = alpha(n(s, a)), counted
    before this decision as the table's, alpha(n(p, a)) from ``lr.alpha_table``; then Q(c, a) = W0(p, a) +
    W1(c, a) for every state c of p."""
    p = coding.parent[s]
    alpha0 = lr.alpha_table[coding.coarse_visits[b, p, a]]
    coding.coarse_visits[b, p, a] += 1
    delta = target - lr.Q[b, s, a]
    coding.W0[b, p, a] += 0.5 * alpha0 * delta
    coding.W1[b, s, a] += 0.5 * alpha * delta
    for k in range(coding.children.shape[1]):
        c = coding.children[p, k]
        lr.Q[b, c, a] = coding.W0[b, p, a] + coding.W1[b, c, a]


def coarse_state(q0, observation: str) -> Tiling:
    """The :class:`Tiling` of B = len(q0) learners of ``observation``: W0 = Q0, W1 = 0, no visits."""
    q0 = np.asarray(q0, dtype=float)
    parent = paper_state(observation).astype(np.int64)
    children = np.stack([np.flatnonzero(parent == p) for p in range(N_STATES)]).astype(np.int64)
    return Tiling(np.repeat(q0[:, None, None], N_STATES, 1).repeat(N_ACTIONS, 2),
                  np.zeros((q0.size, parent.size, N_ACTIONS)), np.zeros((q0.size, N_STATES, N_ACTIONS), dtype=np.int64),
                  parent, children)


def coarse_reference(observation: str):
    """The plain-NumPy update of the two tilings for ``control.learning.learn_reference``'s ``update``:
    (q0, shape, rate) -> update(b, q, s, a, alpha, target), q = Q[b] changed in place."""
    parent = paper_state(observation)

    def make(q0, shape, rate):
        W0 = np.repeat(q0[:, None, None], N_STATES, 1).repeat(N_ACTIONS, 2)  # the 16-state tiling
        W1 = np.zeros(shape)  # and the richer states' refinement
        n0 = np.zeros(W0.shape, dtype=np.int64)

        def update(b, q, s, a, alpha, target):
            p = parent[s]
            alpha0 = rate(n0[b, p, a])
            n0[b, p, a] += 1
            delta = target - q[s, a]
            W0[b, p, a] += 0.5 * alpha0 * delta
            W1[b, s, a] += 0.5 * alpha * delta
            q[parent == p, a] = W0[b, p, a] + W1[b, parent == p, a]

        return update

    return make
