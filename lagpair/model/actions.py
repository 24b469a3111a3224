"""The 5 single-agent actions, the 25 pairs and the 15 joint actions (paper Sec. 2.1, Fig. 1).

Each agent alpha chooses to be passive (F = 0) or to swim with F = f along
+n_par, -n_par, +n_perp or -n_perp, where n_par = (X_2 - X_1)/dX points from
agent 1 to agent 2 and n_perp is n_par turned by +90 degrees.

Exchanging the labels of the agents maps the pair (a_1, a_2) to
(flip(a_2), flip(a_1)), where ``flip`` swaps + and - (n_par and n_perp change
sign when the labels change).  The 25 pairs fall into 5 fixed points and 10
two-member classes: the 15 joint actions of the paper.  They are computed
here, not typed in; each joint action is represented by the member of its
class in which agent 1 acts (where there is one), and the
joint actions are ordered so that the three longitudinal actions used by the
81 heuristics come first: 0 passive, 1 one agent swims toward the other,
2 both swim toward each other (the naive action).
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "SINGLE_ACTIONS",
    "JOINT_ACTIONS",
    "N_ACTIONS",
    "PASSIVE",
    "ONE_TOWARD",
    "BOTH_TOWARD",
    "joint_action_classes",
    "relative_direction",
    "n_swimmers",
    "action_label",
]

#: Single-agent actions: name -> swimming direction in the (n_par, n_perp) basis.
SINGLE_ACTIONS = {
    "passive": (0.0, 0.0),
    "+par": (1.0, 0.0),
    "-par": (-1.0, 0.0),
    "+perp": (0.0, 1.0),
    "-perp": (0.0, -1.0),
}
_NAMES = list(SINGLE_ACTIONS)
_FLIP = {"passive": "passive", "+par": "-par", "-par": "+par", "+perp": "-perp", "-perp": "+perp"}


def _representative_key(pair):
    # the representative lets agent 1 act where possible: ("+par", "passive"), not ("passive", "-par")
    return (pair[0] == "passive", _NAMES.index(pair[0]), _NAMES.index(pair[1]))


def _exchange(pair):
    a1, a2 = pair
    return (_FLIP[a2], _FLIP[a1])


def joint_action_classes():
    """The 25 pairs grouped into classes under agent exchange, as a list of sorted tuples of pairs."""
    seen = set()
    classes = []
    for a1 in _NAMES:
        for a2 in _NAMES:
            pair = (a1, a2)
            if pair in seen:
                continue
            cls = tuple(sorted({pair, _exchange(pair)}, key=_representative_key))
            seen.update(cls)
            classes.append(cls)
    return classes


def _relative(pair):
    """Direction of U_2 - U_1 in units of f dX, in the (n_par, n_perp) basis."""
    p1 = np.array(SINGLE_ACTIONS[pair[0]])
    p2 = np.array(SINGLE_ACTIONS[pair[1]])
    return p2 - p1


def _swimmers(pair):
    return sum(a != "passive" for a in pair)


def _order_key(cls):
    rep = cls[0]
    rel = _relative(rep)
    # the longitudinal contracting actions first (passive, one toward, both toward), then the rest
    heuristic_rank = {(0.0, 0.0, 0): 0, (-1.0, 0.0, 1): 1, (-2.0, 0.0, 2): 2}
    rank = heuristic_rank.get((float(rel[0]), float(rel[1]), _swimmers(rep)), 3)
    return (rank, _swimmers(rep), abs(rel[1]) > 0, rel[0], rel[1], _representative_key(rep))


#: The 15 joint actions: tuple of representative pairs (a_1, a_2), in the documented order.
JOINT_ACTIONS = tuple(cls[0] for cls in sorted(joint_action_classes(), key=_order_key))
N_ACTIONS = len(JOINT_ACTIONS)
PASSIVE, ONE_TOWARD, BOTH_TOWARD = 0, 1, 2

#: (15, 2) array: U_2 - U_1 = f dX(t_j) (RELATIVE[a, 0] n_par + RELATIVE[a, 1] n_perp).
RELATIVE = np.array([_relative(p) for p in JOINT_ACTIONS])
#: (15,) array: number of swimming agents N_a of Eq. (rE).
SWIMMERS = np.array([_swimmers(p) for p in JOINT_ACTIONS], dtype=np.int64)


def relative_direction(action: int) -> np.ndarray:
    """U_2 - U_1 of joint action ``action`` in units of f dX, (n_par, n_perp) components."""
    return RELATIVE[action].copy()


def n_swimmers(action: int) -> int:
    """N_a of Eq. (rE) for joint action ``action``."""
    return int(SWIMMERS[action])


def action_label(action: int) -> str:
    """A short human label, e.g. 'passive', '1:+par 2:-par (both toward)'."""
    a1, a2 = JOINT_ACTIONS[action]
    names = {PASSIVE: " (passive)", ONE_TOWARD: " (one toward)", BOTH_TOWARD: " (both toward)"}
    rel = RELATIVE[action]
    kind = names.get(action, "")
    if not kind and rel[1] != 0:
        kind = " (ACW)" if rel[1] > 0 else " (CW)"
    return f"1:{a1} 2:{a2}{kind}"

#: (15, 2, 2) array: swimming direction of agent 1 and agent 2 (index 1) in the (n_par, n_perp) basis.
AGENT_DIRECTIONS = np.array([[SINGLE_ACTIONS[p[0]], SINGLE_ACTIONS[p[1]]] for p in JOINT_ACTIONS])
# the tables every kernel reads are read-only: a caller that writes into them (through a Model) gets an error,
# not silently wrong results in every later evaluation of the process
for _table in (RELATIVE, SWIMMERS, AGENT_DIRECTIONS):
    _table.flags.writeable = False
