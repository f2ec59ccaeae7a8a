"""
Seed 001's measures against worked examples computed by hand in the comments.

The measures: quality, ranking, SR/SRR, PF/PFR, LS/LSI, LSI correlation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.studies.seed001.measures import (
    Quality,
    Value,
    compare,
    good_threshold,
    late_increase,
    learning_speed,
    learning_speed_increase,
    lsi_correlation,
    max_observed,
    performance,
    population_failure,
    population_failure_ratio,
    quality,
    rank_configurations,
    select_groups,
    strip_order,
    success_rate,
    success_rate_ratio,
)

# individual learning, 4 runs, final generation of 4 individuals each
IL = [
    [0, 0, 3, 9],  # median 1.5, zeros 2/4, has a good one (9 >= 9)
    [0, 2, 2, 4],  # median 2.0, zeros 1/4
    [0, 0, 0, 1],  # median 0.0, zeros 3/4
    [1, 5, 6, 12],  # median 5.5, zeros 0/4, max of the study: 12
]
# robot-to-robot learning (individuals of all robots pooled), 4 runs
R2R = [
    [0, 9, 10, 11],  # zeros 1/4, good
    [0, 0, 9, 9],  # zeros 2/4, good
    [2, 3, 4, 10],  # zeros 0, good
    [1, 1, 2, 3],  # zeros 0
]


def test_performance_is_the_median_of_pooled_robots():
    assert performance([0, 1, 5]) == 1.0
    assert performance([0, 1], [5, 7]) == 3.0  # two robots pooled: median of 0, 1, 5, 7
    with pytest.raises(ValueError):
        performance([])


def test_quality_by_hand():
    q = quality(IL)
    # per-run performance 1.5, 2.0, 0.0, 5.5 -> sorted 0, 1.5, 2, 5.5
    assert q.median == pytest.approx(1.75)
    assert q.q1 == pytest.approx(1.125)  # position 0.75: 0 + 0.75 * 1.5
    assert q.q3 == pytest.approx(2.875)  # position 2.25: 2 + 0.25 * 3.5
    assert q.n_runs == 4


def test_ranking_ties_broken_by_third_quartile():
    qs = {
        "a": Quality(2.0, 1.0, 3.0, 20),
        "b": Quality(2.0, 0.0, 4.0, 20),
        "c": Quality(5.0, 4.0, 6.0, 20),
        "d": Quality(0.0, 0.0, 0.0, 20),
    }
    assert rank_configurations(qs) == ["c", "b", "a", "d"]
    # numeric ids sort numerically on a full tie
    assert rank_configurations({10: Quality(1, 1, 1, 1), 2: Quality(1, 1, 1, 1)}) == [2, 10]


def test_select_groups_best_and_median_ranks():
    ranking = list(range(101, 151))  # 50 configurations, rank r is id 100 + r
    groups = select_groups(ranking)
    assert groups["best"] == list(range(101, 111))
    assert groups["median"] == list(range(121, 131))
    with pytest.raises(ValueError, match="30"):
        select_groups(ranking[:29])


def test_success_rate_and_ratio_by_hand():
    top = max_observed(IL, R2R)
    assert top == 12.0
    thr = good_threshold(top)
    assert thr == 9.0  # the seed: 75 % of 12 = 9
    assert success_rate(IL, thr) == 0.5  # runs 1 and 4
    assert success_rate(R2R, thr) == 0.75  # runs 1, 2, 3
    srr = success_rate_ratio(0.75, 0.5)
    assert srr.value == pytest.approx(1.5) and srr.reason is None
    # >= (not >): a run whose best is exactly the threshold succeeds
    assert success_rate([[8.999], [9.0]], 9.0) == 0.5


def test_population_failure_and_ratio_by_hand():
    assert population_failure(IL) == pytest.approx(0.375)  # median of 0.5, 0.25, 0.75, 0
    assert population_failure(R2R) == pytest.approx(0.125)  # median of 0.25, 0.5, 0, 0
    pfr = population_failure_ratio(0.375, 0.125)
    assert pfr.value == pytest.approx(3.0)


def test_ratios_that_cannot_be_computed_are_not_numbers():
    srr = success_rate_ratio(0.4, 0.0)  # the seed's configuration 29: no successful IL run
    assert srr.value is None and "individual-learning SR is 0" in srr.reason
    pfr = population_failure_ratio(0.3, 0.0)
    assert pfr.value is None and "robot-to-robot PF is 0" in pfr.reason
    both = population_failure_ratio(0.0, 0.0)
    assert both.value is None and "numerator" in both.reason
    assert srr.to_json() == {"value": None, "reason": srr.reason}


def test_learning_speed_and_increase_by_hand():
    il = [[0, 1, 2, 2, 2], [0, 0, 1, 2, 3], [0, 2, 2, 3, 3]]  # median curve 0, 1, 2, 2, 3
    r2r = [[0, 2, 3, 3, 3], [1, 3, 3, 3, 3], [0, 2, 2, 3, 4]]  # median curve 0, 2, 3, 3, 3
    ls_il = learning_speed(il)
    ls_r2r = learning_speed(r2r)
    # trapezoids: 0.5 + 1.5 + 2 + 2.5 = 6.5 over the rectangle 3 x 4 = 12
    assert ls_il.value == pytest.approx(6.5 / 12)
    # 1 + 2.5 + 3 + 3 = 9.5 over 12
    assert ls_r2r.value == pytest.approx(9.5 / 12)
    lsi = learning_speed_increase(ls_r2r, ls_il)
    assert lsi.value == pytest.approx(0.25)
    # a curve that reaches its maximum at once has LS 1 (up to the first trapezoid)
    assert learning_speed([[2, 2, 2]]).value == pytest.approx(1.0)
    # generations as x positions (non-uniform spacing changes the trapezoids)
    assert learning_speed([[0, 2, 2]], generations=[0, 1, 3]).value == pytest.approx(
        (1 + 4) / (2 * 3)
    )


def test_learning_speed_undefined_cases():
    flat = learning_speed([[0, 0, 0], [0, 0, 0]])
    assert flat.value is None and "0 in every generation" in flat.reason
    one = learning_speed([[3.0]])
    assert one.value is None and "two generations" in one.reason
    lsi = learning_speed_increase(Value(0.5), flat)
    assert lsi.value is None and "individual-learning LS is undefined" in lsi.reason
    with pytest.raises(ValueError):
        learning_speed([[0, np.nan]])


def test_lsi_correlation_by_hand():
    lsi2 = {1: 0.1, 2: 0.2, 3: 0.3, 4: None, 5: 0.5}
    lsi4 = {
        1: Value(0.2),
        2: Value(0.1),
        3: Value(0.4),
        4: Value(0.9),
        5: Value(0.6),
        6: Value(0.0),
    }
    c = lsi_correlation(lsi2, lsi4)
    # pairs (0.1, 0.2), (0.2, 0.1), (0.3, 0.4), (0.5, 0.6): sum da*db = 0.1025,
    # sum da^2 = 0.0875, sum db^2 = 0.1475
    r = 0.1025 / math.sqrt(0.0875 * 0.1475)
    assert c.n == 4 and c.r == pytest.approx(r)
    t = r * math.sqrt(2) / math.sqrt(1 - r * r)
    assert c.p_value == pytest.approx(2 * stats.t.sf(t, 2))
    assert c.to_json()["df"] == 2
    few = lsi_correlation({1: 0.1, 2: 0.2}, {1: 0.3, 2: 0.1})
    assert few.r is None and "fewer than three" in few.reason


def test_compare_gathers_every_measure():
    il_curves = [[0, 1, 2, 2, 2], [0, 0, 1, 2, 3], [0, 2, 2, 3, 3]]
    r2r_curves = [[0, 2, 3, 3, 3], [1, 3, 3, 3, 3], [0, 2, 2, 3, 4]]
    out = compare(IL, R2R, 9.0, il_curves, r2r_curves)
    assert out["SRR"] == {"value": pytest.approx(1.5), "reason": None}
    assert out["PFR"]["value"] == pytest.approx(3.0)
    assert out["LSI"]["value"] == pytest.approx(0.25)
    assert out["SR_individual"] == 0.5 and out["PF_r2r"] == pytest.approx(0.125)


def test_strip_order_and_late_increase():
    runs = strip_order([[3, 1], [0, 0], [2, 0]])
    assert [r.tolist() for r in runs] == [
        [0, 0],
        [0, 2],
        [1, 3],
    ]  # sums 0, 2, 4; individuals ascending
    # 21 generations: 95 % of the budget is generation 19
    curve = [list(range(19)) + [19, 20.5]]
    assert late_increase(curve) == pytest.approx(1.5)


def test_bad_inputs_name_the_problem():
    with pytest.raises(ValueError, match="no runs"):
        success_rate([], 9)
    with pytest.raises(ValueError, match="run 1 has no individuals"):
        population_failure([[1], []])
    with pytest.raises(ValueError, match="fraction"):
        good_threshold(12, 0.0)
