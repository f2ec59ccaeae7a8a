"""Seed 001's 21 NEAT parameters: levels, validation, and that each one reaches neat-python."""

import math
import random

import numpy as np
import pytest
from pydantic import ValidationError

from thymio_adapt.adapt.neat import params as P
from thymio_adapt.adapt.neat.genome import SeedGenome, UniformPerturbFloatAttribute, chromosome
from thymio_adapt.adapt.neat.learner import NeatLearner
from thymio_adapt.adapt.neat.params import (
    LEVELS,
    LIBRARY_KEYS,
    NeatLearnerConfig,
    generations_for_budget,
    neat_config,
    robot_population_size,
)
from thymio_adapt.adapt.neat.reproduction import copy_genome
from thymio_adapt.adapt.neat.speciation import SeedSpeciesSet
from thymio_adapt.config import ConfigError


def library_value(config, dotted):
    section, key = dotted.split(".")
    holder = {
        "NEAT": config,
        "SeedGenome": config.genome_config,
        "SeedSpeciesSet": config.species_set_config,
        "SeedStagnation": config.stagnation_config,
        "SeedReproduction": config.reproduction_config,
    }[section]
    return getattr(holder, key)


def test_the_appendix_has_21_parameters_19_three_level_and_2_two_level():
    assert len(LEVELS) == 21
    assert sum(len(v) == 3 for v in LEVELS.values()) == 19
    assert sum(len(v) == 2 for v in LEVELS.values()) == 2
    assert set(LEVELS) == set(LIBRARY_KEYS)
    fields = set(NeatLearnerConfig.model_fields) - {"type", "library_overrides"}
    assert fields == set(LEVELS)
    for name, levels in LEVELS.items():
        assert NeatLearnerConfig.model_fields[name].default in levels


@pytest.mark.parametrize("name", sorted(LEVELS))
def test_each_parameter_reaches_the_library(name):
    low, high = LEVELS[name][0], LEVELS[name][-1]
    a = neat_config(NeatLearnerConfig(**{name: low}), 11, 2)
    b = neat_config(NeatLearnerConfig(**{name: high}), 11, 2)
    for dotted in LIBRARY_KEYS[name]:
        assert library_value(a, dotted) != library_value(b, dotted), dotted


def test_translation_values():
    cfg = NeatLearnerConfig(
        p_mutation=0.4,
        p_weight_replaced=0.5,
        max_species_age=30,
        species_age_threshold=0.75,
        species_youth_threshold=0.25,
        population_size=100,
    )
    c = neat_config(cfg, 11, 2, pop_size=25)
    g = c.genome_config
    assert math.isclose(g.weight_mutate_rate, 0.2) and math.isclose(g.weight_replace_rate, 0.2)
    assert g.bias_mutate_rate == g.response_mutate_rate == 0.4
    assert c.reproduction_config.species_age_threshold == 23  # Math.round(22.5), not Python's 22
    assert c.reproduction_config.species_youth_threshold == 8  # Math.round(7.5)
    assert c.pop_size == 25
    assert (g.num_inputs, g.num_outputs, g.num_hidden, g.feed_forward) == (11, 2, 0, False)
    assert g.activation_options == ["neat4j_sigmoid", "neat4j_tanh"]
    assert g.activation_default == "neat4j_sigmoid" and g.hidden_activation == "neat4j_tanh"
    assert g.initial_connection == "full_direct"
    assert (g.bias_init_mean, g.bias_init_stdev) == (0.5, 0.25)  # b uniform [0, 1]
    assert (g.response_init_mean, g.response_init_stdev) == (0.0, 0.5)  # sf uniform [-1, 1]


def test_a_value_off_its_levels_fails_naming_field_and_levels():
    with pytest.raises(ValidationError) as err:
        NeatLearnerConfig(p_xover=0.3)
    text = str(err.value)
    assert "p_xover" in text and "0.05 / 0.2 / 0.35" in text
    with pytest.raises(ValidationError, match="population_size"):
        NeatLearnerConfig(population_size=50)


