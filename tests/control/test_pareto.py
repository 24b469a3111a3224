"""Pareto tools of lagpair.control.pareto against moocore (which minimizes: we negate) and the definition."""
import itertools

import moocore
import numpy as np
import pytest

from lagpair.control.pareto import dominates, hypervolume_2d, nondominated, supported


def _point_sets():
    rng = np.random.default_rng(20230)
    for trial in range(300):
        n = int(rng.integers(1, 60))
        if trial % 3 == 0:  # continuous: no ties
            yield rng.normal(size=(n, 2))
        elif trial % 3 == 1:  # small integer grid: many ties in x, in y, and exact duplicates
            yield rng.integers(0, 5, size=(n, 2)).astype(float)
        else:  # a continuous set with some rows copied
            pts = rng.normal(size=(n, 2))
            copies = rng.integers(0, n, size=n // 2 + 1)
            yield np.vstack([pts, pts[copies]])


def _brute_nondominated(pts):
    return np.array([i for i in range(len(pts)) if not any(dominates(q, pts[i]) for q in pts)], dtype=np.int64)


def test_dominance_definition():
    assert dominates([1, 1], [0, 1])
    assert dominates([1, 1], [0, 0])
    assert not dominates([1, 1], [1, 1])  # a copy does not dominate
    assert not dominates([1, 0], [0, 1])  # incomparable
    assert not dominates([0, 1], [1, 0])


def test_dominance_is_a_strict_partial_order():
    pts = np.random.default_rng(1).integers(0, 3, size=(12, 2))
    for a, b, c in itertools.product(pts, repeat=3):
        assert not (dominates(a, b) and dominates(b, a))  # antisymmetric
        if dominates(a, b) and dominates(b, c):
            assert dominates(a, c)  # transitive
    for a in pts:
        assert not dominates(a, a)  # irreflexive


@pytest.mark.parametrize("pts", list(itertools.islice(_point_sets(), 300)))
def test_nondominated_matches_moocore_and_definition(pts):
    ours = nondominated(pts)
    theirs = np.flatnonzero(moocore.is_nondominated(-pts, keep_weakly=True))
    np.testing.assert_array_equal(ours, theirs)
    np.testing.assert_array_equal(ours, _brute_nondominated(pts))
    # the same with moocore's own maximization switch
    np.testing.assert_array_equal(ours, np.flatnonzero(moocore.is_nondominated(pts, maximise=True, keep_weakly=True)))


def test_duplicates_of_front_points_are_all_kept():
    pts = np.array([[0.0, 1.0], [0.0, 1.0], [1.0, 0.0], [0.5, 0.5], [0.2, 0.2], [0.2, 0.2]])
    np.testing.assert_array_equal(nondominated(pts), [0, 1, 2, 3])


@pytest.mark.parametrize("pts", list(itertools.islice(_point_sets(), 150)))
def test_hypervolume_matches_moocore(pts):
    rng = np.random.default_rng(len(pts))
    # a reference below all points, and one in the middle of the cloud (some points add nothing)
    for ref in (pts.min(axis=0) - rng.random(2), np.median(pts, axis=0)):
        expected = moocore.hypervolume(-pts, ref=-ref)
        assert hypervolume_2d(pts, ref) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_hypervolume_simple_cases():
    assert hypervolume_2d([[1.0, 1.0]], [0.0, 0.0]) == 1.0
    assert hypervolume_2d([[1.0, 2.0], [2.0, 1.0]], [0.0, 0.0]) == 3.0
    assert hypervolume_2d([[-1.0, 2.0]], [0.0, 0.0]) == 0.0  # does not exceed the reference
    assert hypervolume_2d(np.empty((0, 2)), [0.0, 0.0]) == 0.0
    # dominated points add nothing
    assert hypervolume_2d([[1.0, 2.0], [2.0, 1.0], [0.5, 0.5]], [0.0, 0.0]) == 3.0


def test_supported_points_are_the_scalarization_optima():
    rng = np.random.default_rng(7)
    angles = np.linspace(1e-6, np.pi / 2 - 1e-6, 20001)
    weights = np.column_stack([np.cos(angles), np.sin(angles)])
    for _ in range(40):
        pts = rng.normal(size=(int(rng.integers(2, 30)), 2))
        best = set(np.argmax(pts @ weights.T, axis=0).tolist())
        sup = supported(pts)
        assert set(sup.tolist()) == best
        assert set(sup.tolist()) <= set(nondominated(pts).tolist())


def test_supported_on_a_dented_front():
    # (0.45, 0.45) is non-dominated but lies below the chord from (1, 0) to (0, 1)
    pts = np.array([[1.0, 0.0], [0.45, 0.45], [0.0, 1.0]])
    np.testing.assert_array_equal(nondominated(pts), [0, 1, 2])
    np.testing.assert_array_equal(supported(pts), [0, 2])


@pytest.mark.parametrize("bad", [np.zeros((3, 3)), np.zeros(4), [[0.0, np.nan]], [[np.inf, 0.0]], "ab"])
def test_bad_points_raise(bad):
    with pytest.raises(ValueError, match="points"):
        nondominated(bad)
    with pytest.raises(ValueError, match="points"):
        hypervolume_2d(bad, [0.0, 0.0])


def test_bad_reference_and_pair_raise():
    with pytest.raises(ValueError, match="reference"):
        hypervolume_2d([[1.0, 1.0]], [0.0])
    with pytest.raises(ValueError, match="reference"):
        hypervolume_2d([[1.0, 1.0]], [0.0, np.nan])
    with pytest.raises(ValueError, match="a must"):
        dominates([1.0, 2.0, 3.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="b must"):
        dominates([1.0, 2.0], [np.inf, 0.0])
