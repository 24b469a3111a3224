"""The cross co-moment kernel against its oracle, ``np.einsum("pav,qbv->pqab")``: the same bytes.

The kernel copies the order of einsum's additions (:mod:`lagpair._runtime.sumprod`); the
shapes below sit on each of that order's boundaries (a group of eight draws, a
vector of two, a buffer of 8,192), and the values include exact zeros of both
signs (a passive policy's R_E is 0 on every flow).  Should NumPy change its
loop, these tests fail and say so: the committed co-moments were made with it.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lagpair.control.stats import CrossMoments
from lagpair._runtime.sumprod import BUFFER, lane_orders, cross_products


def _einsum(dx, dy):
    return np.einsum("pav,qbv->pqab", dx, dy)


def _draws(rng, X, Y, V, zeros=True):
    dx = rng.standard_normal((X, 2, V)) * 10.0 ** rng.integers(-3, 4, (X, 2, 1))
    dy = rng.standard_normal((Y, 2, V))
    if zeros:
        dy[0, 1] = 0.0  # a heuristic that never swims
        dx[0, 0, ::3] = -0.0
    return dx, dy


@pytest.mark.parametrize("V", [1, 2, 3, 7, 8, 9, 15, 16, 17, 31, 33, 2047, 2048, 2049,
                               BUFFER - 1, BUFFER, BUFFER + 1, 2 * BUFFER + 9])
def test_kernel_gives_the_bytes_of_einsum_at_every_boundary_of_its_order(V):
    dx, dy = _draws(np.random.default_rng(V), 11, 7, V)
    assert cross_products(dx, dy).tobytes() == _einsum(dx, dy).tobytes()


@settings(max_examples=60, deadline=None)
@given(X=st.integers(0, 20), Y=st.integers(1, 9), d=st.integers(1, 3), V=st.integers(1, 300),
       seed=st.integers(0, 2**32 - 1))
def test_kernel_gives_the_bytes_of_einsum_on_any_shape(X, Y, d, V, seed):
    rng = np.random.default_rng(seed)
    dx = rng.standard_normal((X, d, V))
    dy = rng.standard_normal((Y, d, V))
    dy[rng.random((Y, d, V)) < 0.2] = 0.0
    got = cross_products(dx, dy)
    assert got.shape == (X, Y, d, d)
    assert got.tobytes() == _einsum(dx, dy).tobytes()


def test_the_cross_moments_of_a_validation_chunk_are_einsums_bytes():
    # the shapes of a paper-scale chunk: 1,281 policies, 81 heuristics, 2,048 flows
    x, y = _draws(np.random.default_rng(7), 1281, 81, 2048)
    mom = CrossMoments.from_data(x, y)
    dx, dy = x - x.mean(-1)[..., None], y - y.mean(-1)[..., None]
    assert mom.C.tobytes() == _einsum(dx, dy).tobytes()
    assert mom.C.flags.c_contiguous


def test_lane_orders_cover_every_draw_once_in_einsums_order():
    assert lane_orders(8).tolist() == [[6, 4, 2, 0], [7, 5, 3, 1]]  # one group of four vectors
    assert lane_orders(3).tolist() == [[0, 2, -1, -1], [1, -1, -1, -1]]  # two steps, zero-padded
    o = lane_orders(21)  # 16 in groups, then steps at 16, 18, 20 (the last half padded)
    assert o[0].tolist() == [6, 4, 2, 0, 14, 12, 10, 8, 16, 18, 20, -1]
    assert o[1].tolist() == [7, 5, 3, 1, 15, 13, 11, 9, 17, 19, -1, -1]
    for n in range(1, 40):
        seen = np.sort(lane_orders(n).ravel())
        assert seen[seen >= 0].tolist() == list(range(n))
