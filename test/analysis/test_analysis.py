"""Analysis: statistics, per-run measures, figures and summary.json from synthetic bags."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from thymio_adapt.analysis import ANALYSIS_PROVENANCE, analyze, run_metrics
from thymio_adapt.analysis.load import AnalysisError
from thymio_adapt.analysis.metrics import active_count, agreement
from thymio_adapt.analysis.stats import linear_fit, mean_ci, mean_ci_columns, welch_test
from thymio_adapt.bags.bagio import BagRecorder, RunData, find_bags
from thymio_adapt.config import ExperimentConfig
from thymio_adapt.records import FitnessRecord, GenomeBroadcast, StepKind

MAX = 105000.0
ALL = (True,) * 7
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------------ stats


def test_mean_ci_hand_computed():
    values = np.arange(1.0, 11.0)  # n = 10, df = 9
    mean, lo, hi = mean_ci(values, 0.9)
    sd = math.sqrt(sum((v - 5.5) ** 2 for v in values) / 9)  # 3.0276503540974917
    half = 1.833113 * sd / math.sqrt(10)  # t_{0.95, 9} = 1.833113
    assert mean == pytest.approx(5.5)
    assert lo == pytest.approx(5.5 - half, abs=1e-5)
    assert hi == pytest.approx(5.5 + half, abs=1e-5)
    assert hi - lo == pytest.approx(3.510144, abs=1e-5)


def test_mean_ci_edge_cases():
    m, lo, hi = mean_ci([0.7])
    assert m == 0.7 and math.isnan(lo) and math.isnan(hi)
    assert mean_ci([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0)
    with pytest.raises(ValueError):
        mean_ci([])
    mean, lo, hi = mean_ci_columns([[1.0, 2.0], [3.0, 6.0]])
    assert list(mean) == [2.0, 4.0]
    assert lo[0] == pytest.approx(mean_ci([1.0, 3.0])[1])
    _, lo1, _ = mean_ci_columns([[1.0, 2.0]])
    assert np.isnan(lo1).all()


def test_welch_and_fit():
    t, p = welch_test([1.0, 2.0, 3.0], [4.0, 5.0, 6.5])
    assert t < 0 and 0 < p < 0.05
    assert all(math.isnan(x) for x in welch_test([1.0], [2.0, 3.0]))
    assert linear_fit([0, 1, 2, 3], [1, 3, 5, 7]) == pytest.approx((2.0, 1.0))
    assert all(math.isnan(x) for x in linear_fit([1, 1], [2, 3]))


# ------------------------------------------------------------------ agreement / active sensors


def test_agreement_hand_made():
    a = (True, True, True, True, True, True, True)
    b = (False, True, True, True, True, True, True)
    c = (False, True, False, True, True, True, False)
    assert agreement([a]) == 7
    assert agreement([a, a, a]) == 7
    assert agreement([a, b]) == 6
    assert agreement([b, c]) == 5  # sensors 2 and 6 differ; sensor 0 all inactive counts
    assert agreement([a, b, c]) == 4
    assert agreement([(False,) * 7, (False,) * 7]) == 7
    assert agreement([(True,) * 7, (False,) * 7]) == 0
    with pytest.raises(ValueError):
        agreement([])


def test_active_count():
    assert active_count((True,) * 7) == 7
    assert active_count((False, True, False, True, True, True, False)) == 4
    assert active_count((False,) * 7) == 0


def rec(
    robot,
    k,
    current,
    layout=ALL,
    generation=0,
    age=None,
    kind=StepKind.INDIVIDUAL,
    accepted=False,
    rejected=0,
):
    return FitnessRecord(
        robot=robot,
        evaluation=k,
        generation=generation,
        age=k + 1 if age is None else age,
        active_sensors=layout,
        step_kind=kind,
        fitness=current,
        current_fitness=current,
        accepted=accepted,
        sigma=1.0,
        max_fitness=MAX,
        rejected_messages=rejected,
        stamp=10.25 * (k + 1),
    )


def test_run_metrics_generations_by_hand(tmp_path):
    cfg = ExperimentConfig(
        name="evo", robots=2, evaluations=4, evolution={"enabled": True, "lifetime": 2}
    )
    l0a, l0b = ALL, (False,) + (True,) * 6
    l1 = (False, False) + (True,) * 5
    fit = []
    for robot, first in (("thymio_0", l0a), ("thymio_1", l0b)):
        for k in range(4):
            g = k // 2
            fit.append(
                rec(
                    robot,
                    k,
                    MAX * (0.1 * (k + 1) + (0.1 if robot == "thymio_1" else 0.0)),
                    layout=first if g == 0 else l1,
                    generation=g,
                    age=k % 2 + 1,
                )
            )
    run = RunData(path=tmp_path / "evo", config=cfg, config_yaml=cfg.to_yaml(), fitness=fit)
    m = run_metrics(run)
    assert m.survivors == ["thymio_0", "thymio_1"] and m.dropped == []
    assert m.evaluations == [0, 1, 2, 3]
    assert m.curve == pytest.approx([0.15, 0.25, 0.35, 0.45])
    assert m.final_fitness == pytest.approx(0.45)
    assert m.generations == [0, 1]
    assert m.generation_fitness == pytest.approx(
        [0.25, 0.45]
    )  # end of generation = evaluations 1 and 3
    assert m.active_sensors == [[7, 6], [5, 5]]
    assert m.agreement == [6, 7]


def test_run_metrics_drops_dead_robot_and_incomplete_generation(tmp_path):
    cfg = ExperimentConfig(
        name="x", robots=3, evaluations=20, evolution={"enabled": True, "lifetime": 4}
    )
    fit = []
    for r in range(3):
        n = 3 if r == 2 else (10 if r == 0 else 11)  # thymio_2 died after 3 evaluations
        for k in range(n):
            fit.append(
                rec(
                    f"thymio_{r}",
                    k,
                    MAX * 0.5,
                    generation=k // 4,
                    age=k % 4 + 1,
                    kind=StepKind.SOCIAL,
                    accepted=k % 2 == 0,
                    rejected=k,
                )
            )
    run = RunData(path=tmp_path / "x", config=cfg, config_yaml=cfg.to_yaml(), fitness=fit)
    m = run_metrics(run)
    assert m.dropped == ["thymio_2"] and m.survivors == ["thymio_0", "thymio_1"]
    assert m.evaluations == list(range(10))  # indices both survivors have
    assert m.generations == [0, 1]  # generation 2 (evaluations 8, 9) is incomplete
    assert m.step_counts["SOCIAL"] == 24 and m.accepted_counts["SOCIAL"] == 13
    assert m.rejected_messages == 9 + 10 + 2


# ------------------------------------------------------------------ synthetic bags


def write_run(
    path, name, level, seed, robots=4, evals=24, evolution=False, lifetime=6, die_at=None
):
    """Write a run whose normalised current fitness climbs to about ``level``."""
    rng = np.random.default_rng(seed)
    cfg = ExperimentConfig(
        name=name,
        robots=robots,
        evaluations=evals,
        seed=seed,
        evolution={"enabled": evolution, "lifetime": lifetime},
    )
    with BagRecorder(path, cfg.to_yaml()) as bag:
        for r in range(robots):
            robot = f"thymio_{r}"
            best = 0.0
            for k in range(evals if die_at is None or r != 0 else die_at):
                g = k // lifetime if evolution else 0
                # layouts converge: robot r has sensor r % 7 switched off until generation r
                layout = tuple(not (i == r % 7 and g < r) for i in range(7))
                if evolution and k % lifetime == 0:
                    best = 0.0
                raw = (
                    level * MAX * (1 - math.exp(-(k + 1) / 6)) * (1 + 0.05 * rng.standard_normal())
                )
                accepted = raw > best
                best = max(best, raw)
                kind = StepKind.INITIAL if k == 0 else StepKind(int(rng.integers(1, 4)))
                bag.write_fitness(
                    FitnessRecord(
                        robot=robot,
                        evaluation=k,
                        generation=g,
                        age=k % lifetime + 1 if evolution else k + 1,
                        active_sensors=layout,
                        step_kind=kind,
                        fitness=raw,
                        current_fitness=best,
                        accepted=accepted and kind in (StepKind.INDIVIDUAL, StepKind.SOCIAL),
                        sigma=1.0,
                        max_fitness=MAX,
                        rejected_messages=k // 10,
                        stamp=10.25 * (k + 1) + 0.01 * r,
                    )
                )
                bag.write_genome(
                    GenomeBroadcast(
                        sender=robot,
                        generation=g,
                        evaluation=k,
                        active_sensors=layout,
                        fitness=best,
                        stamp=10.25 * (k + 1) + 0.01 * r + 0.001,
                    )
                )


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    for rep in range(3):
        write_run(root / "good" / f"rep{rep}", "social", 0.8, seed=rep, evolution=True)
        write_run(root / "bad" / f"rep{rep}", "individual", 0.5, seed=10 + rep, evolution=True)
    write_run(root / "single" / "rep0", "lonely", 0.6, seed=99)
    return root


def test_analyze_ranks_and_writes_figures(bags, tmp_path):
    out = tmp_path / "out"
    summary = analyze([bags / "good", bags / "bad", bags / "single"], out)
    v = summary["variants"]
    assert sorted(v) == ["individual", "lonely", "social"]
    assert v["social"]["n"] == 3 and v["individual"]["n"] == 3 and v["lonely"]["n"] == 1
    assert summary["ranking"] == ["social", "lonely", "individual"]
    assert v["social"]["final_fitness_mean"] > v["individual"]["final_fitness_mean"] + 0.2
    lo, hi = v["social"]["final_fitness_ci90"]
    assert lo <= v["social"]["final_fitness_mean"] <= hi
    assert len(v["social"]["final_fitness_per_run"]) == 3
    assert v["social"]["evaluations"] == list(range(24)) and len(v["social"]["mean_curve"]) == 24
    # n = 1: no CI, no crash
    assert v["lonely"]["final_fitness_ci90"] is None
    assert all(x is None for x in v["lonely"]["curve_ci90_low"])
    assert v["lonely"]["generations"] == [] and not v["lonely"]["evolution"]
    # evolution measures: 4 generations of 6 evaluations; layouts converge
    assert v["social"]["generations"] == [0, 1, 2, 3]
    assert v["social"]["agreement_mean"] == [4.0, 5.0, 6.0, 7.0]
    assert v["social"]["active_sensors_mean"] == pytest.approx([6.25, 6.5, 6.75, 7.0])
    assert v["social"]["active_sensors_n"] == [12] * 4  # 4 robots × 3 runs
    assert v["social"]["agreement_fit"]["slope"] == pytest.approx(1.0)
    assert v["social"]["agreement_ci90"][0] == [4.0, 4.0]
    assert sum(v["social"]["step_counts"].values()) == 3 * 4 * 24
    assert 0 <= v["social"]["acceptance_rate"]["INDIVIDUAL"] <= 1
    assert v["social"]["rejected_messages_per_run"] == [4 * 2] * 3
    assert v["social"]["broadcasts"]["genome"] == 3 * 4 * 24
    # comparisons: every pair, Welch p only when both n >= 2
    pairs = {(c["a"], c["b"]): c for c in summary["comparisons"]}
    assert set(pairs) == {("individual", "lonely"), ("individual", "social"), ("lonely", "social")}
    assert pairs[("individual", "social")]["p_value"] < 0.01
    assert pairs[("individual", "social")]["better"] == "social"
    assert pairs[("individual", "lonely")]["p_value"] is None
    # files
    assert json.loads((out / "summary.json").read_text()) == summary
    stems = ["fitness", "generation_fitness", "active_sensors", "agreement"]
    assert summary["figures"] == [f"{s}.{ext}" for s in stems for ext in ("png", "svg", "pdf")]
    for name in summary["figures"]:
        data = (out / name).read_bytes()
        if name.endswith(".png"):
            assert data.startswith(PNG_MAGIC) and len(data) > 5000
        elif name.endswith(".pdf"):
            assert data.startswith(b"%PDF") and len(data) > 5000
        else:
            assert b"<svg" in data[:2000] and len(data) > 5000


def test_summary_is_deterministic(bags, tmp_path):
    analyze([bags], tmp_path / "a")
    analyze([bags], tmp_path / "b")
    assert (tmp_path / "a" / "summary.json").read_bytes() == (
        tmp_path / "b" / "summary.json"
    ).read_bytes()
    # the provenance in summary.json is the bags' (one entry per bag); who analysed, when: beside
    # it
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert list(summary["provenance"]) == ["runs"] and len(summary["provenance"]["runs"]) == len(
        find_bags([bags])
    )
    analysis = json.loads((tmp_path / "a" / ANALYSIS_PROVENANCE).read_text())
    assert analysis["package"] == "thymio_adapt" and analysis["date"] and analysis["command"]


def test_single_repetition_only_and_no_evolution(tmp_path):
    write_run(tmp_path / "one", "solo", 0.7, seed=1, robots=2, evals=8)
    summary = analyze([tmp_path / "one"], tmp_path / "out")
    assert summary["variants"]["solo"]["final_fitness_ci90"] is None
    assert summary["comparisons"] == [] and summary["figures"] == [
        "fitness.png",
        "fitness.svg",
        "fitness.pdf",
    ]
    assert not (tmp_path / "out" / "agreement.png").exists()


def test_dead_robot_and_broken_bag_are_handled(tmp_path):
    write_run(tmp_path / "runs" / "r0", "v", 0.7, seed=1, robots=3, evals=20, die_at=5)
    write_run(tmp_path / "runs" / "r1", "v", 0.7, seed=2, robots=3, evals=20)
    broken = tmp_path / "runs" / "broken.mcap"
    broken.write_bytes(b"\x89MCAP0\r\n garbage")
    with pytest.warns(UserWarning, match="broken.mcap"):
        summary = analyze([tmp_path / "runs"], tmp_path / "out")
    v = summary["variants"]["v"]
    assert v["n"] == 2
    assert v["dropped_robots"] == [["thymio_0"], []]
    assert v["robots_per_run"] == [2, 3]
    assert v["evaluations"] == list(range(20))
    assert [s["path"] for s in summary["skipped"]] == [str(broken)]


def test_nothing_to_analyze(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(AnalysisError, match="no bags"):
        analyze([tmp_path / "empty"], tmp_path / "out")


# ------------------------------------------------------------------ issue 12: statistics and
# figures


def test_summary_trends_corrections_and_clipped_bands(bags, tmp_path):
    summary = analyze([bags / "good", bags / "bad", bags / "single"], tmp_path / "out")
    v = summary["variants"]["social"]
    fit = v["active_sensors_fit"]
    assert (
        fit["slope"] == pytest.approx(0.25) and fit["n"] == 48
    )  # 6.25 -> 7.0 over generations 0..3
    assert fit["p_value_pooled"] < 0.05 and "direction" not in fit  # a description, not a test
    slope = v["active_sensors_slope"]  # the test: runs as the unit
    assert slope["per_run"] == pytest.approx([0.25] * 3) and slope["n"] == 3
    assert slope["p_value"] is None and slope["direction"] == "no significant trend"
    assert summary["multiple_comparisons"]["correction"].startswith("Holm")
    assert (
        summary["multiple_comparisons"]["family_size"] == 1
    )  # only individual–social is testable
    for var in summary["variants"].values():
        for key in ("curve_ci90_low", "curve_ci90_high"):
            assert all(0.0 <= x <= 1.0 for x in var[key] if x is not None)
        for pair in var["active_sensors_ci90"] + var["agreement_ci90"]:
            assert pair is None or (0.0 <= pair[0] <= pair[1] <= 7.0)
    # the converged agreement (7 of 7 everywhere) has a band that stops at 7
    assert v["agreement_ci90"][-1] == [7.0, 7.0]
    assert summary["metric_ranges"]["fitness"] == [-1.0, 1.0]  # backwards driving scores below 0


def test_figures_svg_written_deterministic_and_labelled(bags, tmp_path):
    from thymio_adapt.analysis.figures import draw_all
    from thymio_adapt.analysis.load import load_runs
    from thymio_adapt.analysis.summary import build_summary

    loaded = load_runs([bags / "good", bags / "bad"])
    per_variant = {name: [run_metrics(r) for r in runs] for name, runs in loaded.variants.items()}
    configs = {
        name: {
            "social": {"enabled": name == "social", "threshold": 0.75},
            "evolution": {"enabled": True},
        }
        for name in per_variant
    }
    summary = build_summary(per_variant, configs=configs)
    assert summary["variants"]["social"]["label"] == "evolution + social learning, threshold 75 %"
    assert summary["variants"]["individual"]["label"] == "evolution + individual learning"
    a = draw_all(summary["variants"], tmp_path)
    svg = (tmp_path / "fitness.svg").read_bytes()
    assert b"<svg" in svg[:2000] and b"<text" in svg  # real text, not paths
    assert "evolution + social learning, threshold 75 % (n=3)".encode() in svg  # the legend
    assert b"social (n=3)" not in svg  # not the internal name
    (tmp_path / "again").mkdir()
    draw_all(summary["variants"], tmp_path / "again")
    for name in a:
        assert (tmp_path / name).read_bytes() == (tmp_path / "again" / name).read_bytes(), name
    import matplotlib.image as mpimg

    img = mpimg.imread(tmp_path / "fitness.png")
    assert 1800 < img.shape[1] <= 2110  # 7 in at 300 dpi, cropped to what is drawn


def test_analyze_labels_variants_from_the_configurations_in_their_bags(bags, tmp_path):
    summary = analyze([bags / "good", bags / "bad", bags / "single"], tmp_path / "out")
    v = summary["variants"]
    assert v["lonely"]["label"] == "social learning, threshold 0 %"  # from its bag's config
    # "social" and "individual" have the same configuration but for the name: told apart by it
    assert v["social"]["label"] == "evolution + social learning, threshold 0 % (social)"
    assert v["individual"]["label"] == "evolution + social learning, threshold 0 % (individual)"
    svg = (tmp_path / "out" / "fitness.svg").read_text()
    assert "social learning, threshold 0 % (n=1)" in svg


# ------------------------------------------------------------------ issue 18: trends with the run
# as the unit, against a neutral control


def _evo_run(slope_active: float, slope_agree: float, rng, robots=6, gens=8, noise=0.4):
    from thymio_adapt.analysis.metrics import RunMetrics

    g = np.arange(gens)
    active = [
        [int(x) for x in np.clip(np.round(5 + slope_active * k + rng.normal(0, noise, robots)),
                                 0, 7)]
        for k in g
    ]
    agreement = [int(np.clip(round(2 + slope_agree * k + rng.normal(0, noise)), 0, 7)) for k in g]
    return RunMetrics(
        bag="b", variant="v", evolution=True, robots=[], survivors=[], dropped=[],
        expected_robots=robots, evaluations=[0, 1], curve=[0.5, 0.6], final_fitness=0.6,
        generations=list(g), generation_fitness=[0.5] * gens, active_sensors=active,
        agreement=agreement,
    )


def _trend_summary(seed=0, runs=10):
    from thymio_adapt.analysis.summary import build_summary

    rng = np.random.default_rng(seed)
    per_variant = {
        "il": [_evo_run(-0.1, 0.0, rng) for _ in range(runs)],
        "sl": [_evo_run(-0.1, 0.3, rng) for _ in range(runs)],
        "neutral": [_evo_run(-0.1, 0.0, rng) for _ in range(runs)],
    }
    configs = {
        "il": {"social": {"enabled": False}, "evolution": {"enabled": True}},
        "sl": {"social": {"enabled": True}, "evolution": {"enabled": True}},
        "neutral": {"social": {"enabled": True},
                    "evolution": {"enabled": True, "tournament_size": 1}},
    }
    return build_summary(per_variant, configs=configs)


def test_trends_are_tested_over_runs_against_the_neutral_control():
    s = _trend_summary()
    v = s["variants"]
    assert (v["il"]["role"], v["sl"]["role"], v["neutral"]["role"]) == (
        "individual learning", "social learning", "neutral control"
    )
    for name in v:  # every variant's active sensors fall, the neutral control's too
        slope = v[name]["active_sensors_slope"]
        assert slope["n"] == 10 and len(slope["per_run"]) == 10
        assert slope["mean"] == pytest.approx(np.mean(slope["per_run"]))
        lo, hi = slope["ci90"]
        assert lo < slope["mean"] < hi < 0 and slope["direction"] == "falls"
        assert slope["p_adjusted"] >= slope["p_value"]
    rows = {(r["metric"], r["a"], r["b"]): r for r in s["trend_comparisons"]}
    assert set(rows) == {
        (m, a, b)
        for m in ("active_sensors", "agreement")
        for a, b in (("il", "neutral"), ("sl", "neutral"), ("sl", "il"))
    }
    # a trend shared with the neutral control is not the mechanism's ...
    assert not rows[("active_sensors", "sl", "neutral")]["significant"]
    assert not rows[("active_sensors", "il", "neutral")]["significant"]
    # ... one it does not share is, and so is social against individual learning
    assert rows[("agreement", "sl", "neutral")]["significant"]
    assert rows[("agreement", "sl", "il")]["significant"]
    assert rows[("agreement", "sl", "il")]["comparison"] == "social against individual learning"
    # Holm over the three comparisons of one metric
    from thymio_adapt.analysis.stats import holm

    agree = [r for r in s["trend_comparisons"] if r["metric"] == "agreement"]
    assert [r["p_adjusted"] for r in agree] == pytest.approx(
        list(holm([r["p_value"] for r in agree]))
    )


def test_per_run_slopes_do_not_count_robots_as_independent_runs():
    # one run with a clear trend and one with the opposite: pooled points call it significant,
    # two runs are no evidence
    from thymio_adapt.analysis.summary import build_summary

    rng = np.random.default_rng(1)
    runs = [_evo_run(-0.3, 0.0, rng, noise=0.2), _evo_run(0.25, 0.0, rng, noise=0.2)]
    s = build_summary({"v": runs}, configs={"v": {"evolution": {"enabled": True}}})
    v = s["variants"]["v"]
    assert v["active_sensors_fit"]["p_value_pooled"] is not None
    slope = v["active_sensors_slope"]
    assert slope["n"] == 2 and slope["direction"] == "no significant trend"
    assert slope["p_value"] > 0.05
