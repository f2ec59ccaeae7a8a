"""
Statistics of the seed-000 analysis.

T-intervals clipped to a metric's range, Holm and Benjamini–Hochberg corrections against
hand-computed examples, `better` only when the corrected p < 0.05, linregress trends with p-values,
readable labels from configurations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.analysis.labels import percent, unique_labels, variant_label
from thymio_adapt.analysis.stats import (
    Metric,
    adjust_pvalues,
    benjamini_hochberg,
    holm,
    mean_ci,
    mean_ci_columns,
    trend,
)
from thymio_adapt.analysis.summary import ALPHA, METRICS, comparisons


def test_holm_by_hand():
    p = [0.01, 0.04, 0.03, 0.005]
    # sorted: 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04
    # running maximum: 0.02, 0.03, 0.06, 0.06 (the last one is raised to keep the order)
    assert holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.3, 0.6]) == pytest.approx([0.6, 0.6])  # min(1, 2 * 0.6) capped ... and monotone
    assert holm([0.9, 0.8]) == pytest.approx([1.0, 1.0])  # capped at 1
    out = holm([0.01, math.nan, 0.02])  # an untestable pair does not count in m
    assert out[0] == pytest.approx(0.02) and math.isnan(out[1]) and out[2] == pytest.approx(0.02)


def test_benjamini_hochberg_by_hand():
    p = [0.01, 0.04, 0.03, 0.005]
    # sorted p * m / i: 0.02, 0.02, 0.04, 0.04; running minimum from the top keeps them
    assert benjamini_hochberg(p) == pytest.approx([0.02, 0.04, 0.04, 0.02])
    assert adjust_pvalues(p, "bh") == pytest.approx(benjamini_hochberg(p))
    assert adjust_pvalues(p) == pytest.approx(holm(p))  # Holm is the default
    with pytest.raises(ValueError, match="holm, bh"):
        adjust_pvalues(p, "bonferroni")


def _variant(values):
    return {
        "n": len(values),
        "final_fitness_per_run": list(values),
        "final_fitness_mean": float(np.mean(values)),
    }


def test_better_only_when_corrected_p_is_below_alpha():
    a = [0.50, 0.60, 0.70, 0.55]
    b = [0.55, 0.70, 0.80, 0.62]
    raw = stats.ttest_ind(a, b, equal_var=False).pvalue
    assert 0.05 < raw < 0.5  # a higher mean that is not significant (like the p = 0.21)
    (row,) = comparisons({"a": _variant(a), "b": _variant(b)})
    assert row["higher_mean"] == "b" and row["better"] is None and not row["significant"]
    assert row["p_value"] == pytest.approx(raw) and row["p_adjusted"] == pytest.approx(
        raw
    )  # family of one


def test_correction_can_remove_a_raw_significance():
    base = [0.5, 0.52, 0.48, 0.51, 0.49]
    mid = [v + 0.025 for v in base]  # same spread, shifted: p(base, mid) = p(mid, top)
    top = [v + 0.05 for v in base]
    variants = {"base": _variant(base), "mid": _variant(mid), "top": _variant(top)}
    raw = stats.ttest_ind(base, mid, equal_var=False).pvalue
    assert 0.025 < raw < ALPHA
    rows = {(r["a"], r["b"]): r for r in comparisons(variants)}
    # Holm over 3 tests: base-top is tiny (x3), the two equal p-values get x2 and x1, and the
    # running maximum lifts the last to 2p as well
    for pair in (("base", "mid"), ("mid", "top")):
        r = rows[pair]
        assert r["p_value"] == pytest.approx(raw) and r["p_adjusted"] == pytest.approx(2 * raw)
        assert r["p_adjusted"] >= ALPHA and r["better"] is None and r["higher_mean"] == pair[1]
    assert (
        rows[("base", "top")]["better"] == "top" and rows[("base", "top")]["correction"] == "holm"
    )
    bh = {(r["a"], r["b"]): r for r in comparisons(variants, "bh")}
    # BH: the two equal p-values at ranks 2 and 3 of 3 become min(3p/2, 3p/3) = p
    assert (
        bh[("base", "mid")]["p_adjusted"] == pytest.approx(raw)
        and bh[("base", "mid")]["better"] == "mid"
    )


def test_t_interval_and_clipping_to_the_metric_range():
    x = [0.99, 1.0, 0.97, 1.0]
    m, lo, hi = mean_ci(x, 0.9)
    sem = np.std(x, ddof=1) / 2
    assert hi - m == pytest.approx(stats.t.ppf(0.95, 3) * sem)
    assert hi > 1.0  # the unclipped t-interval leaves the 0-1 scale
    m2, lo2, hi2 = mean_ci(x, 0.9, METRICS["fitness"].bounds)
    assert (m2, lo2) == (m, lo) and hi2 == 1.0
    mean, clo, chi = mean_ci_columns([[0.0, 0.99], [0.02, 1.0], [0.0, 0.96]], 0.9, (0.0, 1.0))
    assert clo[0] == 0.0 and chi[1] == 1.0 and 0.0 < chi[0] < 1.0 and 0.0 < clo[1] < 1.0
    assert METRICS["fitness"].bounds == (-1.0, 1.0) and METRICS["active_sensors"].high == 7.0
    with pytest.raises(ValueError):
        Metric("bad", 1.0, 0.0)


def test_trend_p_value_by_hand():
    x = [0, 1, 2, 3, 4]
    y = [7, 6, 6, 5, 4]
    t = trend(x, y)
    # Sxy = -7, Sxx = 10: slope -0.7, intercept 5.6 + 1.4 = 7.0; residuals 0, -.3, .4, .1, -.2,
    # SSE = 0.3, s^2 = 0.1, se(slope) = 0.1, t = -7 with 3 degrees of freedom
    assert t.slope == pytest.approx(-0.7) and t.intercept == pytest.approx(7.0)
    assert t.stderr == pytest.approx(0.1)
    assert t.p_value == pytest.approx(2 * stats.t.sf(7.0, 3))
    assert t.direction() == "falls"
    noisy = trend([0, 1, 2, 3], [5, 4, 6, 4.5])
    assert noisy.p_value > 0.05 and noisy.direction() == "no significant trend"
    flat = trend([0, 1, 2], [3, 3, 3])
    assert flat.slope == 0.0 and math.isnan(flat.p_value)
    assert math.isnan(trend([1, 1], [2, 3]).slope)


def test_labels_from_configs():
    assert percent(0.75) == "75 %" and percent(0.0) == "0 %" and percent(1 / 3) == "33.3 %"
    il = {
        "name": "x",
        "social": {"enabled": False, "threshold": 0.3},
        "evolution": {"enabled": False},
    }
    sl = {
        "name": "y",
        "social": {"enabled": True, "threshold": 0.75},
        "evolution": {"enabled": False},
    }
    evo = {
        "name": "z",
        "social": {"enabled": True, "threshold": 0.3},
        "evolution": {"enabled": True},
    }
    assert variant_label(il) == "individual learning"
    assert variant_label(sl) == "social learning, threshold 75 %"
    assert variant_label(evo) == "evolution + social learning, threshold 30 %"
    assert variant_label({"label": "my words", **sl}) == "my words"
    assert variant_label({"neat": {}, "robots": 4}) == "robot-to-robot learning, 4 robots"
    assert variant_label({"neat": {}, "robots": 1}) == "individual learning"
    assert variant_label(None, fallback="raw") == "raw"
    # equal labels are told apart by name
    labels = unique_labels({"a": il, "b": dict(il, robots=3), "c": sl})
    assert labels == {
        "a": "individual learning (a)",
        "b": "individual learning (b)",
        "c": "social learning, threshold 75 %",
    }
