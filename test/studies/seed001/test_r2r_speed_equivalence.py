"""
Seed 001's speed-ups change no result: each fast path against the path it replaced.

- the compiled genome packer against the Python one (:func:`pack_genome` + :func:`pack_rows`);
- the quick gene copy and mutation against neat-python's ``BaseGene.copy`` and ``BaseGene.mutate``;
- copy-on-write genome mutation against ``BaseGene.mutate`` of every gene of a genome of its own,
  and no generation's genes edited by making the next one;
- the compiled speciation pass against the same pass with the genomes' own ``distance``;
- the bisecting compatibility distance against the straightforward set formula;
- the allocation-free median sort against ``np.sort``;
- the foraging task's wall pre-check against the world's own test;
- whole short runs (1, 2 and 4 robots) against fingerprints of their records and exchanges
  (sha256 of their ``repr``): a speed-up that changes a result shows there.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools

import numpy as np
import pytest
from neat.genes import BaseGene

from thymio_adapt.adapt.neat import NeatLearner, NeatLearnerConfig
from thymio_adapt.adapt.neat.genome import chromosome, own_genes
from thymio_adapt.adapt.neat.reproduction import copy_genome
from thymio_adapt.controllers.neat_network import ACTIVATIONS, AGGREGATIONS, pack_genome
from thymio_adapt.tasks.foraging import Foraging, ForagingTaskConfig, make_foraging_world
from thymio_adapt.world.planar.neat_controller import _sort_in_place, pack_genome_rows, pack_rows

N_IN = 11
MIXED = {"SeedGenome.activation_options": " ".join(ACTIVATIONS),
         "SeedGenome.activation_default": "random", "SeedGenome.activation_mutate_rate": 0.3,
         "SeedGenome.aggregation_options": " ".join(AGGREGATIONS),
         "SeedGenome.aggregation_default": "random", "SeedGenome.aggregation_mutate_rate": 0.3}


def _evolved(overrides=None, seed=5, generations=60):
    """Genomes with hidden nodes, disabled and recurrent links (the highest structural levels)."""
    cfg = NeatLearnerConfig(population_size=20, p_add_node=0.05, p_add_link=0.1,
                            library_overrides=overrides or {})
    learner = NeatLearner(cfg, N_IN, 2, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(generations):
        learner.tell(rng.integers(0, 6, len(learner.population())).astype(float).tolist())
        learner.next_generation()
    return learner, [g for _, g in learner.population()]


@pytest.fixture(scope="module")
def seed_genomes():
    """Return the first seed's genomes with hidden nodes, recurrent reads and repeated nodes."""
    for seed in range(5, 40):
        learner, genomes = _evolved(seed=seed)
        nets = [pack_genome(g, learner.neat_config) for g in genomes]
        if (any(len(n.commit_src) for n in nets)
                and any(len(set(n.eval_keys)) < n.n_eval for n in nets)):
            break
    assert max(len(g.nodes) for g in genomes) > 4                                # hidden nodes
    return learner, genomes


@pytest.fixture(scope="module")
def mixed_genomes():
    return _evolved(MIXED, seed=9)


@pytest.fixture(scope="module")
def single_genomes():
    """Return genomes made with one structural mutation at most per child (and 'surer' links)."""
    return _evolved({"SeedGenome.single_structural_mutation": "true"}, seed=17, generations=30)


@pytest.fixture(scope="module")
def gaussian_genomes():
    """
    Return genomes with a Gaussian float attribute that mutates (the time constant) too.

    Set on the library's config directly: the seed's configuration keeps its rates at 0.
    """
    learner, _ = _evolved(seed=13, generations=1)
    gc = learner.neat_config.genome_config
    gc.time_constant_mutate_rate, gc.time_constant_replace_rate = 0.5, 0.2
    gc.time_constant_min_value, gc.time_constant_max_value = 0.1, 10.0
    gc.time_constant_mutate_power = gc.time_constant_init_stdev = 0.5
    rng = np.random.default_rng(13)
    for _ in range(30):
        learner.tell(rng.integers(0, 6, len(learner.population())).astype(float).tolist())
        learner.next_generation()
    genomes = [g for _, g in learner.population()]
    assert len({n.time_constant for g in genomes for n in g.nodes.values()}) > 10
    return learner, genomes


