"""
Seed 002's dual-loop evolution (DLES, paper Alg. 1).

The outer NEAT loop over body+controller genomes, one job per individual and generation
(``learner.run_job``), run in parallel worker processes, with the three variants' ways of
using what the inner loop learned:

- ``evolution_only``: no inner loop, the genome's own evaluation is its fitness;
- ``baldwinian``: the best learned fitness is assigned, the genome keeps its controller;
- ``lamarckian``: the best learned controller CPPN overwrites the genome's if it did better than
  the inherited one, and the best learned fitness is assigned.

``run_dles`` yields a :class:`DlesEvaluation` per evaluation and a :class:`DlesGenerationBest` per
generation, in a fixed order. Same config and seed give the same records whatever the number of
workers; a run resumes from the checkpoint (plain JSON) of its last finished generation. May import
neat-python, numpy and this package (the world is reached through the evaluator plug-in).
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import multiprocessing as mp
import random
from collections import Counter
from dataclasses import dataclass
from itertools import count
from pathlib import Path
from typing import Callable, Iterator, Union

from neat.reporting import ReporterSet
from neat.species import Species

from thymio_adapt.robots.modular.body import descriptor_code, diversity

from thymio_adapt.studies.seed002.config import DlesConfig
from thymio_adapt.studies.seed002.genome import (
    cppn_from_dict,
    dual_from_dict,
    dual_to_dict,
    outer_config,
)
from thymio_adapt.studies.seed002.learner import _TAG_OUTER, run_job, stream_seed

CHECKPOINT = "dles_checkpoint.json"
CHECKPOINT_VERSION = 1


@dataclass(frozen=True)
class DlesEvaluation:
    """One evaluation. ``inner_generation`` is None for the outer loop's own evaluation."""

    outer_generation: int
    individual: int
    inner_generation: int | None
    fitness: float
    descriptor: tuple[int, int, int, int]
    variant: str
    reason: str = "ok"

    @property
    def code(self) -> str:
        return descriptor_code(self.descriptor)


@dataclass(frozen=True)
class DlesGenerationBest:
    """
    End of an outer generation.

    Its best individual (genome as plain dict) and population figures.
    """

    outer_generation: int
    individual: int
    fitness: float
    descriptor: tuple[int, int, int, int]
    variant: str
    genome: dict
    diversity: float
    mean_fitness: float
    reasons: tuple[tuple[str, int], ...]
    overwritten: int  # Lamarckian: controllers replaced by learned ones this generation
    #: the controller CPPN (brain dict) whose evaluation gave ``fitness``: the genome's own for
    #: evolution only, the best learned one for both learning variants (a Baldwinian genome keeps
    #: its inherited controller, so only this replays the assigned fitness); None in records that
    #: lack it
    controller: dict | None = None


DlesRecord = Union[DlesEvaluation, DlesGenerationBest]
Progress = Callable[[int, int, int], None]  # (outer generation, jobs done, jobs in generation)


def _split(cfg, seed):
    dles = getattr(cfg, "dles", cfg)
    if not isinstance(dles, DlesConfig):
        raise TypeError(
            f"run_dles needs a DlesConfig (or a config with .dles), got {type(dles).__name__}"
        )
    if seed is None:
        seed = int(getattr(cfg, "seed", 0))
    return dles, int(seed)


