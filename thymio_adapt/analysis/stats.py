"""Small statistics helpers: t-distribution confidence intervals, Welch's test, linear fits."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy import stats as _st


def mean_ci(values: Sequence[float], level: float = 0.9) -> tuple[float, float, float]:
    """(mean, low, high): two-sided ``level`` CI of the mean from Student's t with df = n − 1.

    half-width = t_{(1+level)/2, n−1} · s / √n with s the sample standard deviation (ddof=1).
    With one value the interval is undefined and ``low``/``high`` are NaN. Empty input raises
    ValueError.
    """
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("mean_ci needs at least one value")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    mean = float(x.mean())
    if x.size < 2:
        return mean, math.nan, math.nan
    half = float(_st.t.ppf(0.5 + level / 2.0, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return mean, mean - half, mean + half


def mean_ci_columns(matrix, level: float = 0.9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Column-wise :func:`mean_ci` of a (repetitions × points) array; bands are NaN if rows < 2."""
    m = np.asarray(matrix, dtype=float)
    if m.ndim != 2 or m.shape[0] == 0:
        raise ValueError(f"need a non-empty 2-D array (repetitions × points), got shape {m.shape}")
    mean = m.mean(axis=0)
    n = m.shape[0]
    if n < 2:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan.copy()
    half = _st.t.ppf(0.5 + level / 2.0, n - 1) * m.std(axis=0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half


def welch_test(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """(t statistic, two-sided p-value) of Welch's unequal-variance t-test; NaN when undefined
    (fewer than 2 values in a group, or both groups without variance)."""
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if x.size < 2 or y.size < 2:
        return math.nan, math.nan
    if x.std(ddof=1) == 0.0 and y.std(ddof=1) == 0.0:
        return math.nan, math.nan
    res = _st.ttest_ind(x, y, equal_var=False)
    return float(res.statistic), float(res.pvalue)


def linear_fit(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Least-squares line y ≈ slope·x + intercept; NaN when fewer than two distinct x."""
    xs = np.asarray(x, dtype=float)
    ys = np.asarray(y, dtype=float)
    if xs.size != ys.size:
        raise ValueError("x and y differ in length")
    if xs.size < 2 or np.unique(xs).size < 2:
        return math.nan, math.nan
    slope, intercept = np.polyfit(xs, ys, 1)
    return float(slope), float(intercept)