def test_direct_packer_equals_the_python_packer(seed_genomes, mixed_genomes):
    kept = twice = 0
    for learner, genomes in (seed_genomes, mixed_genomes):
        for g in genomes:
            net = pack_genome(g, learner.neat_config)
            kept += len(net.commit_src) > 0
            twice += len(set(net.eval_keys)) < net.n_eval
            params, state = pack_rows([pack_genome(g, learner.neat_config)], 0.2)
            p2, s2 = pack_genome_rows(g, learner.neat_config, 0.2)
            assert p2.shape == params.shape and s2.shape == state.shape
            np.testing.assert_array_equal(p2, params)
            np.testing.assert_array_equal(s2, state)
    assert kept > 0 and twice > 0  # recurrent reads, and nodes evaluated twice in a step


def test_direct_packer_rejects_what_the_python_packer_rejects(seed_genomes):
    learner, genomes = seed_genomes
    g = copy_genome(genomes[0])
    own_genes(g)  # the copy shares its genes with genomes[0]
    next(iter(g.nodes.values())).activation = "no_such_function"
    with pytest.raises(Exception) as a:
        pack_genome(g, learner.neat_config)
    with pytest.raises(Exception) as b:
        pack_genome_rows(g, learner.neat_config, 0.2)
    assert type(a.value) is type(b.value)
    g = copy_genome(genomes[1])  # a link into a node the genome lacks (feeding an output)
    g.add_connection(learner.neat_config.genome_config, 777, 0, 0.5, True, innovation=10**6)
    g.add_connection(learner.neat_config.genome_config, -1, 777, 0.5, True, innovation=10**6 + 1)
    with pytest.raises(Exception) as a:
        pack_genome(g, learner.neat_config)
    with pytest.raises(Exception) as b:
        pack_genome_rows(g, learner.neat_config, 0.2)
    assert type(a.value) is type(b.value) is KeyError and a.value.args == b.value.args


def test_quick_gene_copy_equals_library_copy(seed_genomes):
    _, genomes = seed_genomes
    for g in genomes[:5]:
        for gene in itertools.chain(g.nodes.values(), g.connections.values()):
            quick, slow = gene.copy(), BaseGene.copy(gene)
            assert type(quick) is type(slow) and quick is not gene
            assert vars(quick) == vars(slow)
            names = [a.name for a in gene._gene_attributes]
            first = names[0]
            setattr(quick, first, 12345.0)  # an independent object
            assert getattr(gene, first) != 12345.0


@pytest.mark.parametrize("which", ["seed_genomes", "mixed_genomes"])
def test_quick_gene_mutate_equals_library_mutate(which, request):
    import random

    learner, genomes = request.getfixturevalue(which)
    gc = learner.neat_config.genome_config
    changed = 0
    for g in genomes[:5]:
        for gene in itertools.chain(g.nodes.values(), g.connections.values()):
            a, b = gene.copy(), gene.copy()
            random.seed(7)
            a.mutate(gc)
            after_quick = random.random()
            random.seed(7)
            BaseGene.mutate(b, gc)
            assert vars(a) == vars(b)
            assert random.random() == after_quick  # the same number of draws
            changed += vars(a) != vars(gene)
    assert changed > 0  # some attribute did mutate


def _genes(genome):
    """Every gene's values, by kind and key (to see whether anything edited them)."""
    return {("node", k): vars(g).copy() for k, g in genome.nodes.items()} | {
        ("link", k): vars(g).copy() for k, g in genome.connections.items()
    }


@pytest.mark.parametrize(
    "which", ["seed_genomes", "mixed_genomes", "gaussian_genomes", "single_genomes"]
)
def test_copy_on_write_mutation_equals_library_genome_mutation(which, request):
    import random

    from thymio_adapt.adapt.neat.genome import SeedGenome

    learner, genomes = request.getfixturevalue(which)
    gc = learner.neat_config.genome_config
    floats = gc.node_gene_type.mutation_plan(gc).floats is not None
    assert floats == (which != "mixed_genomes")  # the float-only path and the general one
    kept = changed = 0
    for seed, parent in enumerate(genomes):
        before = _genes(parent)
        quick, slow = copy_genome(parent), copy_genome(parent)
        own_genes(slow)  # the library's gene mutation edits genes in place
        random.seed(seed)
        quick.mutate(gc)
        after_quick = random.random()
        random.seed(seed)
        for gene in itertools.chain(slow.connections.values(), slow.nodes.values()):
            BaseGene.mutate(gene, gc)  # every gene, then the structure (NEATMutator.mutate)
        SeedGenome._mutate_structure(slow, gc)
        assert random.random() == after_quick  # the same draws
        assert _genes(quick) == _genes(slow)
        assert list(quick.connections) == list(slow.connections)  # the same order
        assert list(quick.nodes) == list(slow.nodes)
        assert _genes(parent) == before  # the parent's genes are untouched
        for kind in ("nodes", "connections"):
            for k, g in getattr(quick, kind).items():
                held = getattr(parent, kind).get(k)
                if held is not None and vars(g) == vars(held):
                    kept += g is held
                else:
                    changed += g is not held
    assert kept > 0 and changed > 0  # unchanged genes are shared, changed ones are new objects


