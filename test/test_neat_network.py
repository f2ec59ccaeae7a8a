"""Compiled NEAT networks step exactly like neat-python's FeedForwardNetwork / RecurrentNetwork."""

import numpy as np
import pytest
from neat.nn import FeedForwardNetwork, RecurrentNetwork
from numba import njit

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat.genome import own_genes
from thymio_adapt.controllers.neat_network import (
    ACTIVATIONS,
    AGGREGATIONS,
    NetworkBatch,
    activate_in_batch,
    activate_packed,
    pack_genome,
)

N_IN, N_OUT = 5, 3


@pytest.fixture(scope="module")
def random_genomes():
    """Evolved genomes with hidden nodes, recurrent links, every activation and aggregation."""
    cfg = NeatLearnerConfig(
        population_size=60, p_add_node=0.05, p_add_link=0.1,
        library_overrides={
            "SeedGenome.activation_options": " ".join(ACTIVATIONS),
            "SeedGenome.activation_default": "random",
            "SeedGenome.activation_mutate_rate": 0.3,
            "SeedGenome.aggregation_options": " ".join(AGGREGATIONS),
            "SeedGenome.aggregation_default": "random",
            "SeedGenome.aggregation_mutate_rate": 0.3,
        },
    )  # fmt: skip
    learner = NeatLearner(cfg, N_IN, N_OUT, seed=42)
    rng = np.random.default_rng(0)
    for _ in range(25):
        learner.tell(rng.integers(0, 5, len(learner.population())).astype(float).tolist())
        learner.next_generation()
    genomes = [g for _, g in learner.population()]
    for g in genomes[::2]:  # wide weights and biases so every clamp and branch is exercised
        own_genes(g)  # genomes share unchanged genes (copy on write): edit this one's own
        for c in g.connections.values():
            c.weight = rng.uniform(-4, 4)
        for n in g.nodes.values():
            n.bias, n.response = rng.uniform(-2, 2), rng.uniform(-3, 3)
    return genomes, learner.neat_config


def _compare(genome, config, recurrent, rng, steps=40):
    reference = (RecurrentNetwork if recurrent else FeedForwardNetwork).create(genome, config)
    net = pack_genome(genome, config, recurrent=recurrent)
    state, scratch, out = net.new_state(), net.new_scratch(), np.zeros(N_OUT)
    for _ in range(steps):
        x = rng.uniform(-2, 2, N_IN)
        activate_packed(net, x, state, scratch, out)
        try:
            expected = reference.activate(x.tolist())
        except OverflowError:  # square/cube in a loop diverge: Python raises where floats give inf
            assert not np.all(np.isfinite(state))
            return False
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)
    return True


def test_random_genomes_cover_the_interesting_cases(random_genomes):
    genomes, config = random_genomes
    acts = {n.activation for g in genomes for n in g.nodes.values()}
    aggs = {n.aggregation for g in genomes for n in g.nodes.values()}
    assert len(acts) >= 15 and len(aggs) == len(AGGREGATIONS)
    assert any(len(g.nodes) > N_OUT for g in genomes)
    cyclic = [
        g for g in genomes if any(i == o or (i >= N_OUT and o >= N_OUT) for i, o in g.connections)
    ]
    assert cyclic


@pytest.mark.parametrize("recurrent", [True, False])
def test_compiled_equals_neat_python(random_genomes, recurrent):
    genomes, config = random_genomes
    rng = np.random.default_rng(1)
    complete = sum(_compare(g, config, recurrent, rng) for g in genomes)
    assert complete >= 0.8 * len(genomes)  # most genomes compared over every step


def test_reset_state_restarts_a_recurrent_network(random_genomes):
    genomes, config = random_genomes
    g = max(genomes, key=lambda g: len(g.connections))
    net = pack_genome(g, config)
    state, scratch, out, first = (
        net.new_state(),
        net.new_scratch(),
        np.zeros(N_OUT),
        np.zeros(N_OUT),
    )
    x = np.full(N_IN, 0.3)
    activate_packed(net, x, state, scratch, first)
    for _ in range(5):
        activate_packed(net, x, state, scratch, out)
    state[:] = 0.0
    activate_packed(net, x, state, scratch, out)
    np.testing.assert_array_equal(out, first)


@njit
def _run_batch(arrays, states, scratch, inputs, outputs):
    n_nets = states.shape[0]
    for t in range(inputs.shape[0]):
        for i in range(n_nets):
            activate_in_batch(*arrays, i, inputs[t], states[i], scratch, outputs[t, i])


def test_a_batch_steps_inside_a_numba_loop(random_genomes):
    genomes, config = random_genomes
    nets = [pack_genome(g, config) for g in genomes[:12]]
    batch = NetworkBatch.pack(nets)
    inputs = np.random.default_rng(2).uniform(-1, 1, (30, N_IN))
    outputs = np.zeros((30, len(nets), N_OUT))
    _run_batch(batch.arrays(), batch.new_state(), batch.new_scratch(), inputs, outputs)
    for i, g in enumerate(genomes[:12]):
        reference = RecurrentNetwork.create(g, config)
        for t in range(30):
            try:
                expected = reference.activate(inputs[t].tolist())
            except OverflowError:
                break
            np.testing.assert_allclose(outputs[t, i], expected, rtol=1e-12, atol=1e-12)


def test_an_activation_without_a_compiled_version_is_refused(random_genomes):
    genomes, config = random_genomes
    config.genome_config.add_activation("mine", lambda z: z)
    g = genomes[0]
    net = pack_genome(g, config)
    node = g.nodes[net.slot_keys[net.eval_slot[0]]]  # a node the network evaluates
    old, node.activation = node.activation, "mine"
    try:
        with pytest.raises(ValueError, match="mine"):
            pack_genome(g, config)
    finally:
        node.activation = old
