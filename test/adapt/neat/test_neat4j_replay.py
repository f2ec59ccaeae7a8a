"""
Seed 001's NEAT against a replay of the seed's own NEAT4J (``tools/neat4j_replay.py``).

The replay (``test/data/neat4j_replay.json``) ran the original's classes with a JDK: the GA of
one robot under a neutral, random fitness for design configurations of population 20, 60 and
100 (10 runs, 200 generations), and ``NEATSpecieManager.compatibilityScore`` on random
chromosomes. Here the project's NEAT runs the same configurations under the same kind of
fitness, and its structure (link genes, hidden nodes, species, threshold) must be distributed
as NEAT4J's at every stored generation (two-sided Mann-Whitney per measure and generation,
Holm-corrected over all of them, the run as the unit). The control switches NEAT4J's
chromosome order off (genes walked sorted by number, textbook NEAT) and must be told apart.
"""

import csv
import json
from pathlib import Path
import random

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat import genome as genome_module
from thymio_adapt.adapt.neat.distance import compatibility, pack

ROOT = Path(__file__).resolve().parents[3]
REPLAY = json.loads((ROOT / "test" / "data" / "neat4j_replay.json").read_text())
COLUMNS = REPLAY["columns"]


def test_compatibility_is_neat4j_s_on_every_replayed_case():
    unsorted = 0
    for case in REPLAY["compat"]:
        a, b = (pack(*case[k]) for k in ("a", "b"))
        assert compatibility(a, b, *case["coefficients"]) == case["score"], case
        unsorted += case["a"][0] != sorted(case["a"][0])
    assert unsorted > 20 and len(REPLAY["compat"]) >= 100


def _config(config_id: str) -> NeatLearnerConfig:
    with open(ROOT / "config" / "seed001" / "design_paper.csv") as f:
        row = next(r for r in csv.DictReader(f) if r["config_id"] == config_id)
    ints = {"species_count", "max_species_age", "population_size"}
    values = {}
    for k, v in row.items():
        if k == "config_id" or k not in NeatLearnerConfig.model_fields:
            continue
        values[k] = v == "true" if v in ("true", "false") else int(v) if k in ints else float(v)
    return NeatLearnerConfig(**values)


def _ours(config_id: str, generations: int, made=lambda learner: None) -> list[dict]:
    """Per run, {generation: [links, hidden, species, threshold]} at the replay's checkpoints."""
    cfg = _config(config_id)
    n_in, n_out = REPLAY["network"]
    checkpoints = {g for g in REPLAY["checkpoints"] if g < generations}
    runs = []
    for run in range(REPLAY["runs"]):
        fitness = random.Random(run)
        learner = NeatLearner(cfg, n_in, n_out, seed=run)
        made(learner)
        seen = {}
        for g in range(generations):
            pop = learner.population()
            if g in checkpoints:
                genomes = [gn for _, gn in pop]
                seen[str(g)] = [
                    float(np.mean([len(gn.connections) for gn in genomes])),
                    float(np.mean([sum(1 for k in gn.nodes if k >= n_out) for gn in genomes])),
                    len({learner.species_set.genome_to_species.get(k) for k, _ in pop}),
                    learner.compatibility_threshold,
                ]
            learner.tell([fitness.random() for _ in pop])
            learner.next_generation()
        runs.append(seen)
    return runs


def _holm_pvalues(ours: list[dict], theirs: list[dict], generations: int) -> dict:
    """Holm-adjusted p of each (measure, generation), the run as the unit."""
    raw = {}
    for g in REPLAY["checkpoints"]:
        if g >= generations or g < 10:  # generation 1 is the same first population in both
            continue
        for c, name in enumerate(COLUMNS):
            a = [r[str(g)][c] for r in ours]
            b = [r[str(g)][c] for r in theirs if str(g) in r]
            if len(set(a) | set(b)) > 1:
                raw[(name, g)] = stats.mannwhitneyu(a, b, alternative="two-sided").pvalue
    order = sorted(raw, key=raw.get)
    adjusted, running = {}, 0.0
    for i, key in enumerate(order):
        running = max(running, min(1.0, (len(order) - i) * raw[key]))
        adjusted[key] = running
    return adjusted


@pytest.mark.parametrize(
    "config_id",
    ["10", "1", pytest.param("2", marks=pytest.mark.slow)],  # population 20, 60, 100
)
def test_structure_under_a_neutral_fitness_is_distributed_as_neat4j_s(config_id):
    generations = REPLAY["generations"]
    adjusted = _holm_pvalues(_ours(config_id, generations), REPLAY["ga"][config_id]["runs"],
                             generations)
    assert len(adjusted) >= 12
    worst = min(adjusted, key=adjusted.get)
    assert adjusted[worst] > 0.01, (worst, adjusted[worst])


@pytest.mark.slow
def test_the_control_without_neat4j_s_chromosome_order_is_told_apart(monkeypatch):
    """Genes kept sorted by number (textbook NEAT; what NEAT4J's walks assume) grow otherwise."""
    plain = genome_module.chromosome
    history = []

    def sorted_chromosome(genome, num_outputs):
        return tuple(sorted(plain(genome, num_outputs), key=history[-1].label))

    monkeypatch.setattr(genome_module, "chromosome", sorted_chromosome)
    generations = 101
    ours = _ours("2", generations,
                 made=lambda learner: history.append(learner.neat_config.genome_config
                                                     .innovation_history))
    adjusted = _holm_pvalues(ours, REPLAY["ga"]["2"]["runs"], generations)
    assert min(adjusted.values()) < 0.01, adjusted


def test_a_fresh_replay_of_the_original_gives_the_stored_cases():
    """Re-run the original's classes (a JDK and its git directory needed, else skipped)."""
    import os
    import shutil
    import subprocess
    import sys

    original = Path(os.environ.get("THYMIO_ADAPT_SEED001_ORIGINAL",
                                   "/work/.mirror/ci-group+ECAL_SocialLearning/repo"))
    if not original.exists() or not shutil.which("javac"):
        pytest.skip(f"no JDK or no copy of the original at {original} "
                    "(set THYMIO_ADAPT_SEED001_ORIGINAL to its git directory)")
    res = subprocess.run([sys.executable, str(ROOT / "tools" / "neat4j_replay.py"),
                          "--original", str(original), "--check"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "the stored replay holds" in res.stdout
