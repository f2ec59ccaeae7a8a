"""
One DLES job: everything that happens to one individual in one outer generation.

Evolution only: one evaluation of the genome. Learning variants: the inner loop (paper Alg. 1,
lines 6-10) -- a NEAT population of ``inner_population`` controller CPPNs, the inherited one plus
fresh ones, evolved ``inner_generations`` generations on this individual's body -- then the
outer evaluation of the genome's controller (the learned one if Lamarckian and better).

A job is a pure function of its input dict: its random stream is seeded from
SeedSequence(seed, (generation, individual)) and its node ids and innovation numbers come from a
range of its own, so results do not depend on which worker process runs it or what ran before.
May import neat-python, numpy and this package; the evaluator is a plug-in resolved by name.
"""

from __future__ import annotations

import importlib
import random
from itertools import count

import numpy as np
from neat.innovation import InnovationTracker
from neat.reporting import ReporterSet

from thymio_adapt.studies.seed002.config import DlesConfig
from thymio_adapt.studies.seed002.genome import (
    CppnGenome,
    cppn_from_dict,
    cppn_to_dict,
    inner_config,
)

DEFAULT_EVALUATOR = "thymio_adapt.world.modular.evaluator:BodyEvaluator"
ID_RANGE = 10_000_000  # node ids and innovation numbers each job may use
_TAG_INNER = 1
_TAG_OUTER = 2


def stream_seed(seed: int, *key: int) -> int:
    """32-bit seed of the random stream keyed by ``key`` (SeedSequence spawn key)."""
    return int(
        np.random.SeedSequence(seed, spawn_key=tuple(int(k) for k in key)).generate_state(1)[0]
    )


def resolve(path: str):
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def job_id_base(generation: int, individual: int) -> int:
    return (1 + generation * 100_000 + individual) * ID_RANGE


def run_job(job: dict) -> dict:
    """
    Input: cfg (DlesConfig dict), seed, generation, individual, genome (dual dict), evaluator.

    Output: descriptor, reason, records [(inner_generation | None, fitness)], fitness (assigned),
    inherited_fitness, learned (best learned brain dict or None), learned_fitness, controller
    (the brain dict whose evaluation is the assigned fitness: the genome's own for evolution
    only, the best learned one for both learning variants, whether or not it is written back).
    """
    cfg = DlesConfig.model_validate(job["cfg"])
    ev = SameControllerMemo(
        resolve(job.get("evaluator") or DEFAULT_EVALUATOR)(cfg, job["genome"]["body"])
    )
    try:
        brain = job["genome"]["brain"]
        out = {
            "descriptor": tuple(int(c) for c in ev.descriptor),
            "reason": ev.reason,
            "records": [],
        }
        if not cfg.learning:
            f = float(ev.evaluate(brain))
            out.update(
                fitness=f,
                inherited_fitness=f,
                learned=None,
                learned_fitness=None,
                controller=brain,
            )
            out["records"].append((None, f))
            out["simulated"] = ev.simulated
            return out
        best_dict, best_f, inherited_f = _inner_loop(cfg, job, ev, brain, out["records"])
        if cfg.variant == "lamarckian" and best_f > inherited_f:
            final_brain = best_dict
        else:
            final_brain = brain
        out["records"].append((None, float(ev.evaluate(final_brain))))  # Alg. 1 line 20
        out.update(
            fitness=best_f,
            inherited_fitness=inherited_f,
            learned=best_dict,
            learned_fitness=best_f,
            controller=best_dict,
            simulated=ev.simulated,
        )
        return out
    finally:
        ev.close()


def network_key(brain: dict) -> tuple:
    """
    Return what a controller CPPN computes: its nodes, its links without innovation numbers.

    Two dicts with the same key build the same network (innovation numbers only align genes for
    crossover), so on one body they score the same: an evaluation is a pure function of body and
    controller (the world is rebuilt for each).
    """
    return (
        tuple(tuple(n) for n in brain["nodes"]),
        tuple((int(i), int(o), float(w), bool(en)) for i, o, w, en, *_ in brain["connections"]),
    )


class SameControllerMemo:
    """
    An evaluator that simulates each distinct controller of a job once.

    NEAT evaluates the same network again and again within a job: elites copied into the next
    inner generation, children no mutation changed, and Alg. 1 line 20's evaluation of the
    controller the inner loop already scored. Each still counts as an evaluation (the budget and
    the records are unchanged, and so is every fitness, bit for bit); only the simulation is
    skipped. ``simulated`` counts the evaluations that ran.
    """

    def __init__(self, evaluator):
        self.evaluator = evaluator
        self.descriptor = evaluator.descriptor
        self.reason = evaluator.reason
        self.simulated = 0
        self._known: dict[tuple, float] = {}

    def evaluate(self, brain: dict) -> float:
        key = network_key(brain)
        f = self._known.get(key)
        if f is None:
            f = float(self.evaluator.evaluate(brain))
            self.reason = self.evaluator.reason
            self.simulated += 1
            self._known[key] = f
        return f

    def close(self) -> None:
        self.evaluator.close()


def _inner_loop(cfg: DlesConfig, job: dict, ev, brain: dict, records: list):
    gen, ind = int(job["generation"]), int(job["individual"])
    random.seed(stream_seed(int(job["seed"]), _TAG_INNER, gen, ind))
    n = cfg.budget.inner_population
    config = inner_config(cfg.neat, n)
    base = job_id_base(gen, ind)
    gconf = config.genome_config
    gconf.node_indexer = count(base)
    stagnation = config.stagnation_type(config.stagnation_config, ReporterSet())
    reproduction = config.reproduction_type(config.reproduction_config, ReporterSet(), stagnation)
    tracker = InnovationTracker(start_number=base)
    inherited = cppn_from_dict(brain, gconf, key=0)
    # fresh genomes' initial links get the inherited genome's innovation numbers (aligned
    # crossover)
    for (i, o), cg in inherited.connections.items():
        tracker.generation_innovations[(i, o, "initial_connection")] = cg.innovation
    reproduction.innovation_tracker = tracker
    population = reproduction.create_new(CppnGenome, gconf, n - 1)
    inherited.key = next(reproduction.genome_indexer)
    population[inherited.key] = inherited
    species = config.species_set_type(config.species_set_config, ReporterSet())
    species.speciate(config, population, 0)
    best_key_fit = None
    best_dict = brain
    inherited_f = None
    for k in range(cfg.budget.inner_generations):
        for gid in sorted(population):
            g = population[gid]
            d = brain if g is inherited else cppn_to_dict(g)
            f = float(ev.evaluate(d))
            g.fitness = f
            records.append((k, f))
            if g is inherited and inherited_f is None:
                inherited_f = f
            if best_key_fit is None or f > best_key_fit:
                best_key_fit, best_dict = f, d
        if k + 1 < cfg.budget.inner_generations:
            population = reproduction.reproduce(config, species, n, k)
            if not species.species:
                population = reproduction.create_new(CppnGenome, gconf, n)
            species.speciate(config, population, k + 1)
    return best_dict, float(best_key_fit), float(inherited_f)