def test_making_generations_never_edits_the_previous_generation():
    """Genes are shared between parents and children: none may be edited in place."""
    cfg = NeatLearnerConfig(population_size=20, p_add_node=0.05, p_add_link=0.1, p_xover=0.35,
                            copy_best=True, keep_best_ever=True)
    learner = NeatLearner(cfg, N_IN, 2, seed=3)
    rng = np.random.default_rng(3)
    splits = 0
    for _ in range(40):
        parents = [g for _, g in learner.population()]
        before = [_genes(g) for g in parents]
        hidden = sum(len(g.nodes) for g in parents)
        learner.tell(rng.integers(0, 6, len(parents)).astype(float).tolist())
        learner.next_generation()
        assert [_genes(g) for g in parents] == before
        splits += sum(len(g.nodes) for _, g in learner.population()) > hidden
    assert splits > 0  # new nodes were made (each disables the link it splits)


@pytest.mark.parametrize("scale", [0.1, 1.0, 4.0])
def test_compiled_speciation_equals_the_reference_pass(scale):
    """Low thresholds found new species, high ones put everything into the listed ones."""
    from types import SimpleNamespace

    from thymio_adapt.adapt.neat.speciation import (
        _first_compatible_packed,
        first_compatible_reference,
    )

    cfg = NeatLearnerConfig(population_size=20, p_add_node=0.05, p_add_link=0.1, threshold=0.5)
    learner = NeatLearner(cfg, N_IN, 2, seed=11)
    rng = np.random.default_rng(11)
    founded = grouped = 0
    for _ in range(30):
        learner.tell(rng.integers(0, 6, len(learner.population())).astype(float).tolist())
        species = learner.species_set
        listed = [
            SimpleNamespace(representative=s.representative, threshold=s.threshold * scale)
            for _, s in sorted({**species.species, **species.dormant}.items())
        ]
        genomes = [g for _, g in learner.population()]
        threshold = species.threshold * scale
        packed = _first_compatible_packed(listed, genomes, learner.neat_config, threshold)
        assert packed == first_compatible_reference(listed, genomes, learner.neat_config,
                                                    threshold)
        founded += len(packed[1]) > len(listed)
        grouped += len(set(packed[0])) < len(genomes)
        learner.next_generation()
    assert founded > 0 and grouped > 0


def test_quick_gene_mutate_follows_a_changed_config(seed_genomes):
    """The bound numbers are remade when the config's change (checked per genome mutation)."""
    import random

    learner, genomes = seed_genomes
    gc = copy.copy(learner.neat_config.genome_config)
    gc.__dict__.pop("_thymio_gene_plans", None)
    genome = copy_genome(genomes[0])
    genome.mutate(gc)  # plans made for the config as it is
    gc.weight_mutate_rate, gc.weight_mutate_power = 1.0, 0.25
    for gene in genome.connections.values():
        a, b = gene.copy(), gene.copy()
        random.seed(3)
        type(gene).mutation_plan(gc)  # what SeedGenome.mutate does once per genome
        a.mutate(gc)
        random.seed(3)
        BaseGene.mutate(b, gc)
        assert vars(a) == vars(b)
        assert a.weight != gene.weight and abs(a.weight - gene.weight) <= 0.25 + 1e-12


