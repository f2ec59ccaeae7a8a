"""
Statistics helpers on plain arrays, all from scipy.

T-intervals clipped to a metric's range, Welch's test, corrections for multiple comparisons (Holm,
Benjamini–Hochberg) and linear trends with their p-values (``scipy.stats.linregress``).

May import numpy and scipy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np
from scipy import stats as _st

Correction = Literal["holm", "bh"]
CORRECTIONS: tuple[str, ...] = ("holm", "bh")


@dataclass(frozen=True)
class Metric:
    """
    A measured quantity and the range its values can take.

    Confidence bands are clipped to that range (a mean of values in [0, 1] cannot lie outside it, a
    t-interval can).
    """

    name: str
    low: float = -math.inf
    high: float = math.inf
    description: str = ""

    def __post_init__(self):
        if not self.low < self.high:
            raise ValueError(
                f"metric {self.name!r}: low ({self.low}) must be below high ({self.high})"
            )

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.low, self.high)

    def clip(self, values):
        """``values`` clipped to [low, high]; NaN stays NaN."""
        return np.clip(np.asarray(values, dtype=float), self.low, self.high)


UNBOUNDED = Metric("unbounded")


def _clip(value, bounds: tuple[float, float] | None):
    if bounds is None:
        return value
    return np.clip(value, bounds[0], bounds[1])


def mean_ci(
    values: Sequence[float], level: float = 0.9, bounds: tuple[float, float] | None = None
) -> tuple[float, float, float]:
    """
    (mean, low, high).

    Two-sided ``level`` CI of the mean from Student's t with df = n − 1 (``scipy.stats.t.interval``
    with scale s/√n, s the sample standard deviation).

    ``bounds`` (low, high) clips the interval to the metric's range. With one value the interval
    is undefined and ``low``/``high`` are NaN. Empty input raises ValueError.
    """
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("mean_ci needs at least one value")
    _check_level(level)
    mean = float(x.mean())
    if x.size < 2:
        return mean, math.nan, math.nan
    sem = float(x.std(ddof=1)) / math.sqrt(x.size)
    if sem == 0.0:
        lo = hi = mean
    else:
        lo, hi = (float(v) for v in _st.t.interval(level, x.size - 1, loc=mean, scale=sem))
    return mean, float(_clip(lo, bounds)), float(_clip(hi, bounds))


def mean_ci_columns(
    matrix, level: float = 0.9, bounds: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Column-wise :func:`mean_ci` of a (repetitions × points) array; bands are NaN if rows < 2."""
    m = np.asarray(matrix, dtype=float)
    if m.ndim != 2 or m.shape[0] == 0:
        raise ValueError(f"need a non-empty 2-D array (repetitions × points), got shape {m.shape}")
    _check_level(level)
    mean = m.mean(axis=0)
    n = m.shape[0]
    if n < 2:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan.copy()
    sem = m.std(axis=0, ddof=1) / math.sqrt(n)
    lo, hi = _st.t.interval(level, n - 1, loc=mean, scale=np.where(sem > 0, sem, 1.0))
    lo = np.where(sem > 0, lo, mean)
    hi = np.where(sem > 0, hi, mean)
    return mean, _clip(lo, bounds), _clip(hi, bounds)


def _check_level(level: float) -> None:
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")


