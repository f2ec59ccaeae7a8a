"""
The DLES genome: a body CPPN (4 -> 6) and a controller CPPN (4 -> 1) on one neat-python genome.

Built on neat-python's plug-in points: ``CppnGenome`` is a ``DefaultGenome`` whose config registers
the nn2 CPPN activation functions and hands out node ids that never collide with ids already in
the genome (genomes come back from learners with ids from their own ranges); ``DualCppnGenome``
holds one ``CppnGenome`` per CPPN and routes crossover, mutation and distance to each.
Genomes travel and are checkpointed as plain dicts (:func:`cppn_to_dict` / :func:`dual_to_dict`).

May import neat-python, the project's ``config``, ``robots.modular.cppn`` (activation maths) and
``adapt.neat.params`` (INI text to ``neat.Config``).
"""

from __future__ import annotations

import math
from itertools import count

import neat
from neat.genome import DefaultGenome, DefaultGenomeConfig

from thymio_adapt.adapt.neat.params import config_from_text
from thymio_adapt.robots.modular.cppn import CPPN_ACTIVATIONS

from thymio_adapt.studies.seed002.config import DlesNeatConfig

BODY_INPUTS, BODY_OUTPUTS = (
    4,
    6,
)  # P: x, y, z, d -> skeleton, wheel, sensor, joint, caster, orientation
BRAIN_INPUTS, BRAIN_OUTPUTS = (
    4,
    1,
)  # substrate (x1, y1, x2, y2) -> weight (MNEAT query_weights_only)


def _scalar(name):
    f = CPPN_ACTIVATIONS[name]

    def act(z: float) -> float:
        return float(f(z))

    act.__name__ = name
    return act


class CppnGenomeConfig(DefaultGenomeConfig):

    def __init__(self, params, section_name="CppnGenome"):
        super().__init__(params, section_name)
        for name in CPPN_ACTIVATIONS:
            self.add_activation(name, _scalar(name))

    def get_new_node_key(self, node_dict):
        if self.node_indexer is None:
            self.node_indexer = count(max([self.num_outputs, *(k + 1 for k in node_dict)]))
        new_id = next(self.node_indexer)
        while new_id in node_dict:  # ids from another range (a learner's) may already be present
            new_id = next(self.node_indexer)
        return new_id

    def reserve_node_ids(self, genome) -> None:
        """Advance the id counter past every node id in ``genome`` (after importing one)."""
        top = max([self.num_outputs - 1, *genome.nodes]) + 1
        nxt = 0 if self.node_indexer is None else next(self.node_indexer)
        self.node_indexer = count(max(top, nxt))


class CppnGenome(DefaultGenome):

    @classmethod
    def parse_config(cls, param_dict):
        param_dict = dict(param_dict)
        param_dict["node_gene_type"] = neat.genes.DefaultNodeGene
        param_dict["connection_gene_type"] = neat.genes.DefaultConnectionGene
        return CppnGenomeConfig(param_dict, "CppnGenome")


class DualCppnGenomeConfig:
    """Two CppnGenome configs from one parameter section; the innovation tracker is shared."""

    def __init__(self, params):
        body = dict(params, num_inputs=str(BODY_INPUTS), num_outputs=str(BODY_OUTPUTS))
        brain = dict(params, num_inputs=str(BRAIN_INPUTS), num_outputs=str(BRAIN_OUTPUTS))
        self.body = CppnGenome.parse_config(body)
        self.brain = CppnGenome.parse_config(brain)
        self._tracker = None

    @property
    def innovation_tracker(self):
        return self._tracker

    @innovation_tracker.setter
    def innovation_tracker(self, tracker):
        self._tracker = tracker
        self.body.innovation_tracker = tracker
        self.brain.innovation_tracker = tracker

    def save(self, f):
        self.body.save(f)


class DualCppnGenome:
    """One individual of the outer loop: ``body`` and ``brain`` CPPN genomes."""

    def __init__(self, key):
        self.key = key
        self.body = CppnGenome(key)
        self.brain = CppnGenome(key)
        self.fitness = None

    @classmethod
    def parse_config(cls, param_dict):
        return DualCppnGenomeConfig(param_dict)

    @classmethod
    def write_config(cls, f, config):
        config.save(f)

    def configure_new(self, config):
        self.body.configure_new(config.body)
        self.brain.configure_new(config.brain)

    def configure_crossover(self, genome1, genome2, config):
        for g in (genome1, genome2):
            g.body.fitness = g.brain.fitness = g.fitness
        self.body.configure_crossover(genome1.body, genome2.body, config.body)
        self.brain.configure_crossover(genome1.brain, genome2.brain, config.brain)

    def mutate(self, config):
        self.body.mutate(config.body)
        self.brain.mutate(config.brain)

    def distance(self, other, config):
        return self.body.distance(other.body, config.body) + self.brain.distance(
            other.brain, config.brain
        )

    def size(self):
        b, c = self.body.size(), self.brain.size()
        return b[0] + c[0], b[1] + c[1]


# --- neat.Config from our settings
# ----------------------------------------------------------------


