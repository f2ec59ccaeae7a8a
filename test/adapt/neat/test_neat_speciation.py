"""
Seed 001's speciation as NEAT4J runs it (``SeedSpeciesSet``, ``SeedStagnation``).

First compatible species (not the closest), representatives that are the fittest member so far,
new species for incompatible genomes, removal of empty and extinct species, and a threshold
that steers the species count to specieCount within the seed's bounds.
"""

import statistics

import pytest
from neat.reporting import ReporterSet

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat.serialize import genome_from_dict, genome_to_dict
from thymio_adapt.adapt.neat.speciation import SeedSpeciesSet

CFG = NeatLearnerConfig(population_size=20)  # weight_coeff 0.4, threshold 0.5, change 0.1


def _fitness_of(genome) -> float:
    """Return a deterministic stand-in for a fitness, with ties (like puck counts)."""
    return float(int(abs(sum(c.weight for c in genome.connections.values() if c.enabled)) * 3) % 5)


@pytest.fixture(scope="module")
def make():
    """
    Return a factory of genomes of one structure, every weight ``w``: δ = 0.4·|Δw| between two.

    Also the learner whose config they belong to. NEAT4J's W̄ divides the links' weight
    differences by every matching gene, the 6 pins among them (4 inputs, 2 outputs, 8 links):
    the weights are ``w`` times 14/8, so that δ = 0.4·(8/14)·(14/8)·|Δw|.
    """
    learner = NeatLearner(CFG, 4, 2, seed=0)
    base = genome_to_dict(learner.population()[0][1])
    gc = learner.neat_config.genome_config
    keys = iter(range(10_000, 1_000_000))
    links = len(base["connections"])
    scale = (links + gc.num_inputs + gc.num_outputs) / links

    def genome(w, fitness):
        d = dict(base, connections=[dict(c, weight=w * scale) for c in base["connections"]])
        g = genome_from_dict(d, gc, key=next(keys))
        g.fitness = float(fitness)
        return g

    return genome, learner


def _species_set(learner, threshold=0.5):
    s = SeedSpeciesSet(learner.neat_config.species_set_config, ReporterSet())
    s.threshold = threshold
    return s


def _speciate(s, learner, genomes, generation=0):
    s.speciate(learner.neat_config, {g.key: g for g in genomes}, generation)
    return [s.genome_to_species[g.key] for g in genomes]


def test_distance_of_the_made_genomes(make):
    genome, learner = make
    a, b = genome(0.0, 1), genome(1.0, 1)
    assert a.distance(b, learner.neat_config.genome_config) == pytest.approx(0.4)


def test_an_incompatible_genome_founds_a_new_species(make):
    genome, learner = make
    s = _species_set(learner)
    first = _speciate(s, learner, [genome(0.0, 1), genome(0.5, 1)])  # δ 0.2 < 0.5
    assert first[0] == first[1] and len(s.species) == 1
    # δ to the one representative: 0.4·2 = 0.8 and 0.4·1.5 = 0.6, both ≥ 0.5, and 1.4 from
    # each other: two new species, the old one left empty (it is not given its closest genome)
    labels = _speciate(s, learner, [genome(2.0, 1), genome(-1.5, 1)], 1)
    assert first[0] < labels[0] < labels[1] and not s.species[first[0]].members
    assert s.species[labels[0]].created == 1


def test_a_genome_joins_the_first_compatible_species_not_the_closest(make):
    genome, learner = make
    s = _species_set(learner)
    founders = _speciate(s, learner, [genome(0.0, 5), genome(1.3, 5)])  # δ 0.52: two species
    assert founders[0] < founders[1]
    # 1.1 is 0.44 from the first representative and 0.08 from the second: the first, in order
    labels = _speciate(s, learner, [genome(1.1, 1), genome(0.0, 1)], 1)
    assert labels == [founders[0], founders[0]] and not s.species[founders[1]].members


def test_the_representative_is_the_fittest_member_so_far_and_changes_at_once(make):
    genome, learner = make
    s = _species_set(learner)
    (sid,) = set(_speciate(s, learner, [genome(0.0, 3)]))
    # 1.0 (δ 0.4) joins and, fitter, represents the species for the genomes after it: 2.0 is 0.4
    # from it (0.8 from the founder) and joins; -1.0 (0.8 from the new representative) does not
    fitter = genome(1.0, 4)
    labels = _speciate(s, learner, [fitter, genome(2.0, 1), genome(-1.0, 1)], 1)
    assert labels[:2] == [sid, sid] and labels[2] != sid
    rep = s.species[sid].representative
    assert rep is not fitter and rep.fitness == 4.0 and rep.connections == fitter.connections
    # not reset by a generation of weaker members
    _speciate(s, learner, [genome(1.2, 0), genome(0.9, 2)], 2)
    assert s.species[sid].representative.fitness == 4.0


def test_empty_species_are_removed_unless_they_hold_the_champion(make):
    genome, learner = make
    for champion in (False, True):
        s = _species_set(learner)
        a, b = _speciate(s, learner, [genome(0.0, 2), genome(3.0, 2)])
        _speciate(s, learner, [genome(0.1, 1), genome(0.2, 3)], 1)  # nothing near b
        assert not s.species[b].members and set(s.species[a].members)
        stag = learner.reproduction.stagnation
        stag.champion_species = b if champion else a
        removed = {sid: r for sid, _, r in stag.update(s, 1)}
        assert removed == {a: False, b: True}  # b is never given to reproduction
        assert (b in s.dormant) is champion  # spared: still listed, tried again
        if champion:  # spared empty, it is extinct at the next reset (Specie.resetSpecie)
            _speciate(s, learner, [genome(3.1, 1)], 2)
            assert s.genome_to_species[max(s.genome_to_species)] == b and s.species[b].extinct