def welch_test(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """
    (t statistic, two-sided p-value) of Welch's unequal-variance t-test.

    NaN when undefined (fewer than 2 values in a group, or both groups without variance).
    """
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if x.size < 2 or y.size < 2:
        return math.nan, math.nan
    if x.std(ddof=1) == 0.0 and y.std(ddof=1) == 0.0:
        return math.nan, math.nan
    res = _st.ttest_ind(x, y, equal_var=False)
    return float(res.statistic), float(res.pvalue)


def one_sample_test(values: Sequence[float], mean: float = 0.0) -> tuple[float, float]:
    """
    (t statistic, two-sided p-value) of the one-sample t-test of ``values`` against ``mean``.

    NaN when undefined (fewer than 2 values, or no variance).
    """
    x = np.asarray(values, dtype=float)
    if x.size < 2 or x.std(ddof=1) == 0.0:
        return math.nan, math.nan
    res = _st.ttest_1samp(x, mean)
    return float(res.statistic), float(res.pvalue)


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """
    Holm–Bonferroni adjusted p-values (step-down, family-wise error control).

    With the m defined p-values sorted ascending, p_(i) (i = 1..m) becomes
    max_{j<=i} min(1, (m − j + 1)·p_(j)). NaN entries (tests that could not be run) stay NaN and do
    not count in m.
    """
    p = np.asarray(pvalues, dtype=float).ravel()
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    if ok.size == 0:
        return out
    if np.any((p[ok] < 0) | (p[ok] > 1)):
        raise ValueError("p-values must lie in [0, 1]")
    order = ok[np.argsort(p[ok], kind="stable")]
    m = order.size
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(scaled)
    return out


def benjamini_hochberg(pvalues: Sequence[float]) -> np.ndarray:
    """
    Benjamini–Hochberg adjusted p-values (false discovery rate).

    From ``scipy.stats.false_discovery_control``; NaN entries stay NaN and do not count.
    """
    p = np.asarray(pvalues, dtype=float).ravel()
    out = np.full(p.shape, np.nan)
    ok = np.isfinite(p)
    if ok.any():
        out[ok] = _st.false_discovery_control(p[ok], method="bh")
    return out


def adjust_pvalues(pvalues: Sequence[float], method: Correction = "holm") -> np.ndarray:
    """Corrected p-values for one family of tests: ``holm`` (default) or ``bh``."""
    if method == "holm":
        return holm(pvalues)
    if method == "bh":
        return benjamini_hochberg(pvalues)
    raise ValueError(f"correction must be one of {', '.join(CORRECTIONS)}, got {method!r}")


@dataclass(frozen=True)
class Trend:
    """
    Least-squares line with the p-value of its slope.

    y ≈ slope·x + intercept, with the two-sided p-value of slope = 0 (Wald test with a
    t-distribution, df = n − 2, as ``scipy.stats.linregress`` computes it).
    """

    slope: float
    intercept: float
    r: float
    p_value: float
    stderr: float
    n: int

    def direction(
        self,
        alpha: float = 0.05,
        rising: str = "rises",
        falling: str = "falls",
        flat: str = "no significant trend",
    ) -> str:
        """``falling``/``rising`` only when p < ``alpha``; otherwise ``flat``."""
        if not math.isfinite(self.p_value) or self.p_value >= alpha or self.slope == 0:
            return flat
        return rising if self.slope > 0 else falling


def trend(x: Sequence[float], y: Sequence[float]) -> Trend:
    """
    :class:`Trend` of y over x. Fewer than two distinct x: all NaN.

    Fewer than three points or y without variance: slope and intercept, p-value NaN (no test
    possible).
    """
    xs = np.asarray(x, dtype=float).ravel()
    ys = np.asarray(y, dtype=float).ravel()
    if xs.size != ys.size:
        raise ValueError("x and y differ in length")
    nan = math.nan
    if xs.size < 2 or np.unique(xs).size < 2:
        return Trend(nan, nan, nan, nan, nan, int(xs.size))
    if np.ptp(ys) == 0.0:
        return Trend(0.0, float(ys[0]), nan, nan, nan, int(xs.size))
    res = _st.linregress(xs, ys)
    p = float(res.pvalue) if xs.size >= 3 else nan
    return Trend(
        float(res.slope),
        float(res.intercept),
        float(res.rvalue),
        p,
        float(res.stderr),
        int(xs.size),
    )


def linear_fit(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """(slope, intercept) of :func:`trend`; NaN when fewer than two distinct x."""
    t = trend(x, y)
    return t.slope, t.intercept


__all__ = [
    "CORRECTIONS",
    "Metric",
    "Trend",
    "UNBOUNDED",
    "adjust_pvalues",
    "benjamini_hochberg",
    "holm",
    "linear_fit",
    "mean_ci",
    "mean_ci_columns",
    "one_sample_test",
    "trend",
    "welch_test",
]