def test_unknown_keys_fail_naming_them():
    with pytest.raises(ValidationError, match="pxover"):
        NeatLearnerConfig(pxover=0.2)
    with pytest.raises(ValidationError, match="SeedGenome.weight_max_valu"):
        NeatLearnerConfig(library_overrides={"SeedGenome.weight_max_valu": 5.0})
    with pytest.raises(ValidationError, match="p_add_link"):
        NeatLearnerConfig(library_overrides={"SeedGenome.conn_add_prob": 0.5})
    with pytest.raises(NameError, match="typo_key"):
        values = P.library_values(NeatLearnerConfig(), 11, 2, 60)["SeedGenome"]
        SeedGenome.parse_config(
            {
                **{
                    k: str(v).lower() if isinstance(v, bool) else str(v) for k, v in values.items()
                },
                "typo_key": "1",
            }
        )


def test_override_reaches_the_library_and_bad_values_fail_cleanly():
    c = neat_config(
        NeatLearnerConfig(library_overrides={"SeedGenome.weight_max_value": 5.0}), 11, 2
    )
    assert c.genome_config.weight_max_value == 5.0
    with pytest.raises(ConfigError, match="neat-python rejected"):
        neat_config(
            NeatLearnerConfig(library_overrides={"SeedGenome.initial_connection": "nonsense"}),
            11,
            2,
        )


def test_population_split_over_robots_and_generations_for_the_budget():
    assert [
        robot_population_size(NeatLearnerConfig(population_size=100), k) for k in (1, 2, 4)
    ] == [100, 50, 25]
    assert robot_population_size(NeatLearnerConfig(population_size=20), 4) == 5
    with pytest.raises(ConfigError, match="3 robots"):
        robot_population_size(NeatLearnerConfig(population_size=20), 3)
    # paper Sec. 4: 200, 334 and 1000 generations
    assert [
        generations_for_budget(20_000, NeatLearnerConfig(population_size=s)) for s in (100, 60, 20)
    ] == [200, 334, 1000]


# ---- the mechanisms neat-python lacks ---------------------------------------------------------


def test_threshold_moves_towards_the_target_species_count():
    cfg = SeedSpeciesSet.parse_config(
        {"compatibility_threshold": "0.5", "threshold_change": "0.1", "target_species_count": "6"}
    )
    s = SeedSpeciesSet(cfg, reporters=None)
    s.adapt_threshold(9)
    assert math.isclose(s.threshold, 0.6)
    s.adapt_threshold(6)
    assert math.isclose(s.threshold, 0.6)
    s.adapt_threshold(2)
    s.adapt_threshold(2)
    assert math.isclose(s.threshold, 0.4)
    s.threshold = 0.1  # never below the step (NEATGeneticAlgorithm: threshold > change)
    s.adapt_threshold(1)
    assert math.isclose(s.threshold, 0.1)
    assert s.species_set_config.compatibility_threshold == s.threshold


class _Species:

    def __init__(self, key, fitnesses, multiplier=1.0):
        self.key, self.fitness_history, self.fitness_multiplier = key, [], multiplier
        self.members = dict(enumerate(fitnesses))
        self.last_improved = 0

    def get_fitnesses(self):
        return list(self.members.values())


def _lineages(learner, plan):
    """Genomes of one structure per (weight, [fitness, ...]): δ = 0.4·|Δweight| between them."""
    from thymio_adapt.adapt.neat.serialize import genome_from_dict, genome_to_dict

    base = genome_to_dict(learner.population()[0][1])
    gc = learner.neat_config.genome_config
    out, key = [], 1000
    for weight, fitnesses in plan:
        for f in fitnesses:
            d = dict(base, connections=[dict(c, weight=weight) for c in base["connections"]])
            g = genome_from_dict(d, gc, key=key)
            g.fitness, key = float(f), key + 1
            out.append(g)
    return out


