"""
Compiled NEAT networks step as the seed's NEAT4J network does (NEATNeuralNet, NEATNeuron).

Against :class:`ReferenceNetwork` (the original's recursion transcribed) on evolved genomes, and
against hand computations: the neuron, a chain of hidden nodes computed in one step, a recurrent
read between two evaluations of one node, the first genomes' links.
"""

import math

import numpy as np
import pytest
from numba import njit
from scipy import stats

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat.genome import SeedGenome, own_genes
from thymio_adapt.adapt.neat.params import neat_config
from thymio_adapt.controllers.neat_network import (
    ACTIVATIONS,
    AGGREGATIONS,
    NetworkBatch,
    ReferenceNetwork,
    activate_in_batch,
    activate_packed,
    pack_genome,
)

N_IN, N_OUT = 5, 3
MIXED = {
    "SeedGenome.activation_options": " ".join(ACTIVATIONS),
    "SeedGenome.activation_default": "random",
    "SeedGenome.activation_mutate_rate": 0.3,
    "SeedGenome.aggregation_options": " ".join(AGGREGATIONS),
    "SeedGenome.aggregation_default": "random",
    "SeedGenome.aggregation_mutate_rate": 0.3,
}


def _evolve(overrides, seed, generations=25):
    cfg = NeatLearnerConfig(
        population_size=60, p_add_node=0.05, p_add_link=0.1, library_overrides=overrides
    )
    learner = NeatLearner(cfg, N_IN, N_OUT, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(generations):
        learner.tell(rng.integers(0, 5, len(learner.population())).astype(float).tolist())
        learner.next_generation()
    return [g for _, g in learner.population()], learner.neat_config


@pytest.fixture(scope="module")
def random_genomes():
    """Evolved genomes with hidden nodes, recurrent links, every activation and aggregation."""
    genomes, config = _evolve(MIXED, 42)
    rng = np.random.default_rng(0)
    for g in genomes[1::4]:  # disabled links (the seed's mutation never disables one)
        own_genes(g)
        for c in list(g.connections.values())[::3]:
            c.enabled = False
    for g in genomes[::2]:  # wide weights and biases so every clamp and branch is exercised
        own_genes(g)  # genomes share unchanged genes (copy on write): edit this one's own
        for c in g.connections.values():
            c.weight = rng.uniform(-4, 4)
        for n in g.nodes.values():
            n.bias, n.response = rng.uniform(-2, 2), rng.uniform(-3, 3)
    return genomes, config


@pytest.fixture(scope="module")
def seed_genomes():
    """Return genomes of the seed's set-up: every node NEAT4J's sigmoid of a sum."""
    return _evolve({}, 7, generations=40)


def _compare(genome, config, rng, steps=40):
    reference = ReferenceNetwork(genome, config)
    net = pack_genome(genome, config)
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


def _cyclic(g):
    return any(i == o or (i >= 0 and o >= 0 and (o, i) in g.connections) or (0 <= i < N_OUT <= o)
               for i, o in g.connections)


def test_random_genomes_cover_the_interesting_cases(random_genomes, seed_genomes):
    genomes, config = random_genomes
    acts = {n.activation for g in genomes for n in g.nodes.values()}
    aggs = {n.aggregation for g in genomes for n in g.nodes.values()}
    assert len(acts) >= 15 and len(aggs) == len(AGGREGATIONS)
    seed, seed_config = seed_genomes
    for gs in (genomes, seed):
        assert any(len(g.nodes) > N_OUT for g in gs)
        assert any(_cyclic(g) for g in gs)
        assert any(0 <= i < N_OUT <= o for g in gs for i, o in g.connections)  # output -> hidden
    assert any(not c.enabled for g in genomes for c in g.connections.values())
    # the seed's genomes hold hidden tanh nodes under sigmoid outputs, and no disabled link
    # (the split link leaves the child; nothing toggles links)
    assert {n.activation for g in seed for k, n in g.nodes.items() if k >= N_OUT} == {
        "neat4j_tanh"
    }
    assert all(c.enabled for g in seed for c in g.connections.values())
    # a node evaluated twice in one step with different reads (the un-memoised recursion)
    assert any(
        len(set(net.eval_keys)) < net.n_eval
        for net in (pack_genome(g, c) for gs, c in ((genomes, config), (seed, seed_config))
                    for g in gs)
    )


def test_compiled_equals_the_original_recursion(random_genomes, seed_genomes):
    rng = np.random.default_rng(1)
    genomes, config = random_genomes
    complete = sum(_compare(g, config, rng) for g in genomes)
    assert complete >= 0.8 * len(genomes)  # most genomes compared over every step
    genomes, config = seed_genomes
    assert all(_compare(g, config, rng) for g in genomes)


def _genome(links, hidden=(), n_in=2, n_out=1, bias=0.0, sf=1.0):
    """Build a genome by hand: ``links`` [(in, out, weight, enabled)], every node (bias, sf)."""
    config = neat_config(NeatLearnerConfig(), n_in, n_out)
    gc = config.genome_config
    g = SeedGenome(1)
    for k in (*range(n_out), *hidden):
        g.nodes[k] = SeedGenome.create_node(gc, k)
        g.nodes[k].bias, g.nodes[k].response = bias, sf
    for n, (i, o, w, on) in enumerate(links):
        g.add_connection(gc, i, o, w, on, innovation=n + 1)
    return g, config


def _step(genome, config, inputs):
    net = pack_genome(genome, config)
    state, scratch = net.new_state(), net.new_scratch()
    out = np.zeros(len(config.genome_config.output_keys))
    outs = []
    for x in inputs:
        activate_packed(net, np.asarray(x, float), state, scratch, out)
        outs.append(out.copy())
    return np.array(outs)


def test_the_neuron_is_neat4j_sigmoid_of_the_sum_minus_the_bias():
    """1/(1+exp(sf·(Σ - b))) (NEATNeuron.java:89-90, SigmoidFunction.java:29), by hand."""
    for sf, b in ((0.5, 0.25), (-0.8, -0.4), (1.0, 0.1), (-0.3, 0.9)):
        g, config = _genome([(-1, 0, 1.0, True), (-2, 0, -2.0, True)], bias=b, sf=sf)
        assert g.nodes[0].activation == "neat4j_sigmoid"
        for x1, x2 in ((0.5, 0.25), (-1.0, 1.0), (0.3, -0.7)):
            total = 1.0 * x1 - 2.0 * x2
            expected = 1.0 / (1.0 + math.exp(sf * (total - b)))
            assert _step(g, config, [(x1, x2)])[0, 0] == pytest.approx(expected, abs=1e-15)
            # neat-python's 1/(1+exp(-5·(b + sf·Σ))) differs
            assert expected != pytest.approx(1.0 / (1.0 + math.exp(-5 * (b + sf * total))))


def _tanh_clamped(x):
    return -1.0 if x < -20 else 1.0 if x > 20 else math.tanh(x)


def test_a_hidden_neuron_is_tanh_of_the_sum_minus_the_bias_and_ignores_sf():
    """tanh(Σ - b), ±1 beyond ±20 (NEATNeuralNet.java:183-194, TanhFunction.java:17-24)."""
    h = 10
    links = [(-1, 0, 0.3, False), (-1, h, 1.5, True), (-2, h, -0.5, True), (h, 0, 2.0, True)]
    outs = {}
    for hidden_sf in (-1.3, 0.7):
        g, config = _genome(links, hidden=(h,), bias=0.2, sf=-1.1)
        g.nodes[h].activation = "neat4j_tanh"
        g.nodes[h].response = hidden_sf
        xs = [(0.5, 0.25), (-1.0, 1.0), (0.9, -0.7), (30.0, -10.0), (-30.0, 10.0)]
        outs[hidden_sf] = _step(g, config, xs)
        for t, (x1, x2) in enumerate(xs):
            hv = _tanh_clamped(1.5 * x1 - 0.5 * x2 - 0.2)
            expected = 1.0 / (1.0 + math.exp(-1.1 * (2.0 * hv - 0.2)))
            assert outs[hidden_sf][t, 0] == pytest.approx(expected, abs=1e-14)
        # beyond the clamp the hidden value is exactly ±1: the output is the sigmoid of ±2 - b
        assert outs[hidden_sf][3, 0] == pytest.approx(1 / (1 + math.exp(-1.1 * (2.0 - 0.2))))
        # a sigmoid hidden node gives another output
        g.nodes[h].activation = "neat4j_sigmoid"
        assert _step(g, config, xs[:1])[0, 0] != pytest.approx(outs[hidden_sf][0, 0], abs=1e-6)
    np.testing.assert_array_equal(outs[-1.3], outs[0.7])


def test_a_new_node_gets_the_hidden_activation_and_outputs_keep_the_sigmoid():
    """mutate_add_node sets ``hidden_activation`` (tanh by default; sigmoid as the control)."""
    import random

    for overrides, expected in (({}, "neat4j_tanh"),
                                ({"SeedGenome.hidden_activation": "neat4j_sigmoid"},
                                 "neat4j_sigmoid")):  # fmt: skip
        config = neat_config(NeatLearnerConfig(library_overrides=overrides), 2, 1)
        gc = config.genome_config
        g = SeedGenome(1)
        g.configure_new(gc)
        random.seed(3)
        g.mutate_add_node(gc)
        hidden = [k for k in g.nodes if k not in gc.output_keys]
        assert len(hidden) == 1
        assert g.nodes[hidden[0]].activation == expected
        assert all(g.nodes[k].activation == "neat4j_sigmoid" for k in gc.output_keys)
    with pytest.raises(Exception, match="hidden_activation 'nope' is not an activation"):
        neat_config(NeatLearnerConfig(library_overrides={"SeedGenome.hidden_activation": "nope"}),
                    2, 1)


def test_an_output_without_enabled_links_gives_minus_one():
    g, config = _genome([(-1, 0, 1.0, False), (-2, 0, 0.5, False)])
    np.testing.assert_array_equal(_step(g, config, [(0.3, 0.1), (0.9, -0.2)]), [[-1.0], [-1.0]])


def test_a_chain_of_hidden_nodes_is_computed_in_one_step():
    """Input -> h1 -> h2 -> h3 -> output: the first step's output already depends on the input."""
    h1, h2, h3 = 10, 11, 12
    links = [(-1, 0, 0.7, False), (-1, h1, 1.5, True), (h1, h2, -2.0, True),
             (h2, h3, 1.2, True), (h3, 0, 0.9, True)]  # fmt: skip
    g, config = _genome(links, hidden=(h1, h2, h3), bias=0.1, sf=-1.3)

    def f(total):
        return 1.0 / (1.0 + math.exp(-1.3 * (total - 0.1)))

    for x in (-0.8, 0.2, 0.9):
        expected = f(0.9 * f(1.2 * f(-2.0 * f(1.5 * x))))
        outs = _step(g, config, [(x, 0.0), (x, 0.0)])
        assert outs[0, 0] == pytest.approx(expected, abs=1e-15)
        assert outs[1, 0] == outs[0, 0]  # nothing recurrent: every step the same


def test_a_recurrent_read_between_two_evaluations_of_one_node():
    """
    Outputs 0 and 1 both read h; h reads the input and output 0 (a recurrent link).

    Output 0's recursion evaluates h with output 0's previous value; output 1's recursion then
    evaluates h again, now with output 0's value of this step (NEATNeuralNet.java:91-99).
    """
    h = 10
    links = [(-1, h, 1.0, True), (0, h, 2.0, True), (h, 0, 1.5, True), (h, 1, -1.0, True)]
    g, config = _genome(links, hidden=(h,), n_in=1, n_out=2, bias=0.2, sf=-2.0)

    def f(total):
        return 1.0 / (1.0 + math.exp(-2.0 * (total - 0.2)))

    prev_o0 = 0.0
    outs = _step(g, config, [(0.5,), (-0.3,), (0.8,)])
    for t, x in enumerate((0.5, -0.3, 0.8)):
        o0 = f(1.5 * f(x + 2.0 * prev_o0))
        o1 = f(-1.0 * f(x + 2.0 * o0))
        np.testing.assert_allclose(outs[t], [o0, o1], rtol=0, atol=1e-15)
        prev_o0 = o0
    net = pack_genome(g, config)
    assert net.eval_keys.count(h) == 2


def test_generation_zero_links_every_input_to_every_output_and_nothing_else():
    """
    InnovationDatabase.initialiseInnovations (no self-links, no bias node).

    NEATPopulation4J.individualFromTemplate: b uniform [0, 1), sf uniform [-1, 1), weights uniform
    [-1, 1), each drawn per individual.
    """
    learner = NeatLearner(NeatLearnerConfig(population_size=100), 11, 2, seed=3)
    genomes = [g for _, g in learner.population()]
    wanted = {(i, o) for i in range(-11, 0) for o in (0, 1)}
    for g in genomes:
        assert set(g.connections) == wanted and len(g.connections) == 22
        assert all(c.enabled for c in g.connections.values())
        assert set(g.nodes) == {0, 1}
    bias = [n.bias for g in genomes for n in g.nodes.values()]
    sf = [n.response for g in genomes for n in g.nodes.values()]
    weights = [c.weight for g in genomes for c in g.connections.values()]
    assert stats.kstest(bias, stats.uniform(0, 1).cdf).pvalue > 1e-3
    assert stats.kstest(sf, stats.uniform(-1, 2).cdf).pvalue > 1e-3
    assert stats.kstest(weights, stats.uniform(-1, 2).cdf).pvalue > 1e-3


def test_reset_state_restarts_a_recurrent_network(seed_genomes):
    genomes, config = seed_genomes
    g = max(genomes, key=lambda g: len(pack_genome(g, config).commit_src))
    net = pack_genome(g, config)
    assert len(net.commit_src)  # values are kept from step to step
    state, scratch, out, first = (
        net.new_state(), net.new_scratch(), np.zeros(N_OUT), np.zeros(N_OUT)
    )  # fmt: skip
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
        reference = ReferenceNetwork(g, config)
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
    node = g.nodes[net.eval_keys[0]]  # a node the network evaluates
    old, node.activation = node.activation, "mine"
    try:
        with pytest.raises(ValueError, match="mine"):
            pack_genome(g, config)
    finally:
        node.activation = old


def test_neat_pythons_own_networks_refuse_the_seeds_neuron(seed_genomes):
    from neat.nn import RecurrentNetwork

    genomes, config = seed_genomes
    with pytest.raises(TypeError, match="neat4j_(sigmoid|tanh)"):
        RecurrentNetwork.create(genomes[0], config).activate([0.0] * N_IN)
