"""
ROS-free records exchanged by robots and logged per evaluation (the swarm's vocabulary).

They mirror the interface files in ``msg_defs/msg`` field by field, so the in-process runner,
the ROS nodes and the bag writer all speak the same data; conversion to and from messages is in
:mod:`thymio_adapt.bags.convert`. Sequences (active sensors, weights) have whatever length the
robot and its controller give them; the seed-000 Thymio shape below is for analysis of its bags.

May import the standard library and :mod:`thymio_adapt.robots` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from .robots.thymio import SENSOR_NAMES

#: The seed-000 Thymio's sensors (genome bit i switches sensor i) and perceptron size
#: (7 sensor weights + 1 bias per motor, left motor first).
N_SENSORS = len(SENSOR_NAMES)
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
    #: social step: the robot whose memome was recombined and its evaluation ("" / -1 otherwise)
    source_robot: str = ""
    source_evaluation: int = -1

    @property
    def normalized(self) -> float:
        """Current-memome fitness divided by the theoretical maximum (the seed's y-axis)."""
        return self.current_fitness / self.max_fitness
