"""The sums of products of :class:`lagpair.control.stats.CrossMoments`, by a tiled kernel in NumPy einsum's order.

C[p, q, a, b] = sum over draws v of dx[p, a, v] dy[q, b, v], the centred
co-moments of every policy with every heuristic (P x 81 x 2 x 2 per
validation chunk), is a matrix product.  ``np.einsum("pav,qbv->pqab")``
computes it one output at a time with a single dependent chain of additions,
which took a fifth of a paper validation task's time; a BLAS product would be
faster still but rounds differently with its thread count (and the numbers
must not depend on where a task runs).  This kernel gives einsum's bits, the
order of every addition kept, several outputs at once:

* einsum's inner loop (``sum_of_products_contig_contig_outstride0_two`` of
  NumPy 2, compiled for the x86-64-v2 baseline: SSE, two doubles a vector, no
  fused multiply-add) keeps two lane accumulators; per group of four vectors
  (eight draws i..i+7) lane l adds the products of draws i+6+l, i+4+l, i+2+l,
  i+l, in that order; the remaining draws go two at a time, zero-padded; the
  two lanes are added at the end (:func:`lane_orders` lists each lane's draws);
* NumPy's iterator hands the reduction over in buffers of 8,192 draws
  (``BUFFER``), each buffer's sum added to the output in turn.

An accumulator starts at +0.0 and so never holds -0.0: adding a padding
product 0 x 0 leaves it unchanged, which lets the kernel pad each lane to a
multiple of ``UNROLL``.  The oracle is ``np.einsum`` itself
(``tests/test_sumprod.py`` checks the bytes on shapes around every boundary).
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.jit import jit

__all__ = ["BUFFER", "lane_orders", "cross_products"]

#: NumPy's default iterator buffer (``np.getbufsize()``): the reduction's blocks.
BUFFER = 8192
#: Draws a lane adds per pass over an accumulator row (the kernel's four products b0..b3; padding is exact).
UNROLL = 4
#: Rows of dx (policy, component) whose accumulators stay in the first-level cache together.
TILE = 8


def lane_orders(n_draws: int) -> np.ndarray:
    """(2, m) int64: the draws that lane 0 and lane 1 of einsum's loop add, in order, -1 for padding.

    m is the number of vector steps rounded up to a multiple of ``UNROLL``.
    """
    lanes: tuple[list, list] = ([], [])
    i = 0
    while n_draws - i >= 8:
        for k in (6, 4, 2, 0):
            lanes[0].append(i + k)
            lanes[1].append(i + k + 1)
        i += 8
    while i < n_draws:
        lanes[0].append(i)
        lanes[1].append(i + 1 if i + 1 < n_draws else -1)
        i += 2
    m = -(-len(lanes[0]) // UNROLL) * UNROLL
    out = np.full((2, m), -1, dtype=np.int64)
    for lane in (0, 1):
        out[lane, :len(lanes[lane])] = lanes[lane]
    return out


@jit
def _products(A, B, order, out):
    """out[r, c] = the two lanes' sums over draws of A[r, v] B-row(v)[c], the lanes in ``order`` (2, m).

    A (R, V) the rows of dx; B (2, m, C) the rows of dy's transpose in each lane's order, zero at padding.
    Per row tile, each lane's accumulators (TILE, C) take UNROLL draws per pass, in order.
    """
    R = A.shape[0]
    C = B.shape[2]
    m = order.shape[1]
    acc = np.empty((2, TILE, C))
    for r0 in range(0, R, TILE):
        rows = min(TILE, R - r0)
        acc[:] = 0.0
        for lane in range(2):
            for k in range(0, m, UNROLL):
                b0, b1, b2, b3 = B[lane, k], B[lane, k + 1], B[lane, k + 2], B[lane, k + 3]
                v0, v1, v2, v3 = order[lane, k], order[lane, k + 1], order[lane, k + 2], order[lane, k + 3]
                for r in range(rows):
                    x0 = A[r0 + r, v0] if v0 >= 0 else 0.0
                    x1 = A[r0 + r, v1] if v1 >= 0 else 0.0
                    x2 = A[r0 + r, v2] if v2 >= 0 else 0.0
                    x3 = A[r0 + r, v3] if v3 >= 0 else 0.0
                    a = acc[lane, r]
                    for c in range(C):
                        a[c] = (((a[c] + x0 * b0[c]) + x1 * b1[c]) + x2 * b2[c]) + x3 * b3[c]
        for r in range(rows):
            for c in range(C):
                out[r0 + r, c] = acc[0, r, c] + acc[1, r, c]


def cross_products(dx, dy) -> np.ndarray:
    """(X, Y, d, d): sum over v of dx[p, a, v] dy[q, b, v], the bits of ``np.einsum("pav,qbv->pqab", dx, dy)``.

    ``dx`` (X, d, V), ``dy`` (Y, d, V): float64 draws (the last axis) of d-vectors.
    """
    dx = np.ascontiguousarray(dx, dtype=float)
    dy = np.ascontiguousarray(dy, dtype=float)
    X, d, V = dx.shape
    Y = dy.shape[0]
    out = np.zeros((X * d, Y * d))
    part = np.empty_like(out)
    for s in range(0, V, BUFFER):
        e = min(V, s + BUFFER)
        order = lane_orders(e - s)
        rows_y = np.concatenate([dy[..., s:e].reshape(Y * d, e - s).T, np.zeros((1, Y * d))])
        _products(np.ascontiguousarray(dx[..., s:e]).reshape(X * d, e - s), np.ascontiguousarray(rows_y[order]),
                  order, part)
        out += part
    return np.ascontiguousarray(out.reshape(X, d, Y, d).transpose(0, 2, 1, 3))