def _generation(species, stag, config, genomes, champion_key, generation):
    """Speciate, remove (SeedStagnation.update); every species reproduces the same genomes."""
    pop = {g.key: g for g in genomes}
    species.speciate(config, pop, generation)
    stag.champion_species = species.genome_to_species[champion_key]
    removed = {sid: r for sid, _, r in stag.update(species, generation)}
    species.species = dict(species.spawning)
    species.reproduced(pop, {}, {})
    return removed


def test_species_die_after_max_age_without_improvement_unless_champion():
    """
    NEAT4J's Specie.ageFitness, resetSpecie and Species.removeExtinctSpecies.

    The fitness age resets when the mean (age-adjusted) fitness beats the species' best mean,
    else when its representative (its fittest member so far) beats its best (both start at 0).
    At maxSpecieAge the next speciation marks the species extinct and the removal after it takes
    it, unless it holds the champion.
    """
    learner = NeatLearner(NeatLearnerConfig(population_size=20, max_species_age=6), 4, 2, seed=0)
    config, stag = learner.neat_config, learner.reproduction.stagnation
    species = SeedSpeciesSet(config.species_set_config, None)
    genomes = _lineages(learner, [(0.0, [2.0, 4.0]), (5.0, [1.0, 1.0])])
    champion = genomes[2].key
    flags = [_generation(species, stag, config, genomes, champion, g) for g in range(9)]
    a, b = sorted(flags[0])
    # the mean improves (generation 0), then the representative's 4 beats the record 0
    # (generation 1), then 6 flat generations reach the maximum age at generation 7: the species
    # is removed at generation 8, not before
    assert [f[a] for f in flags] == [False] * 8 + [True]
    assert not any(f[b] for f in flags)  # the champion's species is spared
    assert b in species.species and a not in species.species
    # an improvement of the age-adjusted mean resets the age, a raw one under a penalty does not
    for multiplier, age in ((1.0, 0), (0.5, 1)):
        s = SeedSpeciesSet(config.species_set_config, None)
        pair = _lineages(learner, [(0.0, [5.0, 5.0])])
        for generation, fitnesses in enumerate([(5.0, 5.0), (9.0, 1.0), (5.5, 5.5)]):
            for g, f in zip(pair, fitnesses):
                g.fitness = f
            if generation == 2:
                (sp,) = s.species.values()
                sp.fitness_multiplier = multiplier
            _generation(s, stag, config, pair, pair[0].key, generation)
        # generation 1 set the records (mean 5, representative 9); 5.5 · 0.5 beats neither
        assert sp.fitness_age == age


def test_age_penalty_and_youth_boost_by_species_age():
    learner = NeatLearner(
        NeatLearnerConfig(
            max_species_age=30,
            species_age_threshold=0.7,
            species_youth_threshold=0.2,
            age_penalty=0.5,
            youth_boost=1.4,
        ),
        3,
        2,
        seed=0,
    )
    repro = learner.reproduction
    s = _Species(1, [1.0])
    for age, expected in [(0, 1.4), (5, 1.4), (6, 1.0), (21, 1.0), (22, 0.5)]:
        s.reproductions = age
        assert repro.fitness_multiplier(s) == expected, age


def test_weights_move_by_a_uniform_step_within_max_perturb():
    class Cfg:
        weight_mutate_rate, weight_replace_rate, weight_mutate_power = 1.0, 0.0, 0.25
        weight_min_value, weight_max_value = -100.0, 100.0

    attr = UniformPerturbFloatAttribute("weight")
    random.seed(1)
    steps = np.array([attr.mutate_value(0.0, Cfg) for _ in range(20000)])
    assert steps.min() >= -0.25 and steps.max() <= 0.25
    assert abs(steps.std() - 0.25 / math.sqrt(3)) < 0.005  # uniform, not Gaussian


def _genome(connections, hidden=()):
    cfg = neat_config(NeatLearnerConfig(), 2, 1)
    g = SeedGenome(1)
    for k in (0, *hidden):
        g.nodes[k] = SeedGenome.create_node(cfg.genome_config, k)
    for (i, o), w, inn in connections:
        cg = SeedGenome.create_connection(cfg.genome_config, i, o, inn)
        cg.weight, cg.enabled = w, True
        g.connections[cg.key] = cg
    return g, cfg.genome_config


