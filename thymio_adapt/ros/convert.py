"""Conversions between the ROS-free records and the rclpy messages of thymio_adapt_msgs."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from thymio_adapt_msgs.msg import FitnessRecord as FitnessMsg
from thymio_adapt_msgs.msg import Genome as GenomeMsg
from thymio_adapt_msgs.msg import Memome as MemomeMsg

from ..records import FitnessRecord, GenomeBroadcast, MemomeBroadcast, StepKind


def to_time(seconds: float) -> Time:
    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_time(t: Time) -> float:
    return t.sec + t.nanosec * 1e-9


def genome_to_ros(rec: GenomeBroadcast) -> GenomeMsg:
    return GenomeMsg(stamp=to_time(rec.stamp), sender=rec.sender, generation=rec.generation,
                     evaluation=rec.evaluation, active_sensors=list(rec.active_sensors), fitness=rec.fitness)


def memome_to_ros(rec: MemomeBroadcast) -> MemomeMsg:
    return MemomeMsg(stamp=to_time(rec.stamp), sender=rec.sender, generation=rec.generation,
                     evaluation=rec.evaluation, active_sensors=list(rec.active_sensors),
                     weights=list(rec.weights), fitness=rec.fitness)


def fitness_to_ros(rec: FitnessRecord) -> FitnessMsg:
    return FitnessMsg(
        stamp=to_time(rec.stamp), robot=rec.robot, evaluation=rec.evaluation, generation=rec.generation,
        age=rec.age, active_sensors=list(rec.active_sensors), step_kind=int(rec.step_kind),
        fitness=rec.fitness, current_fitness=rec.current_fitness, accepted=rec.accepted, sigma=rec.sigma,
        max_fitness=rec.max_fitness, rejected_messages=rec.rejected_messages,
    )


def genome_from_ros(msg: GenomeMsg) -> GenomeBroadcast:
    return GenomeBroadcast(sender=msg.sender, generation=msg.generation, evaluation=msg.evaluation,
                           active_sensors=tuple(bool(b) for b in msg.active_sensors),
                           fitness=float(msg.fitness), stamp=from_time(msg.stamp))


def memome_from_ros(msg: MemomeMsg) -> MemomeBroadcast:
    return MemomeBroadcast(sender=msg.sender, generation=msg.generation, evaluation=msg.evaluation,
                           active_sensors=tuple(bool(b) for b in msg.active_sensors),
                           weights=tuple(float(w) for w in msg.weights), fitness=float(msg.fitness),
                           stamp=from_time(msg.stamp))


def fitness_from_ros(msg: FitnessMsg) -> FitnessRecord:
    return FitnessRecord(
        robot=msg.robot, evaluation=msg.evaluation, generation=msg.generation, age=msg.age,
        active_sensors=tuple(bool(b) for b in msg.active_sensors), step_kind=StepKind(msg.step_kind),
        fitness=msg.fitness, current_fitness=msg.current_fitness, accepted=msg.accepted, sigma=msg.sigma,
        max_fitness=msg.max_fitness, rejected_messages=msg.rejected_messages, stamp=from_time(msg.stamp),
    )


def finite(x: float) -> bool:
    return isinstance(x, float) and math.isfinite(x)
