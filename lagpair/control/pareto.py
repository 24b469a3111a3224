"""Pareto dominance, the non-dominated front and the 2-objective hypervolume (paper Sec. 3, Fig. 3).

Both objectives are MAXIMIZED, as in the paper.  In the package a point is an
objective vector, a row ``(R_lambda, R_E)`` (the order of the Gymnasium vector
reward [r_lambda, r_E]; both are <= 0 and larger is better), and figures draw
R_E on x and R_lambda on y.  The functions below do not depend on the order:
they work for any two objectives to maximize (the reference point of the
hypervolume is given in the same order as the points).

These are written by hand because chapter 4 teaches them; ``tests/test_pareto.py``
checks them against :mod:`moocore` (which minimizes: the tests negate).

Conventions
-----------
* ``a`` dominates ``b`` when ``a >= b`` in both objectives and ``a > b`` in at
  least one (the paper's "superior on at least one objective and at least equal
  on all others").
* Duplicates: an exact copy of a point does not dominate it, so every copy of a
  non-dominated point is kept by :func:`nondominated` (moocore's
  ``keep_weakly=True``).  Copies of a dominated point are all dropped.
* The hypervolume is the area of the set of points ``z`` with
  ``reference <= z <= p`` for some point ``p``; points that do not exceed the
  reference in both objectives add nothing.
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.checks import check_int

__all__ = ["dominates", "nondominated", "hypervolume_2d", "hypervolume_stderr", "hypervolume_stderr_of_means",
           "supported"]


def _check_points(points, name: str = "points") -> np.ndarray:
    """Return ``points`` as a float array (N, 2), N >= 0, all finite; else ValueError."""
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of shape (N, 2) of real numbers") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) (one row per point, two objectives), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def _check_point(point, name: str) -> np.ndarray:
    try:
        arr = np.asarray(point, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 2 real numbers") from None
    if arr.shape != (2,):
        raise ValueError(f"{name} must be one point of 2 objectives, shape (2,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr.tolist()}")
    return arr


def dominates(a, b) -> bool:
    """True if point ``a`` Pareto-dominates ``b`` (maximization): a >= b everywhere and a > b somewhere."""
    a = _check_point(a, "a")
    b = _check_point(b, "b")
    return bool(np.all(a >= b) and np.any(a > b))


def nondominated(points) -> np.ndarray:
    """Sorted indices of the non-dominated rows of ``points`` (N, 2), both objectives maximized.

    Dimension sweep, O(N log N): visit the points by decreasing first
    objective; a point survives if its second objective beats everything seen
    at a strictly larger first objective and is the largest among the points
    that share its first objective.  Exact copies of a surviving point all
    survive (see the module's conventions on duplicates).
    """
    arr = _check_points(points)
    n = arr.shape[0]
    if n == 0:
        return np.empty(0, dtype=np.int64)
    x, y = arr[:, 0], arr[:, 1]
    order = np.lexsort((-y, -x))  # x descending, then y descending
    keep = np.zeros(n, dtype=bool)
    best_y = -np.inf  # largest y among points with a strictly larger x
    start = 0
    while start < n:
        stop = start
        while stop < n and x[order[stop]] == x[order[start]]:
            stop += 1
        group = order[start:stop]
        top = y[group[0]]  # the largest y of this x (sorted y descending)
        if top > best_y:
            keep[group[y[group] == top]] = True
            best_y = top
        start = stop
    return np.flatnonzero(keep)


def hypervolume_2d(points, reference) -> float:
    """Area dominated by ``points`` (N, 2) and bounded below by ``reference`` (2,), both objectives maximized.

    Sweep over the non-dominated points by decreasing first objective: each
    adds the strip between its first objective and the next one's, of height
    its second objective minus the reference's.
    """
    arr = _check_points(points)
    ref = _check_point(reference, "reference")
    arr = arr[np.all(arr > ref, axis=1)]
    if arr.shape[0] == 0:
        return 0.0
    front = arr[nondominated(arr)]
    front = front[np.argsort(-front[:, 0], kind="stable")]  # x descending, so y ascending on a front
    xs = np.append(front[:, 0], ref[0])
    area = 0.0
    for i in range(front.shape[0]):
        area += (xs[i] - xs[i + 1]) * (front[i, 1] - ref[1])
    return float(area)


def supported(points) -> np.ndarray:
    """Sorted indices of the points that maximize ``w . p`` for some weights w > 0 (the convex part of the front).

    These are the only points a scalarization ``R_lambda + beta R_E`` with
    0 < beta < inf can select; a non-dominated point inside a non-convex dent of
    the front is never the best for any beta.  Computed as the non-dominated
    vertices of the upper-right convex hull (copies of a vertex are all kept;
    points in the interior of a hull edge are not returned).
    """
    arr = _check_points(points)
    front = nondominated(arr)
    if front.size == 0:
        return front
    # distinct front points by decreasing x (so increasing y); keep the hull vertices
    uniq, inverse = np.unique(arr[front], axis=0, return_inverse=True)
    order = np.argsort(-uniq[:, 0])
    hull = []
    for i in order:
        while len(hull) >= 2:
            (x1, y1), (x2, y2) = uniq[hull[-2]], uniq[hull[-1]]
            x3, y3 = uniq[i]
            # keep the middle point only if it lies strictly outside the chord from the first to the third
            cross = (x2 - x1) * (y3 - y1) - (y2 - y1) * (x3 - x1)
            if cross > 0:
                break
            hull.pop()
        hull.append(i)
    on_hull = np.isin(inverse.ravel(), hull)
    return np.sort(front[on_hull])


def hypervolume_stderr(R_lambda, R_E, reference, n_batches: int = 8) -> tuple[float, float, np.ndarray]:
    """Hypervolume of the mean points and its standard error from independent batches of flows.

    ``R_lambda``, ``R_E``: per-flow rewards (P policies, N flows), as in
    :class:`lagpair.control.evaluation.Evaluation`; ``reference`` = (R_lambda, R_E).
    Returns (hv, stderr, hv_batches) of :func:`hypervolume_stderr_of_means`, the
    flows split into ``n_batches`` consecutive groups of (nearly) equal size.
    """
    R_l = np.asarray(R_lambda, dtype=float)
    R_e = np.asarray(R_E, dtype=float)
    if R_l.ndim != 2 or R_l.shape != R_e.shape:
        raise ValueError("R_lambda and R_E must be arrays (policies, flows) of the same shape")
    n_batches = check_int("n_batches", n_batches, minimum=2)
    if R_l.shape[1] < 2 * n_batches:
        raise ValueError(f"n_batches: {n_batches} batches need at least {2 * n_batches} flows, got {R_l.shape[1]}")

    def means(cols):
        return np.column_stack([R_l[:, cols].mean(axis=1), R_e[:, cols].mean(axis=1)])

    groups = np.array_split(np.arange(R_l.shape[1]), n_batches)
    return hypervolume_stderr_of_means(means(slice(None)), np.stack([means(g) for g in groups]), reference)


def hypervolume_stderr_of_means(means, batch_means, reference) -> tuple[float, float, np.ndarray]:
    """Hypervolume of mean points and its standard error from their means on independent batches of flows.

    ``means`` (P, 2): the (R_lambda, R_E) means of P policies over all N
    flows; ``batch_means`` (K, P, 2): their means over each of K >= 2
    independent batches of the flows (of nearly equal size); ``reference`` =
    (R_lambda, R_E).  Returns (hv, stderr, hv_batches): ``hv`` is the
    hypervolume of ``means``, ``hv_batches`` (K,) that of each batch's means,
    and stderr = std(hv_batches) / sqrt(K): the spread of the estimate over
    independent samples of N / K flows, scaled to N flows as for a mean.  It
    is a first-order error: the hypervolume of noisy means is biased (a front
    of noisy points sticks out a little), by an amount that shrinks with N; the
    batches, each smaller, carry more of it, so compare hv with the batch mean
    to see that the bias is small.
    """
    full = _check_points(means, "means")
    try:
        batches = np.asarray(batch_means, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("batch_means must be an array (K, P, 2) of real numbers") from None
    if batches.ndim != 3 or batches.shape[1:] != full.shape or batches.shape[0] < 2:
        raise ValueError(f"batch_means must have shape (K, {full.shape[0]}, 2) with K >= 2 batches (the means' "
                         f"policies on each batch), got {batches.shape}")
    hv_batches = np.array([hypervolume_2d(b, reference) for b in batches])
    stderr = float(hv_batches.std(ddof=1) / np.sqrt(batches.shape[0]))
    return hypervolume_2d(full, reference), stderr, hv_batches