def _coefficients(gc, excess, disjoint, weight):
    (
        gc.compatibility_excess_coefficient,
        gc.compatibility_disjoint_coefficient,
        gc.compatibility_weight_coefficient,
    ) = (excess, disjoint, weight)


def test_compatibility_is_neat4j_walk_over_chromosomes_in_their_order():
    """
    ``NEATSpecieManager.compatibilityScore`` by hand, on a split genome and its parent.

    2 inputs, 1 output: pins 1, 2 (inputs) and 3 (output), links (-1,0) 4 and (-2,0) 5. Splitting
    (-1,0) puts node 6 in its slot and appends (-1,6) 7 and (6,0) 8: the child's numbers are
    1 2 3 6 5 7 8, the parent's 1 2 3 4 5. The walk matches the pins, counts the parent's 4 and 5
    as disjoint (both below 6), and once the parent has run out the child's 6, 5, 7, 8 as
    excess, so the link both have, 5, is never matched: D = 2, E = 4 of N = 7 genes (textbook
    NEAT: 5 matches, D = 1, E = 3). W̄ divides by the N - D - E = 1 "matches" left.
    """
    gc = neat_config(NeatLearnerConfig(), 2, 1).genome_config
    parent = SeedGenome(1)
    parent.configure_new(gc)
    for k, w in zip(parent.connections, (0.3, -0.6)):
        parent.connections[k].weight = w
    seed = next(s for s in range(100) if random.seed(s) or random.choice([0, 1]) == 0)
    child = copy_genome(parent)
    random.seed(seed)  # add-node's first draw picks the link: the first one
    child.mutate_add_node(gc)
    labels = [gc.innovation_history.label(k) for k in chromosome(child, 1)]
    assert labels == [6, 5, 7, 8]
    _coefficients(gc, 1.5, 0.5, 0.7)
    assert math.isclose(child.distance(parent, gc), 1.5 * 4 / 7 + 0.5 * 2 / 7)
    assert math.isclose(parent.distance(child, gc), 1.5 * 4 / 7 + 0.5 * 2 / 7)
    _coefficients(gc, 0.5, 0.5, 0.7)
    assert math.isclose(child.distance(parent, gc), 0.5 * 6 / 7)


def test_compatibility_leaves_out_the_tail_of_the_genome_that_ends_last():
    """
    Stop the walk when the first of two genomes of equal length runs out.

    The other's last gene is not counted. Two genomes of 2 inputs, 2 outputs (pins 1-4, links
    5-8) that each added one link, numbered 9 and 10: D = 1 (the 9), E = 0, and W̄ is the links'
    |Δw| sum over the 8 matches (4 pins, 4 links).
    """
    gc = neat_config(NeatLearnerConfig(), 2, 2).genome_config
    a = SeedGenome(1)
    a.configure_new(gc)
    b = copy_genome(a)
    deltas = [0.2, 0.4, 0.1, 0.5]
    for k, d in zip(b.connections, deltas):
        gene = b.connections[k].copy()
        gene.weight += d
        b.connections[k] = gene
    for genome, key in ((a, (0, 1)), (b, (1, 0))):
        gene = SeedGenome.create_connection(gc, *key, gc.innovation_history.label(key))
        gene.weight, gene.enabled = 0.0, True
        genome.connections[key] = gene
        genome.chromosome = chromosome(genome, 2) + (key,)
        genome.__dict__.pop("_summary", None)
    _coefficients(gc, 1.0, 0.5, 0.4)
    expected = 0.5 * 1 / 9 + 0.4 * sum(deltas) / 8
    assert math.isclose(a.distance(b, gc), expected)
    assert math.isclose(b.distance(a, gc), expected)