def config_hash(dles: DlesConfig, seed: int, evaluator: str | None) -> str:
    text = json.dumps(
        {"dles": dles.model_dump(mode="json"), "seed": seed, "evaluator": evaluator},
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class _Outer:
    """The outer NEAT population and the library objects around it, with plain-data state."""

    def __init__(self, dles: DlesConfig, seed: int):
        self.dles, self.seed = dles, seed
        self.config = outer_config(dles.neat, dles.budget.outer_population)
        self.reporters = ReporterSet()
        self.stagnation = self.config.stagnation_type(
            self.config.stagnation_config, self.reporters
        )
        self.reproduction = self.config.reproduction_type(
            self.config.reproduction_config, self.reporters, self.stagnation
        )
        self.species = self.config.species_set_type(self.config.species_set_config, self.reporters)
        self.population: dict = {}

    def start(self):
        random.seed(stream_seed(self.seed, _TAG_OUTER, 0))
        self.population = self.reproduction.create_new(
            self.config.genome_type, self.config.genome_config, self.dles.budget.outer_population
        )
        self.species.speciate(self.config, self.population, 0)

    def advance(self, generation: int):
        """
        Reproduce after ``generation`` was evaluated.

        Speciate the offspring as generation + 1.
        """
        random.seed(stream_seed(self.seed, _TAG_OUTER, generation + 1))
        self.population = self.reproduction.reproduce(
            self.config, self.species, self.dles.budget.outer_population, generation
        )
        if not self.species.species:
            self.population = self.reproduction.create_new(
                self.config.genome_type,
                self.config.genome_config,
                self.dles.budget.outer_population,
            )
        self.species.speciate(self.config, self.population, generation + 1)

    # --- checkpoint as plain data ---------------------------------------------------------------
    def state(self) -> dict:
        gc = self.config.genome_config
        nxt = {}
        for name, sub in (("body", gc.body), ("brain", gc.brain)):
            if sub.node_indexer is None:
                nxt[name] = None
            else:
                v = next(sub.node_indexer)
                sub.node_indexer = count(v)
                nxt[name] = v
        gk = next(self.reproduction.genome_indexer)
        self.reproduction.genome_indexer = count(gk)
        sk = next(self.species.indexer)
        self.species.indexer = count(sk)
        return {
            "population": [dual_to_dict(self.population[k]) for k in sorted(self.population)],
            "species": [
                {
                    "key": s.key,
                    "created": s.created,
                    "last_improved": s.last_improved,
                    "representative": s.representative.key,
                    "members": sorted(s.members),
                    "fitness": s.fitness,
                    "adjusted_fitness": s.adjusted_fitness,
                    "fitness_history": list(s.fitness_history),
                }
                for _, s in sorted(self.species.species.items())
            ],
            "genome_indexer": gk,
            "species_indexer": sk,
            "node_indexer": nxt,
            "innovation_counter": self.reproduction.innovation_tracker.global_counter,
        }

    def restore(self, st: dict):
        gc = self.config.genome_config
        self.population = {d["key"]: dual_from_dict(d, gc) for d in st["population"]}
        self.species.species = {}
        self.species.genome_to_species = {}
        for sd in st["species"]:
            s = Species(sd["key"], sd["created"])
            s.last_improved = sd["last_improved"]
            s.fitness, s.adjusted_fitness = sd["fitness"], sd["adjusted_fitness"]
            s.fitness_history = list(sd["fitness_history"])
            s.members = {k: self.population[k] for k in sd["members"]}
            s.representative = self.population[sd["representative"]]
            self.species.species[s.key] = s
            for k in sd["members"]:
                self.species.genome_to_species[k] = s.key
        self.reproduction.genome_indexer = count(st["genome_indexer"])
        self.species.indexer = count(st["species_indexer"])
        for name, sub in (("body", gc.body), ("brain", gc.brain)):
            v = st["node_indexer"][name]
            sub.node_indexer = None if v is None else count(v)
        self.reproduction.innovation_tracker.global_counter = st["innovation_counter"]
        gc.innovation_tracker = self.reproduction.innovation_tracker


def _write_checkpoint(path: Path, payload: dict):
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(payload))
    tmp.replace(path)