def genome_params(n: DlesNeatConfig) -> dict[str, object]:
    r = n.weight_range
    return {
        "feed_forward": True,
        "num_hidden": 0,
        "initial_connection": "full_direct",
        "compatibility_disjoint_coefficient": 1.0,
        "compatibility_weight_coefficient": 0.5,
        "conn_add_prob": n.conn_add_prob,
        "conn_delete_prob": n.conn_delete_prob,
        "node_add_prob": n.node_add_prob,
        "node_delete_prob": n.node_delete_prob,
        "activation_default": "random",
        "activation_mutate_rate": n.activation_mutate_rate,
        "activation_options": " ".join(CPPN_ACTIVATIONS),
        "aggregation_default": "sum",
        "aggregation_mutate_rate": 0.0,
        "aggregation_options": "sum",
        "bias_init_mean": 0.0,
        "bias_init_stdev": 1.0,
        "bias_max_value": r,
        "bias_min_value": -r,
        "bias_mutate_power": n.weight_mutate_power,
        "bias_mutate_rate": n.weight_mutate_rate,
        "bias_replace_rate": 0.0,
        "response_init_mean": 1.0,
        "response_init_stdev": 0.0,
        "response_max_value": 1.0,
        "response_min_value": 1.0,
        "response_mutate_power": 0.0,
        "response_mutate_rate": 0.0,
        "response_replace_rate": 0.0,
        "weight_init_mean": 0.0,
        "weight_init_stdev": 1.0,
        "weight_max_value": r,
        "weight_min_value": -r,
        "weight_mutate_power": n.weight_mutate_power,
        "weight_mutate_rate": n.weight_mutate_rate,
        "weight_replace_rate": 0.0,
        "enabled_default": True,
        "enabled_mutate_rate": 0.01,
    }


def config_text(
    genome_section: str, pop_size: int, n: DlesNeatConfig, extra: dict | None = None
) -> str:
    lines = [
        "[NEAT]",
        "fitness_criterion = max",
        "fitness_threshold = 1e9",
        "no_fitness_termination = True",
        "reset_on_extinction = True",
        f"pop_size = {pop_size}",
        "",
        f"[{genome_section}]",
    ]
    for k, v in {**genome_params(n), **(extra or {})}.items():
        lines.append(f"{k} = {v}")
    lines += [
        "",
        "[DefaultSpeciesSet]",
        f"compatibility_threshold = {n.compatibility_threshold}",
        "",
        "[DefaultStagnation]",
        "species_fitness_func = max",
        f"max_stagnation = {n.max_stagnation}",
        "species_elitism = 1",
        "",
        "[DefaultReproduction]",
        f"elitism = {n.elitism}",
        f"survival_threshold = {n.survival_threshold}",
        "min_species_size = 1",
        "",
    ]
    return "\n".join(lines)


def _neat_config(genome_type, text: str) -> neat.Config:
    return config_from_text(
        text, genome_type, neat.DefaultReproduction, neat.DefaultSpeciesSet, neat.DefaultStagnation
    )


def outer_config(n: DlesNeatConfig, pop_size: int) -> neat.Config:
    """Config of the outer loop (body + controller CPPN on one genome)."""
    return _neat_config(DualCppnGenome, config_text("DualCppnGenome", pop_size, n))


def inner_config(n: DlesNeatConfig, pop_size: int) -> neat.Config:
    """Config of a learner's population (controller CPPNs only)."""
    extra = {"num_inputs": BRAIN_INPUTS, "num_outputs": BRAIN_OUTPUTS}
    return _neat_config(CppnGenome, config_text("CppnGenome", pop_size, n, extra))


# --- plain data --------------------------------------------------------------------------------


def cppn_to_dict(g) -> dict:
    return {
        "nodes": [
            [int(k), float(n.bias), float(n.response), str(n.activation), str(n.aggregation)]
            for k, n in sorted(g.nodes.items())
        ],
        "connections": [
            [int(k[0]), int(k[1]), float(c.weight), bool(c.enabled), int(c.innovation)]
            for k, c in sorted(g.connections.items())
        ],
    }


def cppn_from_dict(d: dict, genome_config, key: int) -> CppnGenome:
    g = CppnGenome(key)
    for k, bias, response, act, agg in d["nodes"]:
        ng = genome_config.node_gene_type(int(k))
        ng.bias, ng.response, ng.activation, ng.aggregation = (
            float(bias),
            float(response),
            act,
            agg,
        )
        ng.time_constant = 1.0
        g.nodes[int(k)] = ng
    for i, o, w, en, inn in d["connections"]:
        cg = genome_config.connection_gene_type((int(i), int(o)), innovation=int(inn))
        cg.weight, cg.enabled = float(w), bool(en)
        g.connections[(int(i), int(o))] = cg
    return g


def dual_to_dict(g: DualCppnGenome) -> dict:
    fit = None if g.fitness is None or not math.isfinite(g.fitness) else float(g.fitness)
    return {
        "key": int(g.key),
        "fitness": fit,
        "body": cppn_to_dict(g.body),
        "brain": cppn_to_dict(g.brain),
    }


def dual_from_dict(d: dict, config: DualCppnGenomeConfig) -> DualCppnGenome:
    g = DualCppnGenome(int(d["key"]))
    g.body = cppn_from_dict(d["body"], config.body, g.key)
    g.brain = cppn_from_dict(d["brain"], config.brain, g.key)
    g.fitness = d.get("fitness")
    return g