def _run(cfg, generations=6, seed=0, fitness=None):
    learner = NeatLearner(cfg, 4, 2, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(generations):
        pop = learner.population()
        learner.tell(fitness(pop) if fitness else [float(rng.integers(0, 6)) for _ in pop])
        learner.next_generation()
    return learner


def test_crossover_probability_sets_the_share_of_crossed_children():
    low = _run(NeatLearnerConfig(p_xover=0.05, population_size=100)).reproduction
    high = _run(NeatLearnerConfig(p_xover=0.35, population_size=100)).reproduction
    share = lambda r: r.crossovers / (r.crossovers + r.clones)  # noqa: E731
    assert share(low) < 0.1 and 0.28 < share(high) < 0.42


def test_add_node_probability_changes_growth():
    """
    Distinct splits made in 8 generations (each one an add-node), over 3 seeds.

    Population 100: about 8 add-nodes per run at 0.01 and 40 at 0.05, fewer distinct splits at
    the higher rate, where genomes often split the same one of the 8 first links.
    """

    def splits(p):
        total = 0
        for seed in range(3):
            learner = _run(NeatLearnerConfig(p_add_node=p, population_size=100), 8, seed)
            history = learner.neat_config.genome_config.innovation_history
            total += sum(1 for k in history.keys() if isinstance(k, int) and k >= 2)
        return total

    low, high = splits(0.01), splits(0.05)
    assert 2 * low < high


def test_copy_best_carries_each_species_best_unchanged():
    for copy_best in (True, False):
        learner = NeatLearner(
            NeatLearnerConfig(copy_best=copy_best, population_size=20), 4, 2, seed=2
        )
        pop = dict(learner.population())
        learner.tell({k: float(k % 7) for k in pop})
        learner.next_generation()
        # the species that reproduced, with their members as speciated before reproducing
        reproduced = learner.species_set.species
        bests = {
            max(members, key=lambda k: (pop[k].fitness, k))
            for sid, members in learner.species_set.last_members.items()
            if sid in reproduced
        }
        new = dict(learner.population())
        assert bests
        if copy_best:
            assert bests <= set(new) and all(new[k] is pop[k] for k in bests)
        else:
            assert not set(pop) & set(new)


def _genes_of(g):
    return (
        {k: (c.weight, c.enabled) for k, c in g.connections.items()},
        {k: (n.bias, n.response) for k, n in g.nodes.items()},
    )


def test_keep_best_ever_puts_the_best_so_far_back():
    """
    The champion's genes are there three generations later only with keepBestEver.

    Without it, an unmutated child of the champion can carry its genes a generation or two
    (a child keeps each gene with chance 1 - pMutation), never for long.
    """
    found = {}
    for keep in (True, False):
        learner = NeatLearner(
            NeatLearnerConfig(copy_best=False, keep_best_ever=keep, population_size=20),
            4, 2, seed=3,
        )  # fmt: skip
        pop = dict(learner.population())
        star = max(pop)
        learner.tell({k: (100.0 if k == star else 1.0) for k in pop})
        learner.next_generation()
        for _ in range(3):  # the live population never scores as high again
            new = learner.population()
            learner.tell([1.0] * len(new))
            learner.next_generation()
        wanted = _genes_of(pop[star])
        found[keep] = sum(_genes_of(g) == wanted for _, g in learner.population())
        if keep:
            assert learner.reproduction.best_ever.fitness == 100.0
    assert found[True] >= 1 and found[False] == 0


def test_survival_threshold_limits_the_parents():
    learner = NeatLearner(
        NeatLearnerConfig(survival_threshold=0.1, copy_best=False, population_size=100),
        4,
        2,
        seed=4,
    )
    pop = dict(learner.population())
    learner.tell({k: float(k) for k in pop})
    learner.next_generation()
    allowed = set()
    for members in learner.species_set.last_members.values():  # as speciated before reproducing
        ranked = sorted(members, key=lambda k: (pop[k].fitness, k), reverse=True)
        allowed |= set(ranked[: max(1, math.ceil(0.1 * len(ranked)))])
    parents = {p for k, _ in learner.population() for p in learner.reproduction.ancestors[k]}
    assert parents <= allowed and len(allowed) < 30
