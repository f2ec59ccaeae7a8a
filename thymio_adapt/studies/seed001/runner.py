"""
Seed 001's batch runner: one run = k robots (1, 2 or 4) learning foraging with NEAT, Algorithm 1.

Every robot is an :class:`~.exchange.R2RRobot` in an arena of its own: a
one-robot :class:`~thymio_adapt.world.planar.world.PlanarWorld` per robot (robots never meet in
seed 001, ``task.separate_arenas``), each drawing from its own stream :func:`arena_rng` keyed by
(seed, robot index), so robot i's arena gives the same numbers here and alone in its ROS node
(:mod:`.node`). Individual j of every robot is evaluated in turn, each in one
compiled block of ``task.steps`` (1000) control steps with
:func:`~thymio_adapt.world.planar.neat_controller.neat_controller` (the arena's closed loop, bound
once by the task, runs the NEAT pair's loop numba caches on disk); the task re-places robots
pressed against a wall at the start of each evaluation (the seed's rule) and nothing else is reset
(on-line learning). After the generation each robot picks a random other robot, receives its best
individual (replacing its own worst if fitter) and NEAT makes the next generation -- the event
sequence a ROS node would drive on the same per-robot object.

Budget (paper sec. 4): ``evaluations`` is the *run's* budget, all robots together (the paper's
20 000; note: seed 000 counts evaluations per robot); generations = ceil(budget / one-robot
population size) (:func:`~thymio_adapt.adapt.neat.params.generations_for_budget`: 334 for size
60), each robot's population = one-robot size / k. Seeded: robot i's arena, NEAT and partner
streams all keyed by (seed, i); same config ⇒ identical run, in one process or as a ROS graph.

The bag (:mod:`thymio_adapt.studies.seed001.bag`): the configuration, the neat-python INI, one
NeatFitnessRecord per evaluation, one NeatGenome per exchange.

May import everything but ``ros``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from thymio_adapt.config import ConfigError, ExperimentConfig
from thymio_adapt.running.heap import frozen_heap
from thymio_adapt.running.seeding import WORLD_KEY

N_OUTPUTS = 2  # left and right wheel (paper sec. 3.2)


def check_seed001(cfg: ExperimentConfig) -> None:
    """Raise ConfigError unless ``cfg`` is a seed-001 configuration this runner can run."""
    from thymio_adapt.adapt.neat.params import robot_population_size

    problems = []
    if getattr(cfg.learning, "type", None) != "neat":
        problems.append(
            f"learning.type must be 'neat' (got {getattr(cfg.learning, 'type', None)!r})"
        )
    if getattr(cfg.task, "name", None) != "foraging":
        problems.append(f"task.name must be 'foraging' (got {getattr(cfg.task, 'name', None)!r})")
    if getattr(cfg.world, "backend", None) != "planar":
        problems.append(
            f"world.backend must be 'planar' (got {getattr(cfg.world, 'backend', None)!r})"
        )
    elif cfg.task.name == "foraging" and cfg.robot != cfg.task.robot:
        problems.append(
            f"robot ({cfg.robot!r}) must be the task's robot task.robot ({cfg.task.robot!r})"
        )
    if problems:
        raise ConfigError(f"{cfg.name}: not a seed-001 run: " + "; ".join(problems))
    robot_population_size(cfg.learning, cfg.robots)  # ConfigError when the split is impossible


def generations(cfg: ExperimentConfig) -> int:
    from thymio_adapt.adapt.neat.params import generations_for_budget

    return generations_for_budget(cfg.evaluations, cfg.learning)


def total_evaluations(cfg: ExperimentConfig) -> int:
    """Return the evaluations the run makes, all robots together (generations × one-robot size)."""
    return generations(cfg) * cfg.learning.population_size


def robot_names(cfg: ExperimentConfig) -> list[str]:
    from thymio_adapt.names import robot_names as names

    return names(cfg.robots, prefix=f"{cfg.robot}_")


@dataclass
class R2RRunResult:
    config: ExperimentConfig
    records: list = field(default_factory=list)  # EvaluationRecord, in evaluation order
    exchanges: list = field(default_factory=list)  # ExchangeRecord, per generation in robot order
    bag: Path | None = None
    wall_seconds: float = 0.0
    sim_seconds: float = 0.0
    robot_steps: int = 0
    neat_seconds: float = 0.0  # NEAT (not the world, nor network packing)

    @property
    def robot_steps_per_second(self) -> float:
        return self.robot_steps / self.wall_seconds if self.wall_seconds > 0 else float("inf")


def arena_rng(seed: int, index: int) -> np.random.Generator:
    """
    Return robot ``index``'s own arena generator (start pose, noise, puck respawns, re-placement).

    Keyed, so the arena is the same whichever process holds it.
    """
    return np.random.default_rng(
        np.random.SeedSequence(int(seed), spawn_key=(WORLD_KEY, int(index)))
    )


def make_arena(cfg: ExperimentConfig, index: int):
    """Robot ``index``'s one-robot planar world (its arena) and its one-robot task."""
    from thymio_adapt.tasks import make_task
    from thymio_adapt.world import make_world

    world = make_world(
        cfg.world,
        1,
        cfg.timing.control_period,
        arena_rng(cfg.seed, index),
        cfg.robot_model(),
        task=cfg.task,
    )
    return world, make_task(cfg, 1)


