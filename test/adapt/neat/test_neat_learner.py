"""
Seed 001's per-robot NEAT learner.

Algorithm 1's exchange, node ids (the same across learners and processes) and each robot's
innovation numbers, determinism, and the checks on received genomes.
"""

import copy
import json
import math
import os
import random
import subprocess
import sys
import warnings

import numpy as np
import pytest

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat.genome import chromosome
from thymio_adapt.adapt.neat.innovation import REGISTRY, InnovationRegistry, node_depth
from thymio_adapt.adapt.neat.reproduction import copy_genome
from thymio_adapt.adapt.neat.serialize import (
    GenomeRejected,
    genome_from_dict,
    genome_to_dict,
    validate_genome_dict,
)

CFG = NeatLearnerConfig(population_size=20, p_add_node=0.05, p_add_link=0.1)
HERE = os.path.dirname(os.path.abspath(__file__))


def fitness_of(genome) -> float:
    """Return a deterministic stand-in for a fitness, with ties (like puck counts)."""
    return float(int(abs(sum(c.weight for c in genome.connections.values() if c.enabled)) * 3) % 5)


class _Robot:
    """One robot's side of Algorithm 1, messages as genome dicts (as over ROS or a pipe)."""

    def __init__(self, index, robots, seed, cfg=CFG):
        ss = np.random.SeedSequence(seed).spawn(robots)[index]
        self.learner = NeatLearner(cfg, 4, 2, seed=ss, robots=robots)

    def evaluate(self) -> dict:
        pop = self.learner.population()
        self.learner.tell([fitness_of(g) for _, g in pop])
        genome, fitness = self.learner.best()
        return {"genome": genome_to_dict(genome), "fitness": fitness}

    def receive_and_breed(self, msg) -> None:
        gc = self.learner.neat_config.genome_config
        validate_genome_dict(msg["genome"], num_inputs=4, num_outputs=2)
        self.learner.receive(genome_from_dict(msg["genome"], gc), msg["fitness"])
        self.learner.next_generation()

    def final(self) -> list:
        return [genome_to_dict(g) for _, g in self.learner.population()]


def _child(index, robots, seed, generations):
    """Subprocess side: one robot, messages over stdin/stdout (JSON lines)."""
    robot = _Robot(index, robots, seed)
    for _ in range(generations):
        print(json.dumps(robot.evaluate()), flush=True)
        robot.receive_and_breed(json.loads(sys.stdin.readline()))
    print(json.dumps(robot.final()), flush=True)


def _in_process(seed, generations, order=(0, 1)):
    robots = [_Robot(i, 2, seed) for i in range(2)]
    for _ in range(generations):
        msgs = {}
        for i in order:  # evaluation order of the two robots does not matter
            msgs[i] = robots[i].evaluate()
        for i in reversed(order):
            robots[i].receive_and_breed(json.loads(json.dumps(msgs[1 - i])))
    return [r.final() for r in robots]


def _two_processes(seed, generations):
    code = (
        f"import sys; sys.path.insert(0, {HERE!r}); from test_neat_learner import _child; "
        f"_child(int(sys.argv[1]), 2, {seed}, {generations})"
    )
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(i)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    try:
        for _ in range(generations):
            msgs = [json.loads(p.stdout.readline()) for p in procs]
            for i, p in enumerate(procs):
                p.stdin.write(json.dumps(msgs[1 - i]) + "\n")
                p.stdin.flush()
        finals = [json.loads(p.stdout.readline()) for p in procs]
    finally:
        for p in procs:
            p.stdin.close()
            p.wait(timeout=30)
    assert all(p.returncode == 0 for p in procs)
    return finals


def test_two_robots_in_two_processes_equal_one_process():
    generations = 12
    with warnings.catch_warnings():
        warnings.simplefilter(
            "error", RuntimeWarning
        )  # no innovation collision when crossing migrants
        one = _in_process(7, generations)
        swapped = _in_process(7, generations, order=(1, 0))
    assert one == swapped
    assert _two_processes(7, generations) == one
    assert any(
        node_depth(n["key"]) > 0 for pop in one for g in pop for n in g["nodes"]
    )  # structure grew


