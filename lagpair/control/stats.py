r"""Statistics, written once: mean and standard error, paired differences, streaming co-moments, line fits.

Every figure of the package that is a mean over independent draws (flow
realizations, samples) carries the standard error

.. math:: \mathrm{se} = \frac{s}{\sqrt n}, \qquad s^2 = \frac{1}{n-1}\sum_i (x_i - \bar x)^2,

(NaN when n < 2).  Differences between policies evaluated on the same flows
(common random numbers) are *paired*: the standard error of the per-flow
difference, which is much smaller than the two errors combined.

:class:`CoMoments` and :class:`CrossMoments` keep the count, the means and the
centred sums of products of vector observations (e.g. x = (R_lambda, R_E) per
flow), so that the mean and the standard error of any linear combination --
<R_tot> = <R_lambda> + beta <R_E> at any beta, Eq. (totreward), and any paired
difference -- follow from one pass over the data without storing it.  Chunks
of draws are combined exactly with the pairwise update of Chan, Golub and
LeVeque (1979), which keeps the round-off of a variance at the level of the
variance itself.

The line fits (weighted least squares and the delete-a-group jackknife) serve
the tau -> 0 line of Sec. 4.2 (:mod:`lagpair.chaos.theory`, chapter 5).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair._runtime.sumprod import cross_products
from lagpair._runtime.checks import check_int

__all__ = [
    "mean_stderr",
    "paired_difference",
    "CoMoments",
    "CrossMoments",
    "LineFit",
    "fit_line",
    "fit_line_flows",
    "jackknife_stderr",
    "ratio_stderr",
]


# ---------------------------------------------------------------------------
# mean and standard error
# ---------------------------------------------------------------------------

def _sample_axis(x, axis: int) -> int:
    x = np.asarray(x)
    if x.ndim == 0:
        raise ValueError("x must be an array of observations, got a scalar")
    if not -x.ndim <= axis < x.ndim:
        raise ValueError(f"axis must be in [{-x.ndim}, {x.ndim - 1}] for an array of {x.ndim} dimensions, got {axis}")
    n = x.shape[axis]
    if n < 1:
        raise ValueError("x must hold at least one observation along axis")
    return n


def mean_stderr(x, axis: int = -1):
    """(mean, stderr) of the observations along ``axis``: stderr = sample std (ddof = 1) / sqrt(n), NaN if n < 2.

    Python floats for a 1-d ``x`` (so that JSON, glue and f-strings see plain
    numbers), arrays of the other axes' shape otherwise.
    """
    x = np.asarray(x)
    n = _sample_axis(x, axis)
    mean = x.mean(axis=axis)
    if n > 1:
        se = x.std(axis=axis, ddof=1) / np.sqrt(n)
    else:
        se = np.full(np.shape(mean), np.nan)[()]
    if np.ndim(mean) == 0:
        return float(mean), float(se)
    return mean, se


def paired_difference(x, y, axis: int = -1):
    """(mean, stderr) of the per-draw difference x - y along ``axis`` (paired on common random numbers)."""
    x, y = np.asarray(x), np.asarray(y)
    if x.shape != y.shape:
        raise ValueError(f"x and y must be observations on the same draws, of the same shape; got {x.shape}, {y.shape}")
    return mean_stderr(x - y, axis)


# ---------------------------------------------------------------------------
# streaming co-moments
# ---------------------------------------------------------------------------

def _centred(x):
    x = np.asarray(x, dtype=float)
    if x.ndim < 2:
        raise ValueError(f"x must have shape (..., d, n): n draws of a d-vector, got shape {x.shape}")
    if x.shape[-1] < 1:
        raise ValueError("x must hold at least one draw (last axis)")
    mean = x.mean(-1)
    return mean, x - mean[..., None]


@dataclass(frozen=True)
class CoMoments:
    """Count, mean and centred co-moment sum of n draws of a d-vector x, for a batch of independent streams.

    n : number of draws; mean (..., d); M2 (..., d, d) = sum over draws of
    (x - mean)(x - mean)^T.  The leading axes (...) index streams (e.g. policies)
    observed on the same draws.  :meth:`combine` gives the moments of the union
    of two disjoint sets of draws, exactly (Chan et al.'s pairwise update).
    """

    n: int
    mean: np.ndarray
    M2: np.ndarray

    @classmethod
    def from_data(cls, x) -> "CoMoments":
        """The moments of ``x`` (..., d, n): n draws (last axis) of a d-vector for each stream (...)."""
        mean, dx = _centred(x)
        return cls(dx.shape[-1], mean, np.einsum("...av,...bv->...ab", dx, dx))

    def combine(self, other: "CoMoments") -> "CoMoments":
        """The moments of the union of two disjoint sets of draws (same streams)."""
        n = self.n + other.n
        delta = other.mean - self.mean
        k = self.n * other.n / n
        return type(self)(n, self.mean + delta * (other.n / n),
                          self.M2 + other.M2 + k * delta[..., :, None] * delta[..., None, :])

    def covariance(self, ddof: int = 1) -> np.ndarray:
        """The sample covariance matrix M2 / (n - ddof), (..., d, d)."""
        return self.M2 / (self.n - ddof)

    def mean_stderr(self):
        """(mean, stderr) of each component, (..., d) each (see :func:`mean_stderr`)."""
        if self.n < 2:
            return self.mean, np.full(self.mean.shape, np.nan)
        var = np.maximum(np.einsum("...aa->...a", self.M2), 0.0) / (self.n - 1)
        return self.mean, np.sqrt(var / self.n)

    def weighted(self, w):
        """(mean, stderr) of the combination w . x (w of shape (d,)), (...) each.

        E.g. w = (1, beta) on x = (R_lambda, R_E) gives <R_tot> of Eq. (totreward).
        """
        w = np.asarray(w, dtype=float)
        if self.n < 2:
            return self.mean @ w, np.full(self.mean.shape[:-1], np.nan)
        var = np.maximum(np.einsum("...ab,a,b->...", self.M2, w, w), 0.0) / (self.n - 1)
        return self.mean @ w, np.sqrt(var / self.n)


@dataclass(frozen=True)
class CrossMoments:
    """Co-moments of two batches of streams observed on the same n draws: x_p (d-vectors, p < X) and y_q (q < Y).

    x, y : the :class:`CoMoments` of each batch (means (X, d) and (Y, d));
    C (X, Y, d, d) = sum over draws of (x_p - mean x_p)(y_q - mean y_q)^T.
    Enough for the paired difference w . x_p - w . y_q of every pair (p, q)
    (:meth:`difference`) without the X x Y per-draw differences.
    """

    x: CoMoments
    y: CoMoments
    C: np.ndarray

    @property
    def n(self) -> int:
        return self.x.n

    @classmethod
    def from_data(cls, x, y) -> "CrossMoments":
        """The moments of ``x`` (X, d, n) and ``y`` (Y, d, n), the same n draws (last axis) for both."""
        mx, dx = _centred(x)
        my, dy = _centred(y)
        if dx.ndim != 3 or dy.ndim != 3 or dx.shape[1:] != dy.shape[1:]:
            raise ValueError(f"x and y must have shapes (X, d, n) and (Y, d, n), got {dx.shape}, {dy.shape}")
        V = dx.shape[-1]
        # einsum's order of additions, not BLAS: a BLAS product's rounding depends on its thread count, which
        # differs in worker processes (joblib caps it), and the numbers must not depend on n_jobs
        C = cross_products(dx, dy)
        return cls(CoMoments(V, mx, np.einsum("pav,pbv->pab", dx, dx)),
                   CoMoments(V, my, np.einsum("qav,qbv->qab", dy, dy)), C)

    def combine(self, other: "CrossMoments") -> "CrossMoments":
        """The moments of the union of two disjoint sets of draws (Chan et al.'s update, cross term included)."""
        n = self.n + other.n
        dx = other.x.mean - self.x.mean
        dy = other.y.mean - self.y.mean
        k = self.n * other.n / n
        return type(self)(self.x.combine(other.x), self.y.combine(other.y),
                          self.C + other.C + k * dx[:, None, :, None] * dy[None, :, None, :])

    def difference(self, w):
        """(mean, stderr) of the paired difference w_p . x_p - w_p . y_q for every (p, q), (X, Y) each.

        ``w`` (X, d): the weights of each x-stream, applied to both sides.
        """
        w = np.asarray(w, dtype=float)
        mean = np.einsum("pa,pa->p", self.x.mean, w)[:, None] - np.einsum("qa,pa->pq", self.y.mean, w)
        if self.n < 2:
            return mean, np.full(mean.shape, np.nan)
        vp = np.einsum("pab,pa,pb->p", self.x.M2, w, w)
        vq = np.einsum("qab,pa,pb->pq", self.y.M2, w, w)
        vpq = np.einsum("pqab,pa,pb->pq", self.C, w, w)
        var = np.maximum(vp[:, None] + vq - 2.0 * vpq, 0.0) / (self.n - 1)
        return mean, np.sqrt(var / self.n)


# ---------------------------------------------------------------------------
# line fits
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class LineFit:
    """y = slope * x + intercept, with standard errors and the method that gave them.

    method "wls": weighted least squares with the points taken as independent
    (closed form; errors from the sigma_i as given, not rescaled by chi2);
    method "jackknife": the same estimator, errors from deleting groups of flows
    (valid when the points are correlated, as on common random numbers).
    chi2 is the weighted sum of squared residuals, dof = n_points - 2.
    """

    slope: float
    intercept: float
    slope_err: float
    intercept_err: float
    chi2: float
    dof: int
    method: str

    def __call__(self, x):
        return self.slope * np.asarray(x) + self.intercept


def _wls(x, y, sigma):
    """Closed-form weighted least squares (exact, unlike an iterative optimizer): slope, intercept, cov, chi2."""
    w = 1.0 / sigma**2
    S, Sx, Sy = w.sum(), (w * x).sum(), (w * y).sum()
    xc = x - Sx / S  # centred, to avoid cancellation
    Sxx = (w * xc * xc).sum()
    slope = (w * xc * y).sum() / Sxx
    intercept = (Sy - slope * Sx) / S
    # covariance of (slope, intercept) for independent errors sigma
    x_mean = Sx / S
    cov = np.array([[1.0 / Sxx, -x_mean / Sxx], [-x_mean / Sxx, 1.0 / S + x_mean**2 / Sxx]])
    chi2 = float(np.sum(w * (y - slope * x - intercept) ** 2))
    return float(slope), float(intercept), cov, chi2


def _check_xy(x, y, sigma=None):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or x.shape != y.shape or x.size < 3:
        raise ValueError(f"x and y must be 1-d arrays of the same length >= 3, got shapes {x.shape}, {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if np.ptp(x) == 0:
        raise ValueError("x must not be constant (the slope is undefined)")
    if sigma is None:
        return x, y, None
    sigma = np.broadcast_to(np.asarray(sigma, dtype=float), x.shape)
    if not (np.all(np.isfinite(sigma)) and np.all(sigma > 0)):
        raise ValueError("sigma must be finite and > 0")
    return x, y, sigma


def fit_line(x, y, sigma) -> LineFit:
    """Weighted least-squares line through points (x_i, y_i) with errors sigma_i on y, taken independent."""
    x, y, sigma = _check_xy(x, y, sigma)
    slope, intercept, cov, chi2 = _wls(x, y, sigma)
    return LineFit(slope, intercept, float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1])), chi2, x.size - 2, "wls")


