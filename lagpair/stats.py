"""Statistics of independent samples: means and standard errors (placeholder until the stats module lands)."""
from __future__ import annotations

import numpy as np

__all__ = ["mean_stderr"]


def mean_stderr(x, axis: int = -1):
    """(mean, stderr) along ``axis``: stderr = sample std (ddof = 1) / sqrt(n), NaN when n < 2."""
    x = np.asarray(x, dtype=float)
    n = x.shape[axis]
    mean = x.mean(axis=axis)
    if n < 2:
        return mean, np.full_like(mean, np.nan)
    return mean, x.std(axis=axis, ddof=1) / np.sqrt(n)