def evaluate_in_arena(world, task, candidate, robot) -> float:
    """
    Return the fitness of one evaluation of ``candidate`` in the robot's own arena.

    ``candidate`` is an :class:`~..adapt.neat.r2r.Candidate` of ``robot``; the batch runner and the
    ROS node call exactly this.
    """
    from thymio_adapt.world.planar.neat_controller import neat_controller, pack_genome_rows

    params, state = pack_genome_rows(
        candidate.genome, robot.learner.neat_config, float(world.robot.model.max_speed_units)
    )
    return float(task.evaluate(world, neat_controller, params, state)[0])


def make_robot(cfg: ExperimentConfig, index: int):
    """Robot ``index``'s :class:`~..adapt.neat.r2r.R2RRobot` (the same in any process)."""
    from thymio_adapt.studies.seed001.exchange import R2RRobot

    return R2RRobot(
        cfg.learning,
        index,
        cfg.robots,
        cfg.task.n_inputs,
        N_OUTPUTS,
        seed=cfg.seed,
        generations=generations(cfg),
        name=robot_names(cfg)[index],
    )


def make_robots(cfg: ExperimentConfig):
    return [make_robot(cfg, i) for i in range(cfg.robots)]


def run_r2r(
    cfg: ExperimentConfig,
    bag_path: Path | None = None,
    progress: Callable[[int], None] | None = None,
    keep_records: bool = True,
    meta: dict | None = None,
) -> R2RRunResult:
    """
    One repetition of seed 001 (``cfg.seed`` fixes everything).

    Optionally writes a bag whose metadata message holds ``meta`` (e.g. the design's config_id)
    plus the run's own facts.
    """
    from thymio_adapt.adapt.neat.params import config_text
    from thymio_adapt.studies.seed001.bag import NeatBagWriter

    check_seed001(cfg)
    start = time.perf_counter()
    k = cfg.robots
    robots = make_robots(cfg)
    arenas = [make_arena(cfg, i) for i in range(k)]
    max_fitness = float(cfg.task.max_fitness)
    res = R2RRunResult(cfg, bag=bag_path)
    writer = None
    if bag_path is not None:
        info = dict(meta or {})
        info.update(
            robots=k,
            generations=generations(cfg),
            population_per_robot=robots[0].pop_size,
            total_evaluations=total_evaluations(cfg),
            robot_names=[r.name for r in robots],
            neat_ini=config_text(cfg.learning, cfg.task.n_inputs, N_OUTPUTS, robots[0].pop_size),
        )
        writer = NeatBagWriter(bag_path, cfg.to_yaml(), info).__enter__()
    neat_time = 0.0
    evaluation = 0
    with frozen_heap():  # the genes made during the run are the collector's only work
        try:
            while not robots[0].done:
                while True:
                    t0 = time.perf_counter()
                    cands = [r.next_candidate() for r in robots]
                    if cands[0] is None:
                        break
                    neat_time += time.perf_counter() - t0
                    fitness = [
                        evaluate_in_arena(w, task, c, r)
                        for (w, task), c, r in zip(arenas, cands, robots)
                    ]
                    t0 = time.perf_counter()
                    now = arenas[0][0].time
                    for i, r in enumerate(robots):
                        rec = r.finish_evaluation(fitness[i])
                        if keep_records:
                            res.records.append(rec)
                        if writer:
                            writer.write_fitness(
                                rec, evaluation, now, max_fitness, r.rejected_total
                            )
                    evaluation += 1
                    res.robot_steps += k * arenas[0][1].steps
                    neat_time += time.perf_counter() - t0
                    if progress:
                        progress(k)
                t0 = time.perf_counter()
                offers = [r.offer() for r in robots]
                now = arenas[0][0].time
                # Algorithm 1: a random other robot's best replaces the worst if fitter
                for r in robots:
                    partner = r.choose_partner()
                    if partner is None:
                        continue
                    genome, fit = offers[partner]
                    ex = r.receive(genome, fit, robots[partner].name)
                    if keep_records:
                        res.exchanges.append(ex)
                    if writer:
                        writer.write_exchange(ex, now)
                for r in robots:
                    r.end_generation()
                neat_time += time.perf_counter() - t0
            res.sim_seconds = arenas[0][0].time
        finally:
            for w, _ in arenas:
                w.close()
            if writer:
                writer.__exit__(None, None, None)
    res.wall_seconds = time.perf_counter() - start
    res.neat_seconds = neat_time
    return res


__all__ = [
    "N_OUTPUTS",
    "R2RRunResult",
    "arena_rng",
    "check_seed001",
    "evaluate_in_arena",
    "generations",
    "make_arena",
    "make_robot",
    "make_robots",
    "robot_names",
    "run_r2r",
    "total_evaluations",
]
