"""Ensemble statistics over a point's packings."""

from __future__ import annotations

import math

import numpy as np


def interval(values) -> tuple[int, float, float, float]:
    """(n, mean, std, ci95) of the finite ``values`` (None and NaN are left out, and n
    counts the others): the mean, the sample standard deviation s (n - 1 in the
    denominator) and the half-width of the 95 % confidence interval of the mean,
    t_{0.975, n-1} s / sqrt(n) (Student's t; NaN where n is too small)."""
    from scipy.stats import t

    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    n = x.size
    if n == 0:
        return 0, math.nan, math.nan, math.nan
    mean = float(np.mean(x))
    if n == 1:
        return 1, mean, math.nan, math.nan
    std = float(np.std(x, ddof=1))
    return n, mean, std, float(t.ppf(0.975, n - 1) * std / math.sqrt(n))