def test_innovation_numbers_are_each_robots_own_in_order_of_first_appearance():
    """
    NEAT4J numbers genes per robot as they first appear; node ids agree everywhere.

    The pins and first links as ``initialiseInnovations`` numbers them (inputs 1..n, outputs,
    then the links output by output); a link keeps its number in every genome of the robot;
    numbers are dense (every number up to the robot's last names one gene); node ids are the
    structural registry's, so a fresh registry in another process gives the same ones.
    """
    a, b = (_Robot(i, 2, 11) for i in range(2))
    for _ in range(15):
        ma, mb = a.evaluate(), b.evaluate()
        a.receive_and_breed(mb)
        b.receive_and_breed(ma)
    fresh = InnovationRegistry()  # what another process would compute, with no shared state
    for robot in (a, b):
        gc = robot.learner.neat_config.genome_config
        history = gc.innovation_history
        n_in, n_out = gc.num_inputs, gc.num_outputs
        assert [history.label(-1 - j) for j in range(n_in)] == list(range(1, n_in + 1))
        assert [history.label(o) for o in range(n_out)] == [n_in + 1 + o for o in range(n_out)]
        first = [history.label((-1 - j, o)) for o in range(n_out) for j in range(n_in)]
        assert first == list(range(n_in + n_out + 1, n_in + n_out + 1 + n_in * n_out))
        seen = {}
        for _, g in robot.learner.population():
            for (i, o), c in g.connections.items():
                assert seen.setdefault((i, o), c.innovation) == c.innovation
                assert c.innovation == history.label((i, o))
                for end in (i, o):
                    if end >= n_out:  # a hidden node: the id of its split, the same elsewhere
                        assert node_depth(end) >= 1
        assert len(seen) > 8
        numbers = [history.label(k) for k in history.keys()]
        assert numbers == list(range(1, history.next_number))
    assert REGISTRY.collisions == 0 and fresh.collisions == 0


def test_a_split_numbers_its_node_then_its_lower_then_its_upper_link():
    learner = NeatLearner(NeatLearnerConfig(population_size=20), 3, 1, seed=2)
    gc = learner.neat_config.genome_config
    g = copy_genome(learner.population()[0][1])
    history = gc.innovation_history
    start = history.next_number
    random.seed(1)
    g.mutate_add_node(gc)
    (node,) = [k for k in g.nodes if k >= 1]
    (lower,) = [k for k in g.connections if k[1] == node]
    (upper,) = [k for k in g.connections if k[0] == node]
    assert [history.label(node), history.label(lower), history.label(upper)] == [
        start, start + 1, start + 2
    ]
    assert g.connections[lower].innovation == start + 1


def test_same_split_gets_the_same_node_id_and_a_repeated_split_a_new_one():
    r1, r2 = InnovationRegistry(), InnovationRegistry()
    n = r1.split_node(-1, 0)
    assert n == r2.split_node(-1, 0) and node_depth(n) == 1
    assert r1.split_node(-1, 0, existing={n}) != n
    assert node_depth(r1.split_node(n, 0)) == 2


def test_determinism_and_isolation_from_the_global_random_stream():
    def run(noise):
        learner = NeatLearner(CFG, 4, 2, seed=5)
        for _ in range(8):
            if noise:
                random.random()  # other code drawing from `random` between calls
            learner.tell([fitness_of(g) for _, g in learner.population()])
            learner.next_generation()
        return [genome_to_dict(g) for _, g in learner.population()]

    random.seed(123)
    before = random.getstate()
    quiet = run(False)
    assert random.getstate() == before  # the learner never moves the caller's stream
    assert run(True) == quiet
    other = NeatLearner(CFG, 4, 2, seed=6)
    other.tell([fitness_of(g) for _, g in other.population()])
    other.next_generation()
    assert [genome_to_dict(g) for _, g in other.population()] != quiet


