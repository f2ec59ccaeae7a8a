"""
Crossover and add-node as the seed's NEAT4J runs them.

- ``NEATCrossover.crossOver`` (NEATCrossover.java:33-110): the better parent is the fitter one
  (fewer genes at equal fitness, the first at equal length); each gene the walk over the two
  chromosomes matches comes whole from either with chance 1/2, a gene the walk passes out of
  order (after an add-node) from the better parent; genes of the worse parent alone are
  dropped; no rule disables a link disabled in one parent.
- ``NEATMutator.mutateAddNode`` (NEATMutator.java:219-258): the split link leaves the child.
"""

import random

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat.genome import SeedGenome, chromosome
from thymio_adapt.adapt.neat.reproduction import copy_genome

N_IN, N_OUT = 5, 2


@pytest.fixture(scope="module")
def evolved():
    """Two evolved genomes of one population that share genes and differ in others."""
    cfg = NeatLearnerConfig(population_size=60, p_add_link=0.1, p_add_node=0.05)
    learner = NeatLearner(cfg, N_IN, N_OUT, seed=4)
    rng = np.random.default_rng(4)
    for _ in range(30):
        learner.tell(rng.integers(0, 6, len(learner.population())).astype(float).tolist())
        learner.next_generation()
    genomes = [g for _, g in learner.population()]
    genomes.sort(key=lambda g: -(len(g.nodes) + len(g.connections)))
    a = genomes[0]
    b = max((g for g in genomes[1:] if g.connections.keys() - a.connections.keys()),
            key=lambda g: len(g.connections.keys() & a.connections.keys())
            - abs(len(g.connections) - len(a.connections)) * 0.01)
    ka, kb = a.connections.keys(), b.connections.keys()
    assert ka - kb and kb - ka
    return a, b, learner.neat_config.genome_config


def _cross(p1, p2, gc, seed):
    random.seed(seed)
    child = SeedGenome(999)
    child.configure_crossover(p1, p2, gc)
    return child


def test_the_child_has_the_better_parents_genes_only_each_taken_whole(evolved):
    a, b, gc = evolved
    a, b = copy_genome(a), copy_genome(b)
    a.fitness, b.fitness = 3.0, 1.0
    for seed in range(20):
        child = _cross(b, a, gc, seed)  # order does not matter: a is fitter
        assert list(child.connections) == list(a.connections)
        assert list(child.nodes) == list(a.nodes)
        for kind in ("connections", "nodes"):
            for k, gene in getattr(child, kind).items():
                # the very object of one parent: weight and enabled (bias and sf) together
                assert gene is getattr(a, kind)[k] or gene is getattr(b, kind).get(k)
    b.fitness = 5.0
    assert list(_cross(a, b, gc, 0).connections) == list(b.connections)


def _common_prefix(a, b):
    """Genes at the same place in both chromosomes before they first differ: the walk's matches."""
    out = []
    for ka, kb in zip(chromosome(a, N_OUT), chromosome(b, N_OUT)):
        if ka != kb:
            break
        out.append(ka)
    return out


def test_a_shared_gene_comes_from_either_parent_with_chance_one_half(evolved):
    a, b, gc = evolved
    a, b = copy_genome(a), copy_genome(b)
    a.fitness, b.fitness = 2.0, 1.0
    shared = [k for k in _common_prefix(a, b) if isinstance(k, tuple)
              and vars(a.connections[k]) != vars(b.connections[k])]
    assert len(shared) >= 3
    n = 400
    from_a = dict.fromkeys(shared, 0)
    joint = 0
    for seed in range(n):
        child = _cross(a, b, gc, seed)
        picks = [child.connections[k] is a.connections[k] for k in shared]
        for k, p in zip(shared, picks):
            from_a[k] += p
        joint += picks[0] and picks[1]
    for k in shared:
        assert stats.binomtest(from_a[k], n, 0.5).pvalue > 1e-3
    # independent draws per gene: both from a with chance 1/4
    assert stats.binomtest(joint, n, 0.25).pvalue > 1e-3


