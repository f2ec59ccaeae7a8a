"""Unit tests of every seed-000 operator against the paper's definitions."""

import numpy as np
import pytest

from thymio_adapt.adapt import genome as gen
from thymio_adapt.adapt.learners.es import ESLearnerConfig as LearningConfig
from thymio_adapt.adapt.learners.es import OnePlusOneES
from thymio_adapt.adapt.memome import (
    MemomeStore,
    PerceptronMemomeSpace,
    random_memome,
    recombine,
    used_weights,
)
from thymio_adapt.records import MemomeBroadcast

SPACE = PerceptronMemomeSpace(7, 4.0)


def memome(i, sender="thymio_1"):
    return MemomeBroadcast(sender, 0, i, (True,) * 7, tuple([float(i % 4)] * 16), 1000.0 + i)


# -- (1+1)-ES ----------------------------------------------------------------------------------
def test_sigma_doubles_on_failure_and_caps_at_max():
    es = OnePlusOneES(LearningConfig(), SPACE)
    assert es.sigma == 1.0
    seen = []
    for _ in range(5):
        es.tell(False)
        seen.append(es.sigma)
    assert seen == [2.0, 4.0, 4.0, 4.0, 4.0]


def test_sigma_resets_to_min_on_success():
    es = OnePlusOneES(LearningConfig(), SPACE)
    es.tell(False)
    es.tell(True)
    assert es.sigma == 0.01
    es.tell(False)
    assert es.sigma == pytest.approx(0.02)


def test_mutation_stays_in_range_and_spares_unused_weights():
    rng = np.random.default_rng(1)
    es = OnePlusOneES(LearningConfig(sigma_initial=4.0), SPACE)
    genome = np.array([1, 0, 1, 0, 1, 0, 0], dtype=bool)
    w = random_memome(rng, 4.0)
    child = es.mutate(w, genome, rng)
    used = used_weights(genome)
    assert np.all(np.abs(child) <= 4.0)
    assert np.array_equal(child[~used], w[~used])
    assert np.all(child[used] != w[used])


# -- memome store and recombination ------------------------------------------------------------
def test_memome_store_is_lifo():
    store = MemomeStore(20)
    for i in range(3):
        store.push(memome(i))
    assert [store.pop().evaluation for _ in range(3)] == [2, 1, 0]


def test_memome_store_forgets_oldest_when_full():
    store = MemomeStore(20)
    for i in range(25):
        store.push(memome(i))
    assert len(store) == 20
    popped = [store.pop().evaluation for _ in range(20)]
    assert popped == list(range(24, 4, -1))


def test_recombination_copies_only_applicable_weights():
    own_genome = np.array([1, 1, 0, 0, 1, 1, 1], dtype=bool)
    sender_genome = np.array([1, 0, 1, 0, 1, 1, 0], dtype=bool)
    own = np.full(16, -1.0)
    received = np.full(16, 2.0)
    out = recombine(own, own_genome, received, sender_genome)
    both = np.array([1, 0, 0, 0, 1, 1, 0], dtype=bool)
    expected_mask = np.concatenate([both, [True], both, [True]])
    assert np.array_equal(out == 2.0, expected_mask)
    assert np.all(out[~expected_mask] == -1.0)
    assert own[0] == -1.0  # the own memome is not modified in place


# -- genome operators --------------------------------------------------------------------------
def test_genome_store_unique_newest_fitness_and_capacity():
    store = gen.GenomeStore(5)
    g = [np.array([(i >> b) & 1 for b in range(7)], dtype=bool) for i in range(7)]
    store.add(g[0], 10.0)
    store.add(g[0], 3.0)
    assert len(store) == 1 and store.items()[0][1] == 3.0
    for i in range(1, 7):
        store.add(g[i], float(i))
    assert len(store) == 5
    kept = {tuple(k) for k, _ in store.items()}
    assert kept == {tuple(x) for x in g[2:7]}  # g0 and g1, heard of longest ago, evicted


def test_tournament_draws_from_store_and_picks_fittest():
    rng = np.random.default_rng(3)
    store = gen.GenomeStore(5)
    genomes = [np.eye(7, dtype=bool)[i] for i in range(5)]
    for i, g in enumerate(genomes):
        store.add(g, float(i))
    members = {tuple(g) for g in genomes}
    wins = [tuple(store.tournament(2, rng)) for _ in range(2000)]
    assert set(wins) <= members
    assert tuple(genomes[0]) not in wins  # the worst can never win a size-2 tournament
    # P(best wins) = P(best drawn) = 2/5 for distinct pairs out of 5
    assert wins.count(tuple(genomes[4])) / len(wins) == pytest.approx(0.4, abs=0.04)
    assert tuple(store.tournament(5, rng)) == tuple(genomes[4])


def test_tournament_on_empty_store_raises():
    with pytest.raises(ValueError):
        gen.GenomeStore(5).tournament(2, np.random.default_rng(0))


def test_uniform_crossover_takes_each_bit_from_a_parent_half_the_time():
    rng = np.random.default_rng(5)
    a, b = np.ones(7, dtype=bool), np.zeros(7, dtype=bool)
    kids = np.array([gen.uniform_crossover(a, b, rng) for _ in range(4000)])
    assert kids.mean() == pytest.approx(0.5, abs=0.03)
    same = np.array([1, 0, 1, 0, 1, 0, 1], dtype=bool)
    assert np.array_equal(gen.uniform_crossover(same, same, rng), same)


def test_bit_flip_rate():
    rng = np.random.default_rng(6)
    g = np.zeros(7, dtype=bool)
    flips = np.array([gen.bit_flip(g, 0.05, rng) for _ in range(20000)])
    assert flips.mean() == pytest.approx(0.05, abs=0.005)
    assert not gen.bit_flip(g, 0.0, rng).any()


def test_random_genome_inactive_chance():
    rng = np.random.default_rng(7)
    gs = np.array([gen.random_genome(rng, 0.3) for _ in range(5000)])
    assert 1 - gs.mean() == pytest.approx(0.3, abs=0.02)
