"""
Seed 001's measures against worked examples computed by hand in the comments.

The measures: quality, ranking, SR/SRR (also at the paper's 9), PF/PFR, LS/LSI, the LSI
correlation and its unbiased tests (as distributions under a simulated null), species counts,
the run-level tests.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.studies.seed001.measures import (
    PAPER_GOOD_THRESHOLD,
    Quality,
    Value,
    compare,
    failure_test,
    good_threshold,
    late_increase,
    learning_speed,
    learning_speed_increase,
    lsi_correlation,
    lsi_relation,
    lsi_test,
    max_observed,
    performance,
    permutation_p,
    population_failure,
    population_failure_ratio,
    quality,
    rank_configurations,
    select_groups,
    species_count_median,
    species_per_generation,
    split_halves,
    strip_order,
    success_rate,
    success_rate_ratio,
    success_test,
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


# ------------------------------------------------------------------ good threshold, SR at 9


def test_max_observed_counts_every_evaluation_not_only_the_final_generation():
    # a run whose best (12) came mid-run, then fell back to 8 in its final generation
    every_evaluation = [[0, 3, 12, 5, 8], [1, 2, 7]]
    final_only = [[5, 8], [2, 7]]
    assert max_observed(every_evaluation) == 12.0
    assert good_threshold(max_observed(every_evaluation)) == 9.0
    assert good_threshold(max_observed(final_only)) == 6.0  # what a final-only maximum would give


def test_sr_at_the_papers_threshold_9_beside_the_studys_own():
    assert PAPER_GOOD_THRESHOLD == 0.75 * 12
    il = [[0, 9.5], [0, 3], [10.6, 1]]  # 9.5 is good at 9, not at 10.5
    r2r = [[9.0, 0], [9.2, 1], [0, 0]]
    out = compare(il, r2r, 10.5)
    assert out["SR_individual"] == pytest.approx(1 / 3) and out["SR_r2r"] == 0.0
    assert out["sr_at_9"] == {"individual": pytest.approx(2 / 3), "r2r": pytest.approx(2 / 3)}
    assert out["srr_at_9"]["value"] == pytest.approx(1.0)
    assert out["SRR"]["value"] == 0.0


# ------------------------------------------------------------------ species


def test_species_per_generation_counts_distinct_ids_per_generation():
    gen = [0, 0, 0, 1, 1, 1, 2, 2, 2]
    sp = [4, 4, 4, 4, 5, 5, 4, 5, 7]
    assert species_per_generation(gen, sp).tolist() == [1, 2, 3]
    # two robots, each its own species: the mean over robots of each robot's distinct ids
    robot = [0, 0, 1, 0, 0, 1, 0, 1, 1]
    # g0: robot 0 {4}, robot 1 {4} -> 1; g1: r0 {4, 5}, r1 {5} -> 1.5; g2: r0 {4}, r1 {5, 7} -> 1.5
    assert species_per_generation(gen, sp, robot).tolist() == [1.0, 1.5, 1.5]
    with pytest.raises(ValueError, match="not 0.."):
        species_per_generation([0, 2], [1, 1])


def test_species_count_median_is_over_the_second_half_then_over_runs():
    # 5 generations: the second half is the last ceil(5/2) = 3 (generations 2, 3, 4)
    runs = [[9, 9, 2, 3, 4], [1, 1, 5, 5, 6], [0, 0, 1, 1, 1]]
    # per run: median(2, 3, 4) = 3, median(5, 5, 6) = 5, median(1, 1, 1) = 1 -> median 3
    assert species_count_median(runs) == 3.0
    assert species_count_median([[7, 1, 2, 3]]) == 2.5  # G = 4: generations 2, 3
    with pytest.raises(ValueError, match="no runs"):
        species_count_median([])


# ------------------------------------------------------------------ LSI correlation: the null


G_SIM = 30


def _sim_runs(rng, n, speed=1.0):
    """Return performance curves of ``n`` runs: a noisy saturating rise (time constant / speed)."""
    t = np.arange(G_SIM)
    tau = np.exp(rng.normal(np.log(8.0), 0.6, n))[:, None] / speed
    return 3.0 * (1.0 - np.exp(-t / tau)) + rng.normal(0.0, 0.3, (n, G_SIM))


def _simulate(draws, effect=0.0, seed=11):
    """
    p-values of the LSI 2-vs-4 relation over ``draws`` simulated studies of 20 configurations.

    ``effect`` 0: no configuration effect at all (every group of every configuration from the
    same distribution); > 0: a configuration-specific speed-up shared by 2 and 4 robots.
    """
    rng = np.random.default_rng(seed)
    out = []
    for d in range(draws):
        curves = {}
        for c in range(20):
            up = math.exp(effect * rng.normal())
            curves[c] = {1: _sim_runs(rng, 10), 2: _sim_runs(rng, 10, up),
                         4: _sim_runs(rng, 10, up)}
        rel = lsi_relation(curves, permutations=499, seed=d)
        out.append((rel.naive.r, rel.naive.p_value, rel.split.p_value, rel.split.p_permutation,
                    rel.shared.p_permutation))
    return np.array(out, dtype=float)


def test_lsi_relation_under_no_configuration_effect():
    """Unbiased tests hold their level (p ~ uniform); the paper's shared-baseline r does not."""
    draws, alpha = 300, 0.05
    res = _simulate(draws)
    lo, hi = stats.binom.ppf([0.0005, 0.9995], draws, alpha) / draws
    naive_r, naive_p = res[:, 0], res[:, 1]
    # the shared baseline makes r positive by construction (about var(LS1) / (var(LS1) + var(LSk))
    # = 0.5 here) and the t-test rejects far more often than alpha
    assert np.median(naive_r) > 0.3
    assert np.mean(naive_p < alpha) > 0.3
    for col in (2, 3, 4):  # split t-test, split permutation, shared-baseline permutation
        p = res[:, col]
        assert np.all(np.isfinite(p))
        assert lo <= np.mean(p < alpha) <= hi, (col, np.mean(p < alpha))
        assert stats.kstest(p, "uniform").pvalue > 1e-3, col