def test_interleaved_learners_equal_learners_run_alone():
    def alone(seed):
        learner = NeatLearner(CFG, 4, 2, seed=seed)
        for _ in range(6):
            learner.tell([fitness_of(g) for _, g in learner.population()])
            learner.next_generation()
        return [genome_to_dict(g) for _, g in learner.population()]

    a, b = NeatLearner(CFG, 4, 2, seed=1), NeatLearner(CFG, 4, 2, seed=2)
    for _ in range(6):
        for learner in (a, b):
            learner.tell([fitness_of(g) for _, g in learner.population()])
        for learner in (b, a):
            learner.next_generation()
    assert [genome_to_dict(g) for _, g in a.population()] == alone(1)
    assert [genome_to_dict(g) for _, g in b.population()] == alone(2)


# ---- Algorithm 1: exchange ---------------------------------------------------------------------


def _told(seed=0, fitness=None):
    learner = NeatLearner(CFG, 4, 2, seed=seed)
    pop = learner.population()
    learner.tell([fitness(i) if fitness else float(i % 4 + 1) for i in range(len(pop))])
    return learner


def test_received_individual_replaces_the_worst_only_when_fitter():
    learner, donor = _told(0), _told(1)
    genome, _ = donor.best()
    keys = [k for k, _ in learner.population()]
    worst = min(keys, key=lambda k: (dict(learner.population())[k].fitness, k))
    worst_fitness = dict(learner.population())[worst].fitness
    assert not learner.receive(genome, worst_fitness)  # equal is not better
    assert not learner.receive(genome, worst_fitness - 1)
    assert [k for k, _ in learner.population()] == keys
    assert learner.receive(genome, worst_fitness + 0.5)
    after = dict(learner.population())
    assert worst not in after and len(after) == len(keys)
    new = (set(after) - set(keys)).pop()
    assert new > max(keys)  # re-keyed in this population
    assert after[new].fitness == worst_fitness + 0.5 and after[new] is not genome
    # in the worst's place in the population's order (NEATEvolution: fullPopulation[worst])
    assert [k for k, _ in learner.population()] == [new if k == worst else k for k in keys]
    assert learner.received == 1
    learner.next_generation()  # NEAT goes on with the newcomer, speciated with the rest
    assert any(new in members for members in learner.species_set.last_members.values())
    assert len(learner.population()) == len(keys)


def test_the_worst_is_the_first_of_the_lowest_fitness_in_population_order():
    learner = NeatLearner(CFG, 4, 2, seed=0)
    keys = [k for k, _ in learner.population()]
    # the lowest fitness twice, the larger key first in order (a stable sort keeps it first)
    order = {k: (0.0 if k in (keys[-1], keys[3]) else 2.0) for k in keys}
    pop = learner._pop.population
    items = [(keys[-1], pop[keys[-1]])] + [(k, pop[k]) for k in keys[:-1]]
    pop.clear()
    pop.update(items)
    learner.tell(order)
    assert learner.receive(_told(1).best()[0], 1.0)
    remaining = [k for k, _ in learner.population()]
    assert keys[-1] not in remaining and keys[3] in remaining


def test_a_second_receipt_replaces_the_second_worst():
    learner, donor = _told(0), _told(1)
    genome, _ = donor.best()
    fits = sorted((g.fitness, k) for k, g in learner.population())
    assert learner.receive(genome, 10.0) and learner.receive(genome, 10.0)
    remaining = set(dict(learner.population()))
    assert fits[0][1] not in remaining and fits[1][1] not in remaining and fits[2][1] in remaining


