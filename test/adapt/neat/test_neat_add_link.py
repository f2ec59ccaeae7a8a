"""
Add-link as the seed's NEATMutator.mutateAddLink runs it (NEATMutator.java:185-217).

With chance pAddLink a child tries up to 5 times; each attempt draws a source and a target from
all nodes (inputs, outputs, hidden) and succeeds unless the target is an input or the link
exists. A child of parent P therefore gains a link with chance pAddLink·(1 - (1 - q)^5), q the
share of legal (source, target) pairs among all N² (N nodes, inputs included); the link is
uniform over the legal pairs.
"""

import random
from collections import Counter

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat.genome import MAX_LINK_ATTEMPTS
from thymio_adapt.adapt.neat.reproduction import copy_genome
from thymio_adapt.controllers.neat_network import pack_genome

N_IN, N_OUT = 11, 2
P_FLOOR = 1e-3
LEVELS = (0.01, 0.05, 0.1)


def _learner(p_add_link=0.1, seed=0, generations=0, p_add_node=0.05):
    cfg = NeatLearnerConfig(population_size=60, p_add_link=p_add_link, p_add_node=p_add_node)
    learner = NeatLearner(cfg, N_IN, N_OUT, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(generations):
        learner.tell(rng.integers(0, 6, len(learner.population())).astype(float).tolist())
        learner.next_generation()
    return learner


@pytest.fixture(scope="module")
def parents():
    """Return a first-generation genome and an evolved one with hidden nodes (and the config)."""
    first = _learner().population()[0][1]
    evolved = _learner(seed=1, generations=40)
    big = max((g for _, g in evolved.population()), key=lambda g: len(g.nodes))
    assert len(big.nodes) >= N_OUT + 2
    return {"first": first, "evolved": big}, evolved.neat_config


def _kind(key):
    return "input" if key < 0 else "output" if key < N_OUT else "hidden"


def _legal(genome):
    """Every legal (source, target) pair and the number N of nodes an attempt draws from."""
    nodes = list(range(-N_IN, 0)) + list(genome.nodes)
    legal = [(i, o) for i in nodes for o in nodes if o >= 0 and (i, o) not in genome.connections]
    return legal, len(nodes)


def _seed_rate(genome, p_add_link):
    legal, n = _legal(genome)
    q = len(legal) / n**2
    return p_add_link * (1 - (1 - q) ** MAX_LINK_ATTEMPTS)


def _library_rate(genome, p_add_link):
    """neat-python 2.0's one attempt: target a node gene, source not an output; no output pair."""
    targets = list(genome.nodes)
    sources = list(range(-N_IN, 0)) + [k for k in genome.nodes if k >= N_OUT]
    ok = sum((i, o) not in genome.connections for i in sources for o in targets)
    return p_add_link * ok / (len(sources) * len(targets))


def _added_link(parent, child):
    """Return the link add-link gave ``child`` (both ends already in ``parent``), or None."""
    ends = set(parent.nodes) | set(range(-N_IN, 0))
    new = [k for k in child.connections if k not in parent.connections and set(k) <= ends]
    assert len(new) <= 1
    return new[0] if new else None


@pytest.mark.parametrize("level", LEVELS)
@pytest.mark.parametrize("which", ["first", "evolved"])
def test_add_link_success_per_child_is_the_seeds_rate(parents, which, level):
    """Binomial: the children of one parent that gained a link, against the seed's rule."""
    genomes, config = parents
    parent = genomes[which]
    gc = config.genome_config
    gc.conn_add_prob = level
    try:
        rate = _seed_rate(parent, level)
        n = int(60 / rate)  # about 60 successes expected
        random.seed(int(level * 1000) + len(parent.nodes))
        added = 0
        for _ in range(n):
            child = copy_genome(parent)
            child.mutate(gc)
            added += _added_link(parent, child) is not None
    finally:
        gc.conn_add_prob = 0.1
    assert stats.binomtest(added, n, rate).pvalue > P_FLOOR, (added, n, rate)
    if which == "first":  # neat-python's one attempt never adds a link to a first genome
        assert _library_rate(parent, level) == 0.0 and added > 0


def test_the_new_link_is_uniform_over_the_legal_pairs(parents):
    """
    Chi-square by (source kind, target kind), against the legal pairs of each kind.

    Links from outputs (to outputs and to hidden nodes) and self-links are among them.
    """
    genomes, config = parents
    parent = genomes["evolved"]
    legal, _ = _legal(parent)
    expected_share = Counter((_kind(i), _kind(o)) for i, o in legal)
    random.seed(5)
    seen = Counter()
    selfs = 0
    for _ in range(6000):
        child = copy_genome(parent)
        child.mutate_add_connection(config.genome_config)
        link = _added_link(parent, child)
        if link is not None:
            seen[(_kind(link[0]), _kind(link[1]))] += 1
            selfs += link[0] == link[1]
            assert link in legal and child.connections[link].enabled
            assert -1.0 <= child.connections[link].weight <= 1.0
    kinds = sorted(expected_share)
    total = sum(seen.values())
    exp = np.array([expected_share[k] for k in kinds], float)
    obs = np.array([seen[k] for k in kinds], float)
    assert stats.chisquare(obs, exp / exp.sum() * total).pvalue > P_FLOOR
    assert seen[("output", "hidden")] > 0 and seen[("output", "output")] > 0 and selfs > 0


def test_an_attempt_is_two_draws_and_there_are_five():
    """A genome whose every pair is linked: add-link draws 2 × 5 numbers and adds nothing."""
    learner = _learner()
    gc = learner.neat_config.genome_config
    g = copy_genome(learner.population()[0][1])
    nodes = list(range(-N_IN, 0)) + list(g.nodes)
    for i in nodes:
        for o in g.nodes:
            if (i, o) not in g.connections:
                g.add_connection(gc, i, o, 0.5, True, innovation=10**6 + len(g.connections))
    before = dict(g.connections)
    random.seed(11)
    g.mutate_add_connection(gc)
    after = random.random()
    random.seed(11)
    for _ in range(2 * MAX_LINK_ATTEMPTS):
        random.random()
    assert random.random() == after and g.connections == before


def test_evolution_makes_recurrent_links_from_outputs():
    """Output→hidden links form in a run and are read as the previous step's output value."""
    learner = _learner(seed=3)
    rng = np.random.default_rng(3)
    back = []
    for _ in range(30):
        learner.tell(rng.integers(0, 6, len(learner.population())).astype(float).tolist())
        learner.next_generation()
        back += [g for _, g in learner.population()
                 if any(0 <= i < N_OUT <= o for i, o in g.connections)]
    assert back
    nets = [pack_genome(g, learner.neat_config) for g in back]
    assert any(len(n.commit_src) for n in nets)  # the output's value is kept for the next step
