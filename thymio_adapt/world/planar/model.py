"""
What the planar world needs to know about a robot.

A :class:`RobotModel` plus how its IR sensors sample space (rays per sensor, cone), its noise and
its input scaling.

:func:`planar_robot` is the one place that turns a robot name into these data (the Thymio from
:mod:`thymio_adapt.robots.thymio`, the e-puck from :mod:`thymio_adapt.robots.epuck`).

May import numpy and :mod:`thymio_adapt.robots`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from thymio_adapt.robots.model import RobotModel

#: robot names the planar world knows
PLANAR_ROBOTS = ("thymio", "epuck")


@dataclass(frozen=True, eq=False)
class PlanarRobot:
    """A robot model as the planar kernel takes it (all data, no behaviour)."""

    model: RobotModel
    #: rays per IR sensor, spread evenly over ``cone`` [rad] around the sensor's axis
    n_rays: int = 1
    cone: float = 0.0
    #: multiplicative wheel-speed noise SD (speed·(1 + sd·N(0, 1)) each step)
    wheel_noise_sd: float = 0.0
    #: additive IR noise SD in raw units (none on a reading of 0), and whether readings are rounded
    ir_noise_sd: float = 0.0
    ir_round: bool = False
    #: raw IR value that maps to network input 1 (inputs = raw / ir_input_scale)
    ir_input_scale: float = 1.0

    def __post_init__(self):
        if self.n_rays < 1:
            raise ValueError(f"n_rays must be >= 1, got {self.n_rays}")
        if not 0.0 <= self.cone < math.pi:
            raise ValueError(f"cone must be in [0, pi), got {self.cone}")
        if self.ir_input_scale <= 0:
            raise ValueError(f"ir_input_scale must be > 0, got {self.ir_input_scale}")

    @property
    def n_ir(self) -> int:
        return self.model.n_sensors

    def ray_offsets(self) -> np.ndarray:
        """
        Return the (n_rays, 2) cos, sin of each ray's angle relative to its sensor's axis.

        WallRaySensor.updateCones: orientation − cone/2 + i·cone/(n_rays − 1).
        """
        if self.n_rays == 1:
            a = np.zeros(1)
        else:
            a = -0.5 * self.cone + np.arange(self.n_rays) * self.cone / (self.n_rays - 1)
        return np.ascontiguousarray(np.stack((np.cos(a), np.sin(a)), axis=1))

    def reach(self) -> float:
        """Farthest a ray can see from the pose point: sensor distance + IR range."""
        p = self.model.sensor_poses
        return float(np.max(np.hypot(p[:, 0], p[:, 1])) + self.model.ir_max_range)

    def with_(self, **changes) -> "PlanarRobot":
        return replace(self, **changes)


def planar_robot(
    name: str, *, ir_noise_sd: float | None = None, wheel_noise_sd: float | None = None
) -> PlanarRobot:
    """
    Return the planar data of robot ``name`` (see :data:`PLANAR_ROBOTS`).

    The noise levels default to the robot's own (Thymio: none on the wheels, 10 raw units on IR as
    in the pybullet world; e-puck: the original code's, 5 % on the wheels, none on IR).
    """
    if name == "thymio":
        from thymio_adapt.robots import thymio

        # IR noise 10 raw units: the pybullet world's default (our choice)
        base = PlanarRobot(
            thymio.THYMIO,
            n_rays=1,
            cone=0.0,
            wheel_noise_sd=0.0,
            ir_noise_sd=10.0,
            ir_round=True,
            ir_input_scale=thymio.MAX_VALUE,
        )
    elif name == "epuck":
        from thymio_adapt.robots import epuck

        base = PlanarRobot(
            epuck.EPUCK,
            n_rays=epuck.IR_RAYS,
            cone=epuck.IR_CONE,
            wheel_noise_sd=epuck.WHEEL_NOISE_SD,
            ir_noise_sd=epuck.IR_NOISE_SD,
            ir_round=False,
            ir_input_scale=1.0,
        )
    else:
        raise ValueError(
            f"unknown robot {name!r} for the planar world; known: {', '.join(PLANAR_ROBOTS)}"
        )
    changes = {}
    if ir_noise_sd is not None:
        changes["ir_noise_sd"] = float(ir_noise_sd)
    if wheel_noise_sd is not None:
        changes["wheel_noise_sd"] = float(wheel_noise_sd)
    return base.with_(**changes) if changes else base


def as_planar_robot(robot) -> PlanarRobot:
    """
    Convert a name, a :class:`RobotModel` or a :class:`PlanarRobot` to a PlanarRobot.

    A known model name keeps its planar extras (rays, cone, noise) with the given model's geometry;
    an unknown model gets one ray per sensor, no noise, inputs scaled by its largest IR value.
    """
    if isinstance(robot, PlanarRobot):
        return robot
    if isinstance(robot, str):
        return planar_robot(robot)
    if robot.name in PLANAR_ROBOTS:
        return planar_robot(robot.name).with_(model=robot)
    return PlanarRobot(robot, ir_input_scale=float(max(np.max(robot.ir_value), 1e-12)))