def run_dles(
    cfg,
    out_dir,
    workers: int = 1,
    progress: Progress | None = None,
    *,
    seed: int | None = None,
    evaluator: str | None = None,
    resume: bool = True,
) -> Iterator[DlesRecord]:
    """
    Run (or resume) one DLES replicate; yields records as generations finish.

    ``cfg``: a DlesConfig, or a config object with ``.dles`` and ``.seed``. ``evaluator``: import
    path ``module:Class`` of the per-body evaluator (default: the world of ``physics.backend``).
    """
    dles, seed = _split(cfg, seed)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ck = out / CHECKPOINT
    digest = config_hash(dles, seed, evaluator)
    outer = _Outer(dles, seed)
    start_gen = 0
    if resume and ck.exists():
        data = json.loads(ck.read_text())
        if data.get("version") != CHECKPOINT_VERSION or data.get("config_hash") != digest:
            raise ValueError(
                f"{ck} belongs to another configuration or seed; use another output folder"
            )
        outer.restore(data["state"])
        last = int(data["generation"])
        if last + 1 >= dles.budget.outer_generations:
            return
        outer.advance(last)
        start_gen = last + 1
    else:
        outer.start()
    cfg_dict = dles.model_dump(mode="json")
    pool = None
    if workers > 1:
        pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
    try:
        for gen in range(start_gen, dles.budget.outer_generations):
            keys = sorted(outer.population)
            jobs = [
                {
                    "cfg": cfg_dict,
                    "seed": seed,
                    "generation": gen,
                    "individual": i,
                    "evaluator": evaluator,
                    "genome": dual_to_dict(outer.population[k]),
                }
                for i, k in enumerate(keys)
            ]
            results = _run_jobs(jobs, pool, gen, progress)
            records = list(_finish_generation(dles, outer, gen, keys, results))
            # the checkpoint is written before the generation's records are handed out: a consumer
            # that stops after a generation's last record resumes at the next generation
            _write_checkpoint(
                ck,
                {
                    "version": CHECKPOINT_VERSION,
                    "config_hash": digest,
                    "generation": gen,
                    "state": outer.state(),
                },
            )
            yield from records
            if gen + 1 < dles.budget.outer_generations:
                outer.advance(gen)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


def _run_jobs(jobs, pool, gen, progress):
    results = [None] * len(jobs)
    if pool is None:
        for i, job in enumerate(jobs):
            results[i] = run_job(job)
            if progress:
                progress(gen, i + 1, len(jobs))
        return results
    futures = {pool.submit(run_job, job): i for i, job in enumerate(jobs)}
    done = 0
    for fut in cf.as_completed(futures):
        results[futures[fut]] = fut.result()
        done += 1
        if progress:
            progress(gen, done, len(jobs))
    return results


def _finish_generation(
    dles: DlesConfig, outer: _Outer, gen: int, keys, results
) -> Iterator[DlesRecord]:
    gc = outer.config.genome_config
    reasons = Counter()
    overwritten = 0
    for i, (k, res) in enumerate(zip(keys, results)):
        g = outer.population[k]
        desc = tuple(res["descriptor"])
        reasons[res["reason"]] += 1
        for inner_gen, f in res["records"]:
            yield DlesEvaluation(gen, i, inner_gen, float(f), desc, dles.variant, res["reason"])
        g.fitness = float(res["fitness"])
        if (
            dles.variant == "lamarckian"
            and res["learned"] is not None
            and res["learned_fitness"] > res["inherited_fitness"]
        ):
            g.brain = cppn_from_dict(res["learned"], gc.brain, g.key)
            gc.brain.reserve_node_ids(g.brain)
            overwritten += 1
    fits = [outer.population[k].fitness for k in keys]
    best_i = max(range(len(keys)), key=lambda i: (fits[i], -i))
    best = outer.population[keys[best_i]]
    yield DlesGenerationBest(
        gen,
        best_i,
        float(best.fitness),
        tuple(results[best_i]["descriptor"]),
        dles.variant,
        dual_to_dict(best),
        diversity([r["descriptor"] for r in results]),
        float(sum(fits) / len(fits)),
        tuple(sorted(reasons.items())),
        overwritten,
        results[best_i].get("controller"),
    )