def _reference_distance(a, b, config):
    """
    Return δ as ``NEATSpecieManager.compatibilityScore`` computes it, line by line, in Python.

    The genes are the chromosomes (pins first) as (innovation number, weight or None).
    """
    history = config.innovation_history

    def genes(g):
        pins = [(n, None) for n in range(1, history.pins + 1)]
        return pins + [
            (history.label(k), g.connections[k].weight if isinstance(k, tuple) else None)
            for k in chromosome(g, config.num_outputs)
        ]

    applicant, rep = genes(a), genes(b)
    disjoints = excess = 0
    applicant_idx = rep_idx = 0
    applicant_ended = rep_ended = False
    weight_diff_total = 0.0
    n = max(len(applicant), len(rep))
    while True:
        (x, wx), (y, wy) = applicant[applicant_idx], rep[rep_idx]
        if x == y:
            if wx is not None and wy is not None:
                weight_diff_total += abs(wx - wy)
            applicant_idx += 1
            rep_idx += 1
        elif x > y:
            if rep_idx < len(rep) and not rep_ended:
                rep_idx += 1
                disjoints += 1
            else:
                applicant_idx += 1
                excess += 1
        elif x < y:
            if applicant_idx < len(applicant) and not applicant_ended:
                applicant_idx += 1
                disjoints += 1
            else:
                rep_idx += 1
                excess += 1
        if applicant_idx == n or rep_idx == n:
            break
        if applicant_idx == len(applicant):
            applicant_idx %= len(applicant)
            applicant_ended = True
        elif rep_idx == len(rep):
            rep_idx %= len(rep)
            rep_ended = True
    av = 0 if n == disjoints + excess else weight_diff_total / (n - disjoints - excess)
    return (config.compatibility_excess_coefficient * excess / n
            + config.compatibility_disjoint_coefficient * disjoints / n
            + config.compatibility_weight_coefficient * av)


def test_distance_equals_reference_formula(seed_genomes):
    learner, genomes = seed_genomes
    gc = learner.neat_config.genome_config
    values = set()
    for a, b in itertools.product(genomes, genomes):
        d = a.distance(b, gc)
        assert d == _reference_distance(a, b, gc)  # the same operations in the same order
        values.add(d)
    assert len(values) > 10  # the genomes differ in structure and weights


def test_median_sort_in_place_equals_numpy_sort():
    rng = np.random.default_rng(0)
    for n in range(1, 12):
        for _ in range(20):
            special = [0.0, -0.0, 1.5, -2.0, np.nan, np.inf, -np.inf, 0.25]
            v = rng.choice(special, n) if n % 3 == 0 else rng.normal(0, 1, n)
            state = np.full((2, n + 4), 7.0)
            state[1, 2:2 + n] = v
            _sort_in_place(state, 1, 2, n)
            np.testing.assert_array_equal(state[1, 2:2 + n], np.sort(v))
            assert np.all(state[1, :2] == 7.0) and np.all(state[1, 2 + n:] == 7.0)
            assert np.all(state[0] == 7.0)


@pytest.mark.parametrize("robot", ["epuck", "thymio"])
def test_wall_precheck_never_hides_a_robot_against_a_wall(robot):
    cfg = ForagingTaskConfig(robot=robot)
    world = make_foraging_world(cfg, 1, np.random.default_rng(0))
    task = Foraging(cfg, 1)
    rng = np.random.default_rng(1)
    x0, x1, y0, y1 = world.arena.bounds
    said_clear = against = 0
    for _ in range(400):
        if rng.random() < 0.5:
            x = rng.uniform(x0, x1)
        else:  # near a side wall
            x = rng.choice([x0, x1]) + rng.uniform(-0.3, 0.3)
        x = float(np.clip(x, x0 + 0.04, x1 - 0.04))
        y = float(rng.uniform(y0 + 0.04, y1 - 0.04))
        world.set_pose(0, x, y, float(rng.uniform(-np.pi, np.pi)))
        clear = task._clear_of_walls(world)
        hit = bool(world.against_walls(cfg.wall_margin).any())
        assert not (clear and hit)
        said_clear += clear
        against += hit
    assert said_clear > 50 and against > 50  # both cases occurred


# (config id in config/seed001/design_pydoe3.csv, robots, evaluations) -> sha256 of the records and
# exchanges of that run (the same in separate processes); remade only when the science changes
FINGERPRINTS = {
    (8, 1, 200): "28fb321088de919857eda76942ab6db5fa371e787a5c65880ab2cd5518e13a80",
    (1, 4, 240): "760fd7000807ea153766397d8ae755e6095f0d19e94353697e7e3bb0833ecf82",
    (3, 2, 300): "d31c3ff983d553cb646da8eea643fc444b597c4af2e725ddbb0abdf3bb0007f2",
}


@pytest.mark.parametrize("key", sorted(FINGERPRINTS))
def test_short_runs_equal_their_fingerprints(key):
    from thymio_adapt.studies.seed001.bench import _design_cfg
    from thymio_adapt.studies.seed001.runner import run_r2r

    config_id, robots, evaluations = key
    res = run_r2r(_design_cfg(config_id, robots, evaluations, "seed001_baseline_pydoe3"))
    assert len(res.records) == evaluations
    text = (repr([dataclasses.astuple(r) for r in res.records])
            + repr([dataclasses.astuple(e) for e in res.exchanges]))
    assert hashlib.sha256(text.encode()).hexdigest() == FINGERPRINTS[key]
