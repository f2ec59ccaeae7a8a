"""ROS-free records exchanged by robots and logged per evaluation.

They mirror the interface files in ``msg_defs/msg`` field by field, so the in-process runner,
the ROS nodes and the bag writer all speak the same data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np

#: Thymio ``prox.horizontal`` order; genome bit i switches sensor i.
SENSOR_NAMES: tuple[str, ...] = (
    "left", "center_left", "center", "center_right", "right", "rear_left", "rear_right",
)
N_SENSORS = len(SENSOR_NAMES)
#: 7 sensor weights + 1 bias per motor, left motor first.
N_WEIGHTS = 2 * (N_SENSORS + 1)


class StepKind(IntEnum):
    """Why a memome was evaluated (the constants of FitnessRecord.msg)."""

    INITIAL = 0
    INDIVIDUAL = 1
    SOCIAL = 2
    REEVALUATION = 3


@dataclass(frozen=True)
class GenomeBroadcast:
    sender: str
    generation: int
    evaluation: int
    active_sensors: tuple[bool, ...]
    fitness: float
    stamp: float = 0.0  # seconds (sim time)


@dataclass(frozen=True)
class MemomeBroadcast:
    sender: str
    generation: int
    evaluation: int
    active_sensors: tuple[bool, ...]
    weights: tuple[float, ...]
    fitness: float
    stamp: float = 0.0


@dataclass(frozen=True)
class FitnessRecord:
    robot: str
    evaluation: int
    generation: int
    age: int
    active_sensors: tuple[bool, ...]
    step_kind: StepKind
    fitness: float
    current_fitness: float
    accepted: bool
    sigma: float
    max_fitness: float
    rejected_messages: int = 0
    stamp: float = 0.0

    @property
    def normalized(self) -> float:
        """Current-memome fitness divided by the theoretical maximum (the seed's y-axis)."""
        return self.current_fitness / self.max_fitness


_FROM_MESSAGE = {
    "str": str, "int": int, "float": float, "bool": bool,
    "tuple[bool, ...]": lambda v: tuple(bool(b) for b in v),
    "tuple[float, ...]": lambda v: tuple(float(x) for x in v),
    "StepKind": lambda v: StepKind(int(v)),
}


def message_fields(rec, sequence=list) -> dict:
    """A record's fields (all but ``stamp``) as keyword arguments for its message type; arrays
    are built with ``sequence`` (lists for rclpy, numpy arrays for rosbags)."""
    out = {}
    for f in fields(rec):
        if f.name == "stamp":
            continue
        value = getattr(rec, f.name)
        if f.type == "tuple[bool, ...]":
            value = sequence([bool(b) for b in value])
        elif f.type == "tuple[float, ...]":
            value = sequence([float(x) for x in value])
        elif f.type == "StepKind":
            value = int(value)
        out[f.name] = value
    return out


def record_from_message(cls, msg, stamp: float):
    """The record of type ``cls`` that a (rclpy or rosbags) message holds."""
    return cls(stamp=stamp, **{f.name: _FROM_MESSAGE[f.type](getattr(msg, f.name))
                               for f in fields(cls) if f.name != "stamp"})


class RejectedMessage(ValueError):
    """A broadcast from another robot that must not reach a store."""


def _check_common(msg, own_name: str) -> None:
    if not isinstance(msg.sender, str) or not msg.sender:
        raise RejectedMessage("empty sender")
    if msg.sender == own_name:
        raise RejectedMessage(f"sender {msg.sender!r} is this robot")
    if len(msg.active_sensors) != N_SENSORS:
        raise RejectedMessage(f"active_sensors has {len(msg.active_sensors)} entries, expected {N_SENSORS}")
    if not all(isinstance(b, (bool, np.bool_)) for b in msg.active_sensors):
        raise RejectedMessage("active_sensors must be booleans")
    if not isinstance(msg.fitness, (int, float)) or not math.isfinite(msg.fitness):
        raise RejectedMessage(f"fitness {msg.fitness!r} is not a finite number")


def validate_genome(msg: GenomeBroadcast, own_name: str, max_fitness: float) -> None:
    """Raise RejectedMessage unless ``msg`` is a well-formed genome from another robot."""
    _check_common(msg, own_name)
    if abs(msg.fitness) > 2 * max_fitness:
        raise RejectedMessage(f"fitness {msg.fitness} outside ±{2 * max_fitness}")


def validate_memome(msg: MemomeBroadcast, own_name: str, weight_range: float, max_fitness: float) -> None:
    """Raise RejectedMessage unless ``msg`` is a well-formed memome from another robot."""
    _check_common(msg, own_name)
    if abs(msg.fitness) > 2 * max_fitness:
        raise RejectedMessage(f"fitness {msg.fitness} outside ±{2 * max_fitness}")
    if len(msg.weights) != N_WEIGHTS:
        raise RejectedMessage(f"weights has {len(msg.weights)} entries, expected {N_WEIGHTS}")
    w = np.asarray(msg.weights, dtype=float)
    if not np.all(np.isfinite(w)):
        raise RejectedMessage("weights contain NaN or infinity")
    if np.any(np.abs(w) > weight_range):
        raise RejectedMessage(f"weights outside [-{weight_range}, {weight_range}]")
