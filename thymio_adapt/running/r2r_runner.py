"""Seed 001's batch runner: one run = k robots (1, 2 or 4) learning foraging with NEAT, Algorithm 1.

Every robot is an :class:`~thymio_adapt.adapt.neat.r2r.R2RRobot` in an arena of its own of one
:class:`~thymio_adapt.world.planar.world.PlanarWorld` (``task.separate_arenas``). Individual j of
every robot is evaluated at the same time, in one compiled ``run_steps`` block of ``task.steps``
(1000) control steps with :func:`~thymio_adapt.world.planar.neat_controller.neat_controller`; the task
re-places robots pressed against a wall at the start of each evaluation (the seed's rule) and
nothing else is reset (on-line learning). After the generation each robot picks a random other
robot, receives its best individual (replacing its own worst if fitter) and NEAT makes the next
generation -- the event sequence a ROS node would drive on the same per-robot object.

Budget (paper sec. 4): ``evaluations`` is the *run's* budget, all robots together (the paper's
20 000; note: seed 000 counts evaluations per robot); generations = ceil(budget / one-robot
population size) (:func:`~thymio_adapt.adapt.neat.params.generations_for_budget`: 334 for size
60), each robot's population = one-robot size / k. Seeded: the world from
:func:`.seeding.world_rng`, robot i's NEAT and partner streams keyed by (seed, i); same
config ⇒ identical run.

The bag (:mod:`thymio_adapt.bags.neat_bag`): the configuration, the neat-python INI, one
NeatFitnessRecord per evaluation, one NeatGenome per exchange.

May import everything but ``ros``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..config import ConfigError, ExperimentConfig
from .seeding import world_rng

N_OUTPUTS = 2  # left and right wheel (paper sec. 3.2)


def check_seed001(cfg: ExperimentConfig) -> None:
    """ConfigError unless ``cfg`` is a seed-001 configuration this runner can run."""
    from ..adapt.neat.params import robot_population_size

    problems = []
    if getattr(cfg.learning, "type", None) != "neat":
        problems.append(f"learning.type must be 'neat' (got {getattr(cfg.learning, 'type', None)!r})")
    if getattr(cfg.task, "name", None) != "foraging":
        problems.append(f"task.name must be 'foraging' (got {getattr(cfg.task, 'name', None)!r})")
    if getattr(cfg.world, "backend", None) != "planar":
        problems.append(f"world.backend must be 'planar' (got {getattr(cfg.world, 'backend', None)!r})")
    elif cfg.task.name == "foraging" and cfg.robot != cfg.task.robot:
        problems.append(f"robot ({cfg.robot!r}) must be the task's robot task.robot ({cfg.task.robot!r})")
    if problems:
        raise ConfigError(f"{cfg.name}: not a seed-001 run: " + "; ".join(problems))
    robot_population_size(cfg.learning, cfg.robots)  # ConfigError when the split is impossible


def generations(cfg: ExperimentConfig) -> int:
    from ..adapt.neat.params import generations_for_budget

    return generations_for_budget(cfg.evaluations, cfg.learning)


def total_evaluations(cfg: ExperimentConfig) -> int:
    """Evaluations the run makes, all robots together (generations × one-robot size)."""
    return generations(cfg) * cfg.learning.population_size


def robot_names(cfg: ExperimentConfig) -> list[str]:
    from ..names import robot_names as names

    return names(cfg.robots, prefix=f"{cfg.robot}_")


@dataclass
class R2RRunResult:
    config: ExperimentConfig
    records: list = field(default_factory=list)      # EvaluationRecord, in evaluation order
    exchanges: list = field(default_factory=list)    # ExchangeRecord, per generation in robot order
    bag: Path | None = None
    wall_seconds: float = 0.0
    sim_seconds: float = 0.0
    robot_steps: int = 0
    neat_seconds: float = 0.0                        # NEAT and network packing (not the world)

    @property
    def robot_steps_per_second(self) -> float:
        return self.robot_steps / self.wall_seconds if self.wall_seconds > 0 else float("inf")


def make_robots(cfg: ExperimentConfig):
    from ..adapt.neat.r2r import R2RRobot

    gens = generations(cfg)
    return [R2RRobot(cfg.learning, i, cfg.robots, cfg.task.n_inputs, N_OUTPUTS, seed=cfg.seed, generations=gens,
                     name=name) for i, name in enumerate(robot_names(cfg))]


def run_r2r(cfg: ExperimentConfig, bag_path: Path | None = None, progress: Callable[[int], None] | None = None,
            keep_records: bool = True, meta: dict | None = None) -> R2RRunResult:
    """One repetition of seed 001 (``cfg.seed`` fixes everything); optionally writes a bag whose
    metadata message holds ``meta`` (e.g. the design's config_id) plus the run's own facts."""
    from ..adapt.neat.params import config_text
    from ..bags.neat_bag import NeatBagWriter
    from ..controllers.neat_network import pack_genome
    from ..world.planar.neat_controller import neat_controller, pack_rows
    from ..tasks import make_task
    from ..world import make_world

    check_seed001(cfg)
    start = time.perf_counter()
    k = cfg.robots
    robots = make_robots(cfg)
    task = make_task(cfg, k)
    world = make_world(cfg.world, k, cfg.timing.control_period, world_rng(cfg.seed), cfg.robot_model(), task=cfg.task)
    max_speed = float(world.robot.model.max_speed_units)
    max_fitness = float(cfg.task.max_fitness)
    res = R2RRunResult(cfg, bag=bag_path)
    writer = None
    if bag_path is not None:
        info = dict(meta or {})
        info.update(robots=k, generations=generations(cfg), population_per_robot=robots[0].pop_size,
                    total_evaluations=total_evaluations(cfg), robot_names=[r.name for r in robots],
                    neat_ini=config_text(cfg.learning, cfg.task.n_inputs, N_OUTPUTS, robots[0].pop_size))
        writer = NeatBagWriter(bag_path, cfg.to_yaml(), info).__enter__()
    neat_time = 0.0
    evaluation = 0
    try:
        while not robots[0].done:
            while True:
                t0 = time.perf_counter()
                cands = [r.next_candidate() for r in robots]
                if cands[0] is None:
                    break
                params, state = pack_rows([pack_genome(c.genome, r.learner.neat_config)
                                           for c, r in zip(cands, robots)], max_speed)
                neat_time += time.perf_counter() - t0
                fitness = task.evaluate(world, neat_controller, params, state)
                t0 = time.perf_counter()
                now = world.time
                for i, r in enumerate(robots):
                    rec = r.finish_evaluation(float(fitness[i]))
                    if keep_records:
                        res.records.append(rec)
                    if writer:
                        writer.write_fitness(rec, evaluation, now, max_fitness, r.rejected_total)
                evaluation += 1
                res.robot_steps += k * task.steps
                neat_time += time.perf_counter() - t0
                if progress:
                    progress(k)
            t0 = time.perf_counter()
            offers = [r.offer() for r in robots]
            now = world.time
            for r in robots:   # Algorithm 1: a random other robot's best replaces the worst if fitter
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
        res.sim_seconds = world.time
    finally:
        world.close()
        if writer:
            writer.__exit__(None, None, None)
    res.wall_seconds = time.perf_counter() - start
    res.neat_seconds = neat_time
    return res


__all__ = ["N_OUTPUTS", "R2RRunResult", "check_seed001", "generations", "make_robots", "robot_names", "run_r2r",
           "total_evaluations"]
