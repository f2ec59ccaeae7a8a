"""The compiled NEAT controller in the planar world steps exactly like the original's network."""

import numpy as np
import pytest

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat.genome import own_genes
from thymio_adapt.controllers.neat_network import (
    ACTIVATIONS,
    AGGREGATIONS,
    ReferenceNetwork,
    pack_genome,
)
from thymio_adapt.world.planar.neat_controller import (
    neat_controller,
    pack_rows,
    python_wheels,
    row_length,
)
from thymio_adapt.tasks.foraging import ForagingTaskConfig, make_foraging_world

N_IN = 11
MAX_SPEED = 0.2


def _evolved(overrides=None, seed=5, generations=20):
    cfg = NeatLearnerConfig(
        population_size=20, p_add_node=0.05, p_add_link=0.1, library_overrides=overrides or {}
    )
    learner = NeatLearner(cfg, N_IN, 2, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(generations):
        learner.tell(rng.integers(0, 6, len(learner.population())).astype(float).tolist())
        learner.next_generation()
    genomes = sorted((g for _, g in learner.population()), key=lambda g: -len(g.nodes))
    return learner, genomes


@pytest.fixture(scope="module")
def seed_genomes():
    """Return the seed's set-up (NEAT4J's sigmoid, sum), with hidden nodes and recurrent links."""
    for seed in range(6, 40):  # the first seed whose population holds a recurrent genome
        learner, genomes = _evolved(seed=seed)
        kept = [g for g in genomes if len(pack_genome(g, learner.neat_config).commit_src)]
        if kept:
            break
    chosen = kept[:1] + [g for g in genomes if g is not kept[0]][:3]  # values kept between steps
    assert len(chosen[1].nodes) > 2  # hidden nodes exist (the test would be weak otherwise)
    return learner, chosen


@pytest.fixture(scope="module")
def mixed_genomes():
    """Every activation and aggregation neat-python has."""
    return _evolved(
        {
            "SeedGenome.activation_options": " ".join(ACTIVATIONS),
            "SeedGenome.activation_default": "random",
            "SeedGenome.activation_mutate_rate": 0.3,
            "SeedGenome.aggregation_options": " ".join(AGGREGATIONS),
            "SeedGenome.aggregation_default": "random",
            "SeedGenome.aggregation_mutate_rate": 0.3,
        },
        seed=9,
    )


def _compare(learner, genomes, steps=300):
    task = ForagingTaskConfig(command_delay=0)  # each step's command is the one applied
    py_nets = [ReferenceNetwork(g, learner.neat_config) for g in genomes]
    packed = [pack_genome(g, learner.neat_config) for g in genomes]
    params, state = pack_rows(packed, MAX_SPEED)
    assert params.shape[1] == max(row_length(p) for p in packed)  # padded to the longest row
    n = len(genomes)
    w_py = make_foraging_world(task, n, np.random.default_rng(3))
    w_nb = make_foraging_world(task, n, np.random.default_rng(3))
    moved = 0.0
    for _ in range(steps):
        inputs = w_py.read_sensors()
        cmd = np.array([python_wheels(net, inputs[i], MAX_SPEED) for i, net in enumerate(py_nets)])
        w_py.set_wheel_speeds(cmd)
        w_py.step()
        w_nb.run_steps(neat_controller, params, state, 1)
        np.testing.assert_array_equal(w_nb.wheel_speeds, cmd)
        moved = max(moved, float(np.abs(cmd).max()))
    np.testing.assert_array_equal(w_nb.poses(), w_py.poses())
    assert moved > 0.0


@pytest.mark.slow
def test_controller_equals_the_original_network(seed_genomes):
    learner, genomes = seed_genomes
    _compare(learner, genomes)


def test_feed_forward_genomes_step_the_same_way():
    """A feed-forward genome config (no cycles): the same recursion, no value kept."""
    learner, genomes = _evolved({"SeedGenome.feed_forward": "true"}, seed=6)
    nets = [pack_genome(g, learner.neat_config) for g in genomes[:4]]
    assert not any(len(n.commit_src) for n in nets) and any(len(g.nodes) > 2 for g in genomes[:4])
    _compare(learner, genomes[:4], steps=100)


def test_every_activation_and_aggregation(mixed_genomes):
    """
    Test every activation and aggregation, called directly on random inputs.

    Not in the world: outputs of e.g. identity nodes leave [0, 1], and the world would clip such
    commands differently from the held ones.
    """
    learner, genomes = mixed_genomes
    genomes = genomes[:8]
    py_nets = [ReferenceNetwork(g, learner.neat_config) for g in genomes]
    params, state = pack_rows([pack_genome(g, learner.neat_config) for g in genomes], MAX_SPEED)
    rng = np.random.default_rng(1)
    out = np.zeros(2)
    for _ in range(50):
        inputs = rng.random((len(genomes), N_IN))
        for i, net in enumerate(py_nets):
            neat_controller(i, inputs, inputs, params, state, out)
            expected = python_wheels(net, inputs[i], MAX_SPEED)
            np.testing.assert_array_equal(out, expected)


def test_inputs_are_scaled_to_minus_one_one(seed_genomes):
    """
    A network reading only input 0 with weight 1, bias 0 and sigmoid factor -1.

    Wheel = (1/(1 + exp(-(2s − 1))) − 0.5)·2·max.
    """
    learner, genomes = seed_genomes
    g = genomes[-1]
    own_genes(g)  # genomes share genes: edit this one's own
    for c in g.connections.values():
        c.weight = 1.0 if c.key == (-1, 0) else 0.0
        c.enabled = True
    for node in g.nodes.values():
        node.bias, node.response = 0.0, -1.0
    params, state = pack_rows([pack_genome(g, learner.neat_config)], MAX_SPEED)
    w = make_foraging_world(ForagingTaskConfig(command_delay=0), 1, np.random.default_rng(0))
    s = w.read_sensors()[0, 0]
    w.run_steps(neat_controller, params, state, 1)
    expected = (1 / (1 + np.exp(-(2 * s - 1))) - 0.5) * 2 * MAX_SPEED
    assert w.wheel_speeds[0, 0] == pytest.approx(expected, abs=1e-12)
    assert w.wheel_speeds[0, 1] == pytest.approx(0.0, abs=1e-12)  # sigma(0) = 0.5 -> wheel 0