def test_a_species_given_no_offspring_is_extinct_and_takes_its_genomes_with_it(make):
    """NEAT4J: GA.spawn marks it extinct; at the next speciation it is tried as any other."""
    genome, learner = make
    s = _species_set(learner)
    a, b = _speciate(s, learner, [genome(0.0, 2), genome(3.0, 2)])
    stag = learner.reproduction.stagnation
    stag.champion_species = a
    stag.update(s, 0)
    survivors = {a: s.species[a]}
    s.species = survivors  # the reproduction gave b no offspring
    s.reproduced({}, {}, {})
    assert s.dormant[b].extinct and s.valid_count == 1
    labels = _speciate(s, learner, [genome(0.0, 1), genome(3.1, 1)], 1)
    assert labels == [a, b]  # joins the extinct species, not a new one
    removed = {sid: r for sid, _, r in stag.update(s, 1)}
    assert removed == {a: False, b: True}


def test_threshold_steps_and_bounds(make):
    _, learner = make
    s = _species_set(learner, threshold=0.5)  # target 6, change 0.1
    for count, expected in ((9, 0.6), (6, 0.6), (5, 0.5)):
        s.adapt_threshold(count)
        assert s.threshold == pytest.approx(expected)
    for _ in range(1000):  # no upper bound (GA.runEvolutionCycle 259-260)
        s.adapt_threshold(7)
    assert s.threshold == pytest.approx(100.5)
    lowest = []
    for _ in range(2000):  # lowered only while above the step, so never to 0 or below
        s.adapt_threshold(1)
        lowest.append(s.threshold)
    assert 0 < min(lowest) <= 0.1 and lowest[-1] == lowest[-2] == min(lowest)
    assert s.species_set_config.compatibility_threshold == s.threshold
    # in a run, species merge once the threshold is high, so it comes down again
    _, thresholds, _ = _run(60, 3, 60)
    assert max(thresholds) < 2.0 and any(b < a for a, b in zip(thresholds, thresholds[1:]))
    fixed = SeedSpeciesSet(
        SeedSpeciesSet.parse_config(
            {"compatibility_threshold": "0.5", "threshold_change": "0",
             "target_species_count": "6"}
        ),
        ReporterSet(),
    )
    for count in (1, 12):
        fixed.adapt_threshold(count)
    assert fixed.threshold == 0.5


def _run(size, target, generations, seed=1):
    learner = NeatLearner(
        NeatLearnerConfig(population_size=size, species_count=target), 4, 2, seed=seed
    )
    counts, thresholds = [], []
    for _ in range(generations):
        learner.tell([_fitness_of(g) for _, g in learner.population()])
        learner.next_generation()
        # species of the population about to be evaluated: those that reproduced
        counts.append(len(set(learner.species_set.genome_to_species.values())))
        thresholds.append(learner.compatibility_threshold)
    return counts, thresholds, learner


@pytest.mark.parametrize("size", [60, 100])
def test_the_species_count_follows_the_target_level(size):
    medians = []
    for target in (3, 6, 9):
        counts, thresholds, _ = _run(size, target, 120)
        median = statistics.median(counts[60:])
        assert abs(median - target) <= 1.5, (target, median, counts)
        # the threshold settles instead of climbing by a step every generation
        assert max(thresholds[60:]) < 2.0 and min(thresholds) > 0
        medians.append(median)
    assert medians[0] + 2 <= medians[1] and medians[1] + 2 <= medians[2]


def test_the_threshold_is_steered_by_the_valid_species_after_reproduction():
    """GA.runEvolutionCycle: valid species = those given offspring (+ the champion's)."""
    learner = NeatLearner(NeatLearnerConfig(population_size=60, species_count=6), 4, 2, seed=4)
    change = 0.1
    seen = set()
    for _ in range(40):
        before = learner.compatibility_threshold
        learner.tell([_fitness_of(g) for _, g in learner.population()])
        learner.next_generation()
        s = learner.species_set
        reproduced = len(s.species)
        assert s.valid_count in (reproduced, reproduced + 1)
        step = round((learner.compatibility_threshold - before) / change)
        if s.valid_count > 6:
            assert step == 1
        elif s.valid_count < 6 and before > change:
            assert step == -1
        else:
            assert step == 0
        seen.add(step)
    assert seen == {-1, 0, 1}


def test_between_speciations_a_genome_has_its_first_parents_species():
    learner = NeatLearner(NeatLearnerConfig(population_size=20), 4, 2, seed=5)
    species = learner.species_set
    assert species.genome_to_species == {}  # the seed's -1 before any speciation
    for _ in range(5):
        learner.tell([_fitness_of(g) for _, g in learner.population()])
        learner.next_generation()
        speciated = {k: sid for sid, keys in species.last_members.items() for k in keys}
        ancestors = learner.reproduction.ancestors
        for key, _ in learner.population():
            parent = key if key in speciated else ancestors[key][0]
            assert species.genome_to_species[key] == speciated[parent]
            assert key in species.species[species.get_species_id(key)].members


@pytest.mark.slow
def test_every_generation_is_a_whole_population_when_every_species_stagnates():
    """Config 1 of the paper's design (population 60) once lost all species: 1 genome evaluated."""
    from collections import Counter

    from thymio_adapt.studies.seed001.bench import _design_cfg
    from thymio_adapt.studies.seed001.runner import run_r2r

    res = run_r2r(_design_cfg(1, 1, 4000, "seed001_quick"))
    per_generation = Counter(r.generation for r in res.records)
    assert set(per_generation.values()) == {60}, per_generation
    assert len(res.records) == 67 * 60
