"""
Per-run measures.

The normalised fitness curve, end-of-generation fitness, active sensors and the level of agreement
(seed 000, sec. V, figs. 6–10).

Robots that died (ROS runs) are handled like the seed's broken robots, which it excludes from the
graphs: a robot is a *survivor* when it has at least ``survival_fraction`` (default 90 %) as many
evaluations as the robot with the most; the others are listed as ``dropped`` and ignored. All
measures then use the evaluation indices that every survivor has (so the curve of a run ends
where its shortest survivor ends, and a lost record removes that index for the whole run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from thymio_adapt.bags.bagio import RunData, natural_key
from thymio_adapt.config import ExperimentConfig
from thymio_adapt.records import FitnessRecord, StepKind
from thymio_adapt.analysis.load import evolution_enabled, expected_robots, lifetime, variant_name

SURVIVAL_FRACTION = 0.9


def active_count(layout: Sequence[bool]) -> int:
    """Return the number of active sensors in one genome."""
    return int(sum(bool(b) for b in layout))


def agreement(layouts: Sequence[Sequence[bool]]) -> int:
    """
    Level of agreement.

    How many of the sensors have the same status (all active or all inactive) in every layout;
    ``N_SENSORS`` (7) means identical layouts.
    """
    rows = [tuple(bool(b) for b in layout) for layout in layouts]
    if not rows:
        raise ValueError("agreement needs at least one layout")
    width = len(rows[0])
    if any(len(r) != width for r in rows):
        raise ValueError("layouts differ in length")
    m = np.array(rows, dtype=bool)
    return int(np.sum(m.all(axis=0) | (~m).all(axis=0)))


@dataclass
class RunMetrics:
    bag: str
    variant: str
    evolution: bool
    robots: list[str]
    survivors: list[str]
    dropped: list[str]
    expected_robots: int | None
    evaluations: list[int]  # 0-based indices common to all survivors
    curve: list[float]  # mean over survivors of current_fitness / max_fitness
    final_fitness: float
    generations: list[int] = field(default_factory=list)  # complete generations (0-based)
    generation_fitness: list[float] = field(default_factory=list)
    active_sensors: list[list[int]] = field(default_factory=list)  # per generation, per survivor
    agreement: list[int] = field(default_factory=list)
    step_counts: dict[str, int] = field(default_factory=dict)
    accepted_counts: dict[str, int] = field(default_factory=dict)
    rejected_messages: int = 0
    genome_broadcasts: int = 0
    memome_broadcasts: int = 0


def _fallback_max(config) -> float | None:
    if isinstance(config, ExperimentConfig):
        return config.task.max_fitness
    task = config.get("task") if isinstance(config, dict) else None
    value = task.get("max_fitness") if isinstance(task, dict) else None
    return float(value) if isinstance(value, (int, float)) and value > 0 else None


def _normalized(rec: FitnessRecord, fallback: float | None) -> float:
    mx = rec.max_fitness
    if not (math.isfinite(mx) and mx > 0):
        mx = fallback if fallback else math.nan
    return rec.current_fitness / mx


def run_metrics(run: RunData, survival_fraction: float = SURVIVAL_FRACTION) -> RunMetrics:
    """All per-run measures of one bag; ValueError when it holds no usable fitness records."""
    if not run.fitness:
        raise ValueError(f"{run.path}: no fitness records")
    per_robot: dict[str, dict[int, FitnessRecord]] = {}
    for rec in run.fitness:  # sorted by (robot, evaluation, stamp): the last duplicate wins
        per_robot.setdefault(rec.robot, {})[rec.evaluation] = rec
    robots = sorted(per_robot, key=natural_key)
    most = max(len(v) for v in per_robot.values())
    survivors = [r for r in robots if len(per_robot[r]) >= survival_fraction * most]
    dropped = [r for r in robots if r not in survivors]
    common = sorted(set.intersection(*(set(per_robot[r]) for r in survivors)))
    if not common:
        raise ValueError(f"{run.path}: the surviving robots share no evaluation index")
    fallback = _fallback_max(run.config)
    curve = [
        float(np.mean([_normalized(per_robot[r][k], fallback) for r in survivors])) for k in common
    ]

    m = RunMetrics(
        bag=run.path.name,
        variant=variant_name(run.config),
        evolution=evolution_enabled(run.config),
        robots=robots,
        survivors=survivors,
        dropped=dropped,
        expected_robots=expected_robots(run.config),
        evaluations=common,
        curve=curve,
        final_fitness=curve[-1],
        genome_broadcasts=len(run.genomes),
        memome_broadcasts=len(run.memomes),
    )

    # descriptive counts over all records of all robots (dropped ones included)
    m.step_counts = {k.name: 0 for k in StepKind}
    m.accepted_counts = {k.name: 0 for k in StepKind}
    for rec in run.fitness:
        m.step_counts[rec.step_kind.name] += 1
        m.accepted_counts[rec.step_kind.name] += int(rec.accepted)
    m.rejected_messages = int(
        sum(max(r.rejected_messages for r in recs.values()) for recs in per_robot.values())
    )

    if m.evolution:
        _generation_measures(m, per_robot, survivors, set(common), lifetime(run.config), fallback)
    return m


def _generation_measures(
    m: RunMetrics, per_robot, survivors, common: set[int], life, fallback
) -> None:
    """
    End-of-generation record per survivor = its last record (within ``common``) of that generation.

    A generation counts when it is complete for every survivor: the robot has moved on to a later
    generation, or the last record's age reached the lifetime.
    """
    ends: dict[str, dict[int, FitnessRecord]] = {}
    complete: list[set[int]] = []
    for robot in survivors:
        last: dict[int, FitnessRecord] = {}
        for k in sorted(common):
            rec = per_robot[robot][k]
            last[rec.generation] = rec
        top = max(last)
        done = {g for g in last if g < top or (life is not None and last[g].age >= life)}
        ends[robot] = last
        complete.append(done)
    gens = sorted(set.intersection(*complete)) if complete else []
    for g in gens:
        recs = [ends[r][g] for r in survivors]
        m.generations.append(int(g))
        m.generation_fitness.append(float(np.mean([_normalized(rec, fallback) for rec in recs])))
        m.active_sensors.append([active_count(rec.active_sensors) for rec in recs])
        m.agreement.append(agreement([rec.active_sensors for rec in recs]))


__all__ = ["RunMetrics", "SURVIVAL_FRACTION", "active_count", "agreement", "run_metrics"]
