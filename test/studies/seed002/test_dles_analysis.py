"""
Seed-002 analysis on hand-made runs.

The numbers of summary.json and the figures that need them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.studies.seed002.evolution import DlesEvaluation, DlesGenerationBest
from thymio_adapt.studies.seed002.config import BUDGET_PRESETS
from thymio_adapt.studies.seed002.experiment import dles_experiment_from_dict
from thymio_adapt.studies.seed002.analysis import build_dles_summary, run_measures
from thymio_adapt.studies.seed002.figures import draw_dles
from thymio_adapt.studies.seed002.load import DlesRun
from thymio_adapt.analysis.stats import mean_ci


def make_run(
    name, variant, seed, best_by_gen, budget="setup1", arena="escape_amphitheatre", inner=None
):
    """
    Two individuals per generation.

    Individual 0 is the best (fitness best_by_gen[g], body 1 wheel, 2 sensors), individual 1 scores
    0.1 (body: 3 casters). Learning variants get inner records whose per-generation best is
    inner[k] for individual 0 (its learned fitness is the maximum).
    """
    exp = dles_experiment_from_dict(
        {
            "name": name,
            "seed": seed,
            "repetitions": 1,
            "dles": {"variant": variant, "arena": arena, "budget": budget},
        }
    )
    evals, bests = [], []
    for g, f in enumerate(best_by_gen):
        for ind, (fit, desc) in enumerate(((f, (1, 2, 0, 0)), (0.1, (0, 0, 0, 3)))):
            if variant != "evolution_only":
                curve = list(inner) if ind == 0 else [0.05, 0.1]
                curve[-1] = fit  # the learned fitness is the best the learner reached
                for k, c in enumerate(curve):
                    evals += [
                        DlesEvaluation(g, ind, k, c, desc, variant),
                        DlesEvaluation(g, ind, k, c / 2, desc, variant),
                    ]
            evals.append(DlesEvaluation(g, ind, None, fit, desc, variant))
        bests.append(
            DlesGenerationBest(
                g, 0, f, (1, 2, 0, 0), variant, {}, 2 / 83521, (f + 0.1) / 2, (("ok", 2),), 0
            )
        )
    return DlesRun(Path(f"/bags/{name}/rep{seed}"), exp, exp.to_yaml(), evals, bests)


FINALS = {
    "evolution_only": [0.2, 0.3, 0.25],
    "baldwinian": [0.3, 0.35, 0.2],
    "lamarckian": [0.6, 0.7, 0.8],
}


def study_runs():
    runs = []
    for v, finals in FINALS.items():
        for s, f in enumerate(finals):
            runs.append(make_run(f"s_{v}", v, s, [f / 2, f], inner=[0.2, f]))
    return runs


def test_summary_numbers():
    s = build_dles_summary(study_runs())
    lam = s["variants"]["s_lamarckian"]
    m, lo, hi = mean_ci(FINALS["lamarckian"], 0.9, (0, 1))
    assert lam["n"] == 3 and lam["final_best_fitness_mean"] == pytest.approx(m)
    assert lam["final_best_fitness_ci90"] == pytest.approx([lo, hi])
    assert lam["best_fitness_mean"] == pytest.approx([0.35, 0.7])
    assert lam["best_fitness_sd"][1] == pytest.approx(np.std(FINALS["lamarckian"], ddof=1))
    # inner curve: best of each learning generation, mean over the run's learners (2 per
    # generation)
    assert lam["inner_best_mean"][0] == pytest.approx(np.mean([0.2, 0.05]))
    assert s["variants"]["s_evolution_only"]["inner_best_mean"] == []
    comp = {(c["a"], c["b"]): c for c in s["arenas"]["escape_amphitheatre"]["comparisons"]}
    c = comp[("s_evolution_only", "s_lamarckian")]
    res = stats.ttest_ind(FINALS["evolution_only"], FINALS["lamarckian"], equal_var=False)
    assert c["p_value"] == pytest.approx(res.pvalue) and c["welch_t"] == pytest.approx(
        res.statistic
    )
    assert c["difference_ci90"] == pytest.approx(list(res.confidence_interval(0.9)))
    assert c["p_adjusted"] >= c["p_value"]
    imp = s["arenas"]["escape_amphitheatre"]["improvement"]["s_baldwinian"]
    assert imp["difference_mean"][1] == pytest.approx(
        np.mean(FINALS["lamarckian"]) - np.mean(FINALS["baldwinian"])
    )
    assert s["ablation"] == {}


def test_component_distribution_counts_only_working_individuals():
    s = build_dles_summary(study_runs())
    comp = s["variants"]["s_lamarckian"]["components"]
    # best individuals above 0.3: lamarckian 0.35 (gen 0, seed 1), 0.4 (gen 0, seed 2) and all
    # three at gen 1
    assert comp["n_working"] == 5
    assert comp["histogram"]["wheels"][1] == 5 and comp["histogram"]["sensors"][2] == 5
    assert comp["histogram"]["casters"][3] == 0  # the 0.1 individuals are not working
    assert sum(comp["histogram"]["joints"]) == 5


def test_assigned_fitness_of_learning_variants_is_the_learned_best():
    run = make_run("b", "baldwinian", 0, [0.4], inner=[0.2, 0.9])
    m = run_measures(run)
    assert m.individuals[0][2] == pytest.approx(
        0.4
    )  # curve[-1] is overwritten by the learned fitness
    run.evaluations.append(DlesEvaluation(0, 0, 0, 0.95, (1, 2, 0, 0), "baldwinian"))
    assert run_measures(run).individuals[0][2] == pytest.approx(0.95)


def test_ablation_pairs_each_changed_budget_with_table_1(tmp_path):
    runs = []
    for setup in ("setup1", "setup2", "setup4"):
        for s in range(2):
            runs.append(
                make_run(
                    f"abl_{setup}",
                    "lamarckian",
                    s,
                    [0.3, 0.4 + 0.1 * s + (setup == "setup2") * 0.2],
                    budget=setup,
                    inner=[0.1, 0.4],
                )
            )
    s = build_dles_summary(runs)
    assert set(s["ablation"]) == {"outer_population", "inner_population"}
    row = s["ablation"]["outer_population"]
    assert (row["baseline"], row["changed"], row["changed_value"]) == (
        "abl_setup1",
        "abl_setup2",
        100,
    )
    assert row["setup_changed"] == "setup2" and row["difference"] == pytest.approx(0.2)
    assert (
        BUDGET_PRESETS["setup4"]["inner_population"]
        == s["ablation"]["inner_population"]["changed_value"]
    )
    files = draw_dles(s, tmp_path)
    assert {
        "ablation_outer_population.png",
        "ablation_inner_population.svg",
        "fig7_escape_amphitheatre.png",
    } <= set(files)
    assert "fig8_escape_amphitheatre.png" not in files  # one variant only: nothing to compare


def test_figures_of_a_study(tmp_path):
    files = draw_dles(build_dles_summary(study_runs()), tmp_path)
    for stem in ("fig7", "fig8", "components"):
        assert (tmp_path / f"{stem}_escape_amphitheatre.png").stat().st_size > 10_000
    assert len(files) == 9  # three figures, PNG + SVG + PDF each