def test_a_received_genome_is_speciated_as_any_other():
    """Incompatible with every species, it founds one; NEAT4J speciates fullPopulation."""
    learner = NeatLearner(CFG, 4, 2, seed=0)
    for _ in range(3):
        learner.tell([fitness_of(g) for _, g in learner.population()])
        learner.next_generation()
    learner.tell([fitness_of(g) for _, g in learner.population()])
    gc = learner.neat_config.genome_config
    far = genome_to_dict(learner.population()[0][1])
    far["connections"] = [dict(c, weight=60.0) for c in far["connections"]]
    before = set(learner.species_set.species) | set(learner.species_set.dormant)
    keys = set(dict(learner.population()))
    assert learner.receive(genome_from_dict(far, gc), 50.0)
    (far_key,) = set(dict(learner.population())) - keys
    learner.next_generation()
    members = learner.species_set.last_members
    (founded,) = [sid for sid, m in members.items() if far_key in m]
    assert founded not in before and members[founded] == (far_key,)


def test_best_is_the_own_evaluated_best_not_a_received_one():
    learner, donor = _told(0), _told(1)
    own, own_fitness = learner.best()
    learner.receive(donor.best()[0], 1000.0)
    genome, fitness = learner.best()
    assert fitness == own_fitness and genome_to_dict(genome) == genome_to_dict(own)


def test_call_order_is_enforced():
    learner = NeatLearner(CFG, 4, 2, seed=0)
    with pytest.raises(RuntimeError):
        learner.best()
    with pytest.raises(RuntimeError):
        learner.next_generation()
    with pytest.raises(ValueError, match="expected 20"):
        learner.tell([1.0])
    with pytest.raises(ValueError, match="nan"):
        learner.tell([math.nan] * 20)


# ---- genome messages
# -----------------------------------------------------------------------------


def _valid():
    learner = NeatLearner(CFG, 4, 2, seed=9)
    for _ in range(10):
        learner.tell([fitness_of(g) for _, g in learner.population()])
        learner.next_generation()
    g = max((g for _, g in learner.population()), key=lambda g: len(g.nodes))
    return genome_to_dict(g), learner.neat_config.genome_config


def test_genome_dict_round_trip():
    d, gc = _valid()
    validate_genome_dict(d, num_inputs=4, num_outputs=2, sender="r1", self_id="r0", fitness=3.0)
    assert genome_to_dict(genome_from_dict(d, gc)) == d
    assert json.loads(json.dumps(d)) == d
    # the chromosome order travels, with a hidden node placed among the links
    order = d["chromosome"]
    assert any(e < 0 for e in order) and order != sorted(order)
    assert chromosome(genome_from_dict(d, gc), 2) == tuple(
        (d["connections"][e]["in"], d["connections"][e]["out"]) if e >= 0
        else d["nodes"][-1 - e]["key"] for e in order
    )


def test_a_received_genome_keeps_its_order_and_gets_the_receivers_numbers():
    """The sender's numbers mean nothing to the receiver: its own history numbers the genes."""
    d, _ = _valid()
    receiver = NeatLearner(CFG, 4, 2, seed=1)
    gc = receiver.neat_config.genome_config
    genome = genome_from_dict(d, gc)
    receiver.tell([0.0] * len(receiver.population()))
    history = gc.innovation_history
    before = history.next_number
    assert receiver.receive(genome, 5.0)
    (newcomer,) = [g for _, g in receiver.population() if g.fitness == 5.0]
    order = chromosome(newcomer, 2)
    assert order == chromosome(genome, 2)
    new = [k for k in order if history.label(k) >= before]
    # genes the receiver had never seen, numbered on receipt, in chromosome order
    assert [history.label(k) for k in new] == list(range(before, history.next_number))
    assert len(new) >= 2
    for k in order:
        if isinstance(k, tuple):
            assert newcomer.connections[k].innovation == history.label(k)
    assert any(genome.connections[k].innovation != history.label(k)
               for k in order if isinstance(k, tuple))


def _broken(change):
    d, _ = _valid()
    d = copy.deepcopy(d)
    change(d)
    return d


def _set(path, value):
    def change(d):
        target = d
        for p in path[:-1]:
            target = target[p]
        target[path[-1]] = value

    return change