def jackknife_stderr(estimates) -> np.ndarray:
    """Delete-a-group jackknife standard errors from G leave-one-group-out estimates (G, ...).

    se^2 = (G - 1)/G * sum_g (theta_g - mean theta)^2.
    """
    estimates = np.asarray(estimates, dtype=float)
    G = estimates.shape[0]
    if G < 2:
        raise ValueError(f"estimates must hold at least 2 leave-one-group-out estimates, got {G}")
    return np.sqrt((G - 1) / G * np.sum((estimates - estimates.mean(axis=0)) ** 2, axis=0))


def fit_line_flows(R_E, R_lambda, n_groups: int = 32, baseline=None) -> LineFit:
    """Line <R_lambda>_p = slope <R_E>_p + intercept through P policies evaluated on the same V flows.

    The tau -> 0 law of Eq. (linearity_Rlambda_Re) predicts slope -f/lam_norm
    and intercept -lambda (:func:`lagpair.chaos.theory.linear_law`).
    ``R_E``, ``R_lambda`` are per-flow arrays (P, V).  The estimate is the WLS
    fit of the means weighted by the stderrs of <R_lambda> (as :func:`fit_line`);
    its errors come from a delete-a-group jackknife over ``n_groups`` contiguous
    groups of flows, with the weights held fixed.  Unlike the WLS errors they
    account for the strong correlation between policies (common random
    numbers) and for the noise in <R_E>.

    ``baseline`` (V,), optional: per-flow values subtracted from every row of
    R_lambda before fitting (e.g. the passive R_lambda of the same flows).  The
    slope and the weights are unchanged; the intercept becomes the paired
    offset to the baseline, and its jackknife error that of a paired difference.
    """
    R_E = np.asarray(R_E, dtype=float)
    R_lambda = np.asarray(R_lambda, dtype=float)
    if R_E.ndim != 2 or R_E.shape != R_lambda.shape:
        raise ValueError(f"R_E and R_lambda must be per-flow arrays of the same shape (P, V), got {R_E.shape}, "
                         f"{R_lambda.shape}")
    P, V = R_E.shape
    n_groups = check_int("n_groups", n_groups, 2, V)
    _, sigma = mean_stderr(R_lambda, axis=1)
    if baseline is not None:
        baseline = np.asarray(baseline, dtype=float)
        if baseline.shape != (V,) or not np.all(np.isfinite(baseline)):
            raise ValueError(f"baseline must be a finite per-flow array of shape ({V},), got {baseline.shape}")
        R_lambda = R_lambda - baseline[None, :]
    x, y = R_E.mean(axis=1), R_lambda.mean(axis=1)
    x, y, sigma = _check_xy(x, y, sigma)
    slope, intercept, _, chi2 = _wls(x, y, sigma)
    edges = np.linspace(0, V, n_groups + 1).astype(int)
    sum_x, sum_y = R_E.sum(axis=1), R_lambda.sum(axis=1)
    estimates = np.empty((n_groups, 2))
    for g in range(n_groups):
        lo, hi = edges[g], edges[g + 1]
        m = V - (hi - lo)
        xg = (sum_x - R_E[:, lo:hi].sum(axis=1)) / m
        yg = (sum_y - R_lambda[:, lo:hi].sum(axis=1)) / m
        estimates[g, 0], estimates[g, 1], _, _ = _wls(xg, yg, sigma)
    slope_err, intercept_err = jackknife_stderr(estimates)
    return LineFit(slope, intercept, float(slope_err), float(intercept_err), chi2, P - 2, "jackknife")


def ratio_stderr(numerator, denominator) -> tuple[float, float]:
    """(mean(numerator) / mean(denominator), its first-order standard error) from per-flow values.

    With r = <x> / <y> over N flows, the delta method gives
    stderr(r) = std(x - r y) / (sqrt(N) |<y>|), the error of the ratio of the
    two means as the flows fluctuate together (``numerator`` and
    ``denominator`` are 1-d arrays over the same flows).
    """
    x = np.asarray(numerator, dtype=float)
    y = np.asarray(denominator, dtype=float)
    if x.ndim != 1 or x.shape != y.shape or x.size < 2:
        raise ValueError("numerator and denominator must be 1-d arrays over the same >= 2 flows")
    my = y.mean()
    if my == 0.0:
        raise ValueError("denominator: its mean is zero, the ratio is undefined")
    r = x.mean() / my
    return float(r), float(np.std(x - r * y, ddof=1) / (np.sqrt(x.size) * abs(my)))
