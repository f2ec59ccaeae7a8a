"""
The robot model a world, a controller and a HAL take as data (:class:`RobotModel`).

A differential-drive robot with a ring of horizontal distance sensors: what they see (names,
poses, the raw-value curve), how it moves (wheel axis, speed units) and how big it is (body
disc). Conversions twist ↔ wheels and raw value → range live here, so every user agrees.

May import numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class RobotModel:
    """One robot type. Arrays are read-only; units: metres, radians, the robot's speed units."""

    name: str
    sensor_names: tuple[str, ...]
    #: (n_sensors, 3) x, y, yaw of each sensor in the robot frame (x forward, y left, origin at the
    #: midpoint of the wheel axis)
    sensor_poses: np.ndarray
    wheel_axis: float
    wheel_radius: float
    speed_units_per_mps: float
    max_speed_units: float
    body_offset: float  # body disc centre ahead of the wheel axis
    body_radius: float
    body_height: float
    mass: float
    #: raw reading vs obstacle distance, linearly interpolated; 0 beyond the last distance
    ir_distance: np.ndarray
    ir_value: np.ndarray

    def __post_init__(self):
        if self.sensor_poses.shape != (len(self.sensor_names), 3):
            raise ValueError(f"{self.name}: sensor_poses must be ({len(self.sensor_names)}, 3)")

    @property
    def n_sensors(self) -> int:
        return len(self.sensor_names)

    @property
    def ir_max_range(self) -> float:
        """Beyond this distance [m] a sensor reads 0."""
        return float(self.ir_distance[-1])

    # -- conversions ------------------------------------------------------------------------
    def clip_speed(self, units: float) -> float:
        return float(np.clip(units, -self.max_speed_units, self.max_speed_units))

    def twist_to_wheels(self, linear: float, angular: float) -> tuple[float, float]:
        """
        Differential drive.

        A Twist (m/s, rad/s) as (left, right) wheel targets in speed units.
        """
        left = (linear - angular * self.wheel_axis / 2.0) * self.speed_units_per_mps
        right = (linear + angular * self.wheel_axis / 2.0) * self.speed_units_per_mps
        return self.clip_speed(left), self.clip_speed(right)

    def wheels_to_twist(self, left: float, right: float) -> tuple[float, float]:
        """(left, right) speed units as (linear m/s, angular rad/s)."""
        vl, vr = left / self.speed_units_per_mps, right / self.speed_units_per_mps
        return 0.5 * (vl + vr), (vr - vl) / self.wheel_axis

    def raw_to_range(self, value: float) -> float:
        """
        Distance [m] for a raw reading by inverting the monotone part of the IR curve.

        +inf when nothing is seen.
        """
        if value <= 0:
            return math.inf
        mono = slice(int(np.argmax(self.ir_value)), None)
        d, v = self.ir_distance[mono], self.ir_value[mono]
        return float(np.interp(value, v[::-1], d[::-1]))
