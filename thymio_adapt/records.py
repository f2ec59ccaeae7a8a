"""
ROS-free records exchanged by robots and logged per evaluation (the swarm's vocabulary).

They mirror the interface files in ``msg_defs/msg`` field by field, so the in-process runner,
the ROS nodes and the bag writer all speak the same data; conversion to and from messages is in
:mod:`thymio_adapt.bags.convert`. Sequences (active sensors, weights) have whatever length the
robot and its controller give them; the seed-000 Thymio shape below is for analysis of its bags.

Also the live parameter change (:class:`ParamChange`), a record of the run as the others.

May import the standard library and :mod:`thymio_adapt.robots` only.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from enum import IntEnum
from typing import Any

from thymio_adapt.robots.thymio import SENSOR_NAMES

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


#: the fields a running engine may change (read at evaluation boundaries only)
LIVE = (
    "social.threshold",
    "social.rate",
    "learning.sigma_initial",
    "learning.sigma_min",
    "learning.sigma_max",
    "learning.reevaluation_rate",
    "learning.reevaluation_weight",
)
#: longest JSON text of one change taken from a message
MAX_JSON = 2000


@dataclass(frozen=True)
class ParamChange:
    """Robot ``robot``'s field ``name`` set from ``old`` to ``new`` during ``evaluation``."""

    robot: str
    evaluation: int
    name: str
    old: Any
    new: Any
    stamp: float = 0.0  # sim seconds when it was set

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str, *, robots=None, budget: int | None = None) -> "ParamChange":
        """
        Parse and check one change (ValueError naming what is wrong).

        ``robots``/``budget``: the run's roster and evaluations, when known (a message from the
        graph is checked against them).
        """
        if not isinstance(text, str) or len(text) > MAX_JSON:
            raise ValueError(f"a parameter change is a JSON text of at most {MAX_JSON} characters")
        data = json.loads(text)
        if not isinstance(data, dict) or set(data) != {"robot", "evaluation", "name", "old",
                                                       "new", "stamp"}:
            raise ValueError("a parameter change has robot, evaluation, name, old, new, stamp")
        change = cls(**data)
        if not isinstance(change.robot, str) or (
            robots is not None and change.robot not in robots
        ):
            raise ValueError(f"parameter change for {change.robot!r}: not a robot of the run")
        if change.name not in LIVE:
            raise ValueError(f"parameter change of {change.name!r}: not a live field")
        ev = change.evaluation
        if not isinstance(ev, int) or ev < 0 or (budget is not None and ev > budget):
            raise ValueError(f"parameter change at evaluation {ev!r}: outside the run")
        for v in (change.old, change.new, change.stamp):
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ValueError(f"parameter change value {v!r} is not a finite number")
        return change