def test_lsi_relation_detects_a_real_shared_effect():
    res = _simulate(40, effect=0.5, seed=5)
    assert np.mean(res[:, 2] < 0.05) > 0.8  # split baselines keep the power
    assert np.mean(res[:, 4] < 0.05) > 0.8


def test_lsi_relation_split_uses_disjoint_halves():
    half_a, half_b = split_halves(5)
    assert half_a.tolist() == [0, 2, 4] and half_b.tolist() == [1, 3]
    il = np.array([[0, 1, 1], [0, 2, 2], [0, 0, 2], [0, 1, 2]], dtype=float)
    r2 = np.array([[0, 2, 2]], dtype=float)
    r4 = np.array([[1, 2, 2]], dtype=float)
    rel = lsi_relation({"a": {1: il, 2: r2, 4: r4}}, permutations=9)
    # LSI(2) against runs 0 and 2, LSI(4) against runs 1 and 3
    ls = learning_speed
    assert rel.lsi_split[2]["a"].value == pytest.approx(ls(r2).value - ls(il[[0, 2]]).value)
    assert rel.lsi_split[4]["a"].value == pytest.approx(ls(r4).value - ls(il[[1, 3]]).value)
    assert rel.split.r is None and "fewer than three" in rel.split.reason
    js = rel.to_json()
    assert js["naive"]["biased"] is True and js["split_baseline"]["biased"] is False


def test_permutation_p_two_sided_with_the_observed_counted():
    null = np.arange(1, 100, dtype=float)  # 1..99
    assert permutation_p(99.0, null) == pytest.approx(2 * 2 / 100)  # (1 + 1) / 100, twice
    assert permutation_p(50.0, null) == 1.0
    assert permutation_p(1000.0, np.append(null, np.nan)) == pytest.approx(2 / 100)


# ------------------------------------------------------------------ run-level tests


def test_success_and_failure_tests_take_the_run_as_the_unit():
    il = [[0, 9]] * 2 + [[0, 0]] * 8  # 2 of 10 runs successful
    r2r = [[0, 9]] * 9 + [[0, 0]]  # 9 of 10
    assert success_test(il, r2r, 9.0) == pytest.approx(
        stats.fisher_exact([[2, 8], [9, 1]]).pvalue
    )
    # the PF test compares the runs' zero shares (10 values each), not the pooled individuals
    z_il = [0.5] * 2 + [1.0] * 8
    z_r = [0.5] * 9 + [1.0]
    assert failure_test(il, r2r) == pytest.approx(
        stats.mannwhitneyu(z_il, z_r, alternative="two-sided").pvalue
    )


def test_lsi_test_holds_its_level_and_sees_a_difference():
    rng = np.random.default_rng(3)
    same = [lsi_test(_sim_runs(rng, 8), _sim_runs(rng, 8), permutations=199, seed=i)
            for i in range(200)]
    lo, hi = stats.binom.ppf([0.0005, 0.9995], 200, 0.05) / 200
    assert lo <= np.mean(np.array(same) < 0.05) <= hi
    faster = [lsi_test(_sim_runs(rng, 8), _sim_runs(rng, 8, 6.0), permutations=199, seed=i)
              for i in range(20)]
    assert np.mean(np.array(faster) < 0.05) > 0.8
    out = compare(IL, R2R, 9.0, _sim_runs(rng, 4), _sim_runs(rng, 4), tests=True,
                  permutations=99)
    assert set(out["p_values"]) == {"SR", "sr_at_9", "PF", "LSI"}
    assert all(0 < p <= 1 for p in out["p_values"].values())
