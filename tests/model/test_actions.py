"""The 15 joint actions computed from the 25 pairs (paper Sec. 2.1, Fig. 1)."""
import itertools

import numpy as np
import pytest

from lagpair.model import actions as A
from lagpair.plots.control import action_kind


def _exchange(pair):
    # relabel the agents: agent 1 <-> agent 2, and n_par, n_perp change sign
    flip = {"passive": "passive", "+par": "-par", "-par": "+par", "+perp": "-perp", "-perp": "+perp"}
    return (flip[pair[1]], flip[pair[0]])


def _relative(pair):
    return np.subtract(A.SINGLE_ACTIONS[pair[1]], A.SINGLE_ACTIONS[pair[0]])


def test_five_single_actions():
    assert len(A.SINGLE_ACTIONS) == 5
    dirs = np.array(list(A.SINGLE_ACTIONS.values()))
    # passive plus the four unit directions +-n_par, +-n_perp
    assert sorted(map(tuple, dirs)) == sorted([(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)])


def test_fifteen_classes_partition_the_25_pairs():
    classes = A.joint_action_classes()
    assert len(classes) == 15 == A.N_ACTIONS == len(A.JOINT_ACTIONS)
    members = [p for cls in classes for p in cls]
    assert len(members) == 25
    assert set(members) == set(itertools.product(A.SINGLE_ACTIONS, repeat=2))
    sizes = sorted(len(cls) for cls in classes)
    assert sizes == [1] * 5 + [2] * 10  # 5 pairs are their own mirror image


def test_classes_are_exchange_orbits():
    for cls in A.joint_action_classes():
        for pair in cls:
            assert _exchange(pair) in cls
            assert _exchange(_exchange(pair)) == pair


def test_members_share_relative_motion_and_swimmer_count():
    for cls in A.joint_action_classes():
        rel = {tuple(_relative(p)) for p in cls}
        n_a = {sum(a != "passive" for a in p) for p in cls}
        assert len(rel) == 1 and len(n_a) == 1, cls


def test_relative_and_swimmers_tables():
    for a, pair in enumerate(A.JOINT_ACTIONS):
        np.testing.assert_array_equal(A.RELATIVE[a], _relative(pair))
        np.testing.assert_array_equal(A.RELATIVE[a], A.AGENT_DIRECTIONS[a, 1] - A.AGENT_DIRECTIONS[a, 0])
        assert A.SWIMMERS[a] == sum(x != "passive" for x in pair) == A.n_swimmers(a)
        np.testing.assert_array_equal(A.relative_direction(a), A.RELATIVE[a])
    # the 15 actions are distinct classes: no two share the same representative
    assert len(set(A.JOINT_ACTIONS)) == 15


def test_first_three_are_the_longitudinal_heuristic_actions():
    assert (A.PASSIVE, A.ONE_TOWARD, A.BOTH_TOWARD) == (0, 1, 2)
    np.testing.assert_array_equal(A.RELATIVE[:3], [[0, 0], [-1, 0], [-2, 0]])
    np.testing.assert_array_equal(A.SWIMMERS[:3], [0, 1, 2])
    assert A.JOINT_ACTIONS[0] == ("passive", "passive")
    assert A.JOINT_ACTIONS[2] == ("+par", "-par")  # the naive action: p_1 = n_par, p_2 = -n_par
    # one toward: agent 1 toward agent 2, equivalent to agent 2 toward agent 1 (the paper's example)
    assert A.JOINT_ACTIONS[1] == ("+par", "passive")
    assert ("passive", "-par") in next(c for c in A.joint_action_classes() if A.JOINT_ACTIONS[1] in c)


def test_rotating_actions_and_labels():
    kinds = [action_kind(a) for a in range(A.N_ACTIONS)]
    assert kinds[:3] == ["passive", "closer", "closer"]
    assert sum("ACW" in k for k in kinds) == sum(k.endswith("CW") and "ACW" not in k for k in kinds) == 4
    for a in range(A.N_ACTIONS):
        label = A.action_label(a)
        rel_perp = A.RELATIVE[a, 1]
        if a > 2 and rel_perp > 0:
            assert "(ACW)" in label
        if a > 2 and rel_perp < 0:
            assert "(CW)" in label


@pytest.mark.parametrize("a", range(15))
def test_exchange_symmetry_of_the_lab_frame_motion(a):
    # Relabelling the agents of a configuration must give the same physical motion:
    # member 2 of a class, in the relabelled frame (n -> -n), has the same lab-frame velocities.
    rng = np.random.default_rng(a)
    n = rng.normal(size=2)
    n /= np.linalg.norm(n)
    perp = np.array([-n[1], n[0]])
    cls = next(c for c in A.joint_action_classes() if A.JOINT_ACTIONS[a] in c)
    for pair in cls:
        d1, d2 = (np.array(A.SINGLE_ACTIONS[x]) for x in pair)
        U1, U2 = d1[0] * n + d1[1] * perp, d2[0] * n + d2[1] * perp
        e1, e2 = (np.array(A.SINGLE_ACTIONS[x]) for x in _exchange(pair))
        # after relabelling, agent 1' is the old agent 2, the frame is (-n, -perp)
        V1, V2 = -(e1[0] * n + e1[1] * perp), -(e2[0] * n + e2[1] * perp)
        np.testing.assert_allclose(V1, U2, atol=1e-15)
        np.testing.assert_allclose(V2, U1, atol=1e-15)
