"""
Seed 001's summary from constructed runs and bags.

The good threshold over every evaluation of every run, SR at the paper's 9, the species summary,
Holm-corrected run-level tests, the rank scope, the LSI relation with its biased and unbiased
forms.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from thymio_adapt.analysis.stats import holm
from thymio_adapt.studies.seed001.analysis import build_r2r_summary, load_r2r_runs, run_measures


def _records(fitness_by_gen, species_by_gen, robots=1):
    """Return look-alikes of EvaluationRecords: generation g, individual i of robot r."""
    out = []
    for g, (fits, sps) in enumerate(zip(fitness_by_gen, species_by_gen)):
        for i, (f, s) in enumerate(zip(fits, sps)):
            r = i % robots
            out.append(SimpleNamespace(
                robot=f"epuck_{r}", robot_index=r, generation=g, individual=i // robots,
                genome_key=100 * g + i, fitness=float(f), nodes=2, connections=3, species=s,
                received=False,
            ))
    return out


def test_run_measures_keep_the_mid_run_best_and_the_species():
    fits = [[0, 1, 2, 0], [3, 12, 1, 0], [8, 2, 1, 0]]  # best 12 in generation 1, final best 8
    sps = [[1, 1, 1, 1], [1, 2, 2, 1], [1, 2, 3, 3]]
    m = run_measures(_records(fits, sps), 1)
    assert m["max_fitness"] == 12.0 and max(m["final_fitness"]) == 8.0
    assert m["species_per_generation"] == [1.0, 2.0, 3.0]


def _run(path, final, curve, max_fitness, species, target=6, pop=20, seed=0):
    return {
        "path": Path(path), "seed": seed, "final": final, "curve": curve,
        "max_fitness": max_fitness, "species": species, "species_target": target,
        "population_size": pop, "accepted": 0, "exchanges": 0, "name": "x",
    }


def _groups():
    rng = np.random.default_rng(4)
    groups = {}
    for c, target, pop in ((1, 3, 20), (2, 9, 60), (3, 6, 100)):
        for k in (1, 2, 4):
            runs = []
            for r in range(6):
                final = [float(v) for v in rng.integers(0, 11, 8)]
                curve = [float(v) for v in np.sort(rng.uniform(0, 3, 12))]
                species = [float(v) for v in rng.integers(1, 10, 12)]
                runs.append(_run(f"/s/c{c}_r{k}/rep{r}", final, curve, max(final), species,
                                 target, pop, r))
            groups[(c, k)] = runs
    return groups


def test_good_threshold_is_over_every_evaluation_of_every_run():
    groups = _groups()
    # a 4-robot run of configuration 2 scored 16 mid-run; its final generation is poorer
    groups[(2, 4)][3]["max_fitness"] = 16.0
    summary, _ = build_r2r_summary(groups)
    assert summary["max_observed_fitness"] == 16.0
    assert summary["good_threshold"] == pytest.approx(12.0)  # 0.75 x 16, not 0.75 x (final <= 10)
    assert summary["max_final_generation_fitness"] <= 10.0
    assert summary["max_observed_in"] == {"experiment": "c02_r4", "bag": "/s/c2_r4/rep3"}
    assert "any evaluation" in summary["good_threshold_of"]
    assert summary["paper_good_threshold"] == 9.0
    # nothing reaches 12 in a final generation: SR 0 everywhere; at 9 the SRs are the runs' own
    for e in summary["experiments"].values():
        assert e["SR"] == 0.0
    e = summary["experiments"]["c01_r1"]
    runs = groups[(1, 1)]
    assert e["sr_at_9"] == pytest.approx(np.mean([max(r["final"]) >= 9 for r in runs]))
    row = summary["comparisons"]["2"]["c01"]
    assert row["sr_at_9"]["individual"] == e["sr_at_9"]
    assert set(row["srr_at_9"]) == {"value", "reason"}


def test_species_summary_per_configuration():
    groups = _groups()
    summary, _ = build_r2r_summary(groups)
    facts = summary["per_configuration"]
    for c, target, pop in ((1, 3, 20), (2, 9, 60), (3, 6, 100)):
        f = facts[f"c{c:02d}"]
        assert f["species_target"] == target and f["population_size"] == pop
        # only the 1-robot runs: per run the median of the last 6 of 12 generations
        per_run = [np.median(r["species"][6:]) for r in groups[(c, 1)]]
        assert f["species_count_median"] == pytest.approx(np.median(per_run))
        assert f["species_count_runs"] == 6
    assert "second half" in summary["field_descriptions"]["species_count_median"]


def test_run_level_tests_are_holm_corrected_per_measure():
    summary, _ = build_r2r_summary(_groups())
    rows = [row for t in summary["comparisons"].values() for row in t.values()]
    assert len(rows) == 6  # 3 configurations x 2 group sizes
    for measure in ("SR", "sr_at_9", "PF", "LSI"):
        raw = [row["tests"][measure]["p_value"] for row in rows]
        adjusted = [row["tests"][measure]["p_adjusted"] for row in rows]
        assert np.allclose(adjusted, holm(raw))
        assert all(row["tests"][measure]["correction"] == "holm" for row in rows)
    assert summary["statistics"]["unit"].startswith("the run")


def test_rank_scope_and_lsi_relation_in_the_summary():
    summary, _ = build_r2r_summary(_groups())
    assert "among the 3 configurations" in summary["rank_scope"]
    assert "not the paper's 50" in summary["rank_scope"]
    rel = summary["lsi_correlation_2_vs_4"]
    assert rel["naive"]["biased"] is True
    assert rel["split_baseline"]["biased"] is False and rel["split_baseline"]["n"] == 3
    assert rel["split_baseline"]["p_permutation"] is not None
    assert rel["shared_baseline_permutation"]["r"] == rel["naive"]["r"]


def test_the_bag_path_reads_the_species_and_the_mid_run_best(tmp_path):
    from thymio_adapt.studies.seed001.bag import NeatBagWriter

    fits = [[0, 1, 2, 0], [3, 12, 1, 0], [8, 2, 1, 0]]
    sps = [[1, 1, 1, 1], [1, 2, 2, 1], [1, 2, 3, 3]]
    config = {"name": "seed001_c05_r1", "robots": 1, "seed": 3,
              "learning": {"type": "neat", "species_count": 9, "population_size": 4}}
    bag = tmp_path / "study" / "seed001_c05_r1" / "rep00_seed3"
    bag.parent.mkdir(parents=True)
    with NeatBagWriter(bag, yaml.safe_dump(config), {"config_id": 5}) as w:
        for e, rec in enumerate(_records(fits, sps)):
            w.write_fitness(rec, e, float(e + 1), 20.0)
    groups, skipped = load_r2r_runs([tmp_path / "study"])
    assert skipped == []
    (run,) = groups[(5, 1)]
    assert run["max_fitness"] == 12.0 and run["species"] == [1.0, 2.0, 3.0]
    assert run["species_target"] == 9 and run["population_size"] == 4
    summary, _ = build_r2r_summary(groups)
    assert summary["good_threshold"] == 9.0
    # G = 3: the last ceil(3/2) = 2 generations, 2 and 3 species
    assert summary["per_configuration"]["c05"]["species_count_median"] == 2.5