def _hidden_renamed(d, key):
    """Give the first hidden node (and its links) id ``key``."""
    node = next(n for n in d["nodes"] if n["key"] >= 2)
    old, node["key"] = node["key"], key
    for c in d["connections"]:
        c["in"] = key if c["in"] == old else c["in"]
        c["out"] = key if c["out"] == old else c["out"]


CASES = {
    "too_large": lambda d: d["nodes"].extend(
        {**d["nodes"][0], "key": 10_000 + i} for i in range(1001)
    ),
    "non_finite": _set(("connections", 0, "weight"), math.nan),
    "non_finite_inf": _set(("nodes", 0, "bias"), math.inf),
    "out_of_range": _set(("connections", 0, "weight"), 1e9),
    "unknown_activation": _set(("nodes", 0, "activation"), "rm -rf"),
    "unknown_aggregation": _set(("nodes", 0, "aggregation"), "mystery"),
    "dangling_in": lambda d: d["connections"].append({**d["connections"][0], "in": 777, "out": 0}),
    "dangling_out": lambda d: d["connections"].append(
        {**d["connections"][0], "in": -1, "out": 778}
    ),
    "dangling_input_pin": lambda d: d["connections"].append(
        {**d["connections"][0], "in": -9, "out": 1}
    ),
    "missing_output": lambda d: d.update(
        nodes=[n for n in d["nodes"] if n["key"] != 1],
        connections=[c for c in d["connections"] if 1 not in (c["in"], c["out"])],
    ),
    "duplicate_node": lambda d: d["nodes"].append(dict(d["nodes"][0])),
    "duplicate_connection": lambda d: d["connections"].append(dict(d["connections"][0])),
    "bad_type": _set(("connections", 0, "enabled"), "yes"),
    "bad_type_key": _set(("nodes", 0, "key"), 1.5),
    "missing_field": lambda d: d["connections"][0].pop("innovation"),
    "input_as_node": _set(("nodes", 0, "key"), -1),
    "bad_chromosome": lambda d: d["chromosome"].pop(),
    "bad_chromosome_twice": lambda d: d["chromosome"].__setitem__(-1, d["chromosome"][0]),
    "bad_chromosome_output": lambda d: d["chromosome"].__setitem__(
        -1, -1 - [n["key"] for n in d["nodes"]].index(0)
    ),
    "bad_type_chromosome": lambda d: d.update(chromosome="0,1"),
    "hidden_id_outside_the_registry": lambda d: _hidden_renamed(d, 5),
}
REASONS = {
    "non_finite_inf": "non_finite",
    "dangling_in": "dangling",
    "dangling_out": "dangling",
    "dangling_input_pin": "dangling",
    "duplicate_node": "duplicate",
    "duplicate_connection": "duplicate",
    "bad_type_key": "bad_type",
    "input_as_node": "bad_node",
    "bad_chromosome_twice": "bad_chromosome",
    "bad_chromosome_output": "bad_chromosome",
    "bad_type_chromosome": "bad_type",
    "hidden_id_outside_the_registry": "bad_node",
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_validation_rejects_each_malformed_case(case):
    d = _broken(CASES[case])
    with pytest.raises(GenomeRejected) as err:
        validate_genome_dict(d, num_inputs=4, num_outputs=2)
    assert err.value.reason == REASONS.get(case, case)


def test_validation_rejects_own_messages_bad_fitness_and_non_mappings():
    d, _ = _valid()
    with pytest.raises(GenomeRejected, match="own_message"):
        validate_genome_dict(d, num_inputs=4, num_outputs=2, sender="r0", self_id="r0")
    with pytest.raises(GenomeRejected, match="non_finite"):
        validate_genome_dict(d, num_inputs=4, num_outputs=2, fitness=math.inf)
    with pytest.raises(GenomeRejected, match="bad_type"):
        validate_genome_dict([1, 2], num_inputs=4, num_outputs=2)