def test_genes_after_a_split_are_taken_from_the_better_parent_without_a_draw():
    """
    The walk is NEAT4J's, written for sorted chromosomes and run on unsorted ones.

    An add-node puts a node with a new (large) number in the split link's slot: walking the
    child (better) against its parent, that number is larger than every later gene of the
    parent, so the walk skips them all, the parent's genes run out, and the child's genes after
    the slot are copied from it, though the parent has each of them.
    """
    cfg = NeatLearnerConfig(population_size=20)
    learner = NeatLearner(cfg, N_IN, N_OUT, seed=3)
    gc = learner.neat_config.genome_config
    parent = copy_genome(learner.population()[0][1])
    for seed in range(100):  # a split with genes on both sides of its slot
        child = copy_genome(parent)
        random.seed(seed)
        child.mutate_add_node(gc)
        order = chromosome(child, N_OUT)
        slot = next(i for i, k in enumerate(order) if not isinstance(k, tuple))
        before, after = list(order[:slot]), list(order[slot + 1:-2])
        if len(before) >= 3 and len(after) >= 3:
            break
    assert len(before) >= 3 and len(after) >= 3
    # the parent's own genes for the keys both hold, with other weights, so a pick shows
    for k in before + after:
        gene = parent.connections[k].copy()
        gene.weight += 0.5
        parent.connections[k] = gene
    child.fitness, parent.fitness = 2.0, 1.0
    n = 300
    from_parent = dict.fromkeys(before + after, 0)
    for seed in range(n):
        crossed = _cross(child, parent, gc, seed)
        for k in from_parent:
            from_parent[k] += crossed.connections[k] is parent.connections[k]
    for k in before:
        assert stats.binomtest(from_parent[k], n, 0.5).pvalue > 1e-3
    assert all(from_parent[k] == 0 for k in after)
    assert chromosome(crossed, N_OUT) == order


def test_a_link_disabled_in_one_parent_is_inherited_disabled_half_the_time():
    """No 75 % rule: the enabled flag travels with the gene that is taken."""
    cfg = NeatLearnerConfig(population_size=20)
    learner = NeatLearner(cfg, N_IN, N_OUT, seed=1)
    gc = learner.neat_config.genome_config
    a = copy_genome(learner.population()[0][1])
    b = copy_genome(learner.population()[1][1])
    key = next(iter(a.connections))
    off = a.connections[key].copy()
    off.enabled = False
    a.connections[key] = off
    a.fitness = b.fitness = 1.0  # equal fitness and length: the first parent is the better
    n = 600
    disabled = sum(not _cross(a, b, gc, seed).connections[key].enabled for seed in range(n))
    assert stats.binomtest(disabled, n, 0.5).pvalue > 1e-3
    assert abs(disabled / n - 0.75) > 0.1  # neat-python's rule would give about 0.75


def test_at_equal_fitness_the_parent_with_fewer_genes_is_the_better(evolved):
    a, _, gc = evolved
    small, big = copy_genome(a), copy_genome(a)
    random.seed(2)
    big.mutate_add_node(gc)  # one gene more
    small.fitness = big.fitness = 1.0
    for p1, p2 in ((small, big), (big, small)):
        assert list(_cross(p1, p2, gc, 0).connections) == list(small.connections)


def test_the_split_link_leaves_the_child_and_two_new_links_take_its_place(evolved):
    a, _, gc = evolved
    for seed in range(30):
        child = copy_genome(a)
        random.seed(seed)
        before = dict(child.connections)
        child.mutate_add_node(gc)
        (new_node,) = child.nodes.keys() - a.nodes.keys()
        gone = before.keys() - child.connections.keys()
        assert len(gone) == 1
        (i, o), = gone
        assert before[(i, o)].enabled
        assert (i, new_node) in child.connections and (new_node, o) in child.connections
        assert child.connections[(i, new_node)].weight == 1.0
        assert child.connections[(new_node, o)].weight == before[(i, o)].weight
        assert a.connections[(i, o)].enabled  # the parent keeps its link
        assert len(child.connections) == len(before) + 1
        # NEAT4J's chromosome: the node in the split link's slot, its two links at the end
        order, old = chromosome(child, N_OUT), chromosome(a, N_OUT)
        assert order[:-2] == tuple(new_node if k == (i, o) else k for k in old)
        assert order[-2:] == ((i, new_node), (new_node, o))
