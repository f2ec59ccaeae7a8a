"""Obstacle-avoidance fitness of seed 000: f = Σ_t s_trans·(1 − s_rot)·(1 − v_sens).

``task: {name: obstacle_avoidance}`` (the default). May import numpy and the config.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..config.base import Section
from ..config.registry import register
from . import TaskBase


class ObstacleAvoidanceConfig(Section):
    """Obstacle-avoidance fitness f = Σ s_trans·(1 − s_rot)·(1 − v_sens)."""

    name: Literal["obstacle_avoidance"] = Field("obstacle_avoidance", description="task plug-in")
    max_fitness: float = Field(105_000.0, gt=0.0, le=1e9, description="theoretical maximum "
                               "(2·m_max·steps = 2·300·175, seed 000)")
    sensor_max: float = Field(4500.0, gt=0.0, le=10_000.0, description="raw reading mapped to v_sens = 1 "
                              "(Thymio's largest raw value, seed 000)")
    rotation_divisor: Literal["max_speed", "twice_max_speed"] = Field(
        "max_speed", description="s_rot = |left - right| / m_max clipped to 1 (original code: "
        "original_code_ICES.py:480-487, m_max = 300) or / (2 m_max) (project before issue 7)")


class ObstacleAvoidance(TaskBase):
    """Per-step reward from the commanded wheel speeds and all proximity sensors.

    - s_trans: left + right speed as assigned to the motors (not normalised);
    - s_rot: |left − right| / m_max clipped to 1 (``rotation_divisor: max_speed``, the original
      code) or / (2·m_max) (``twice_max_speed``), in [0, 1];
    - v_sens: the reading of the sensor nearest to an obstacle / sensor_max, in [0, 1], over
      all sensors whatever the genome (else a robot without front sensors pressed against a
      wall at full speed would score the maximum, seed 000 sec. III-C).
    """

    def __init__(self, cfg, n_robots: int = 1, robot=None):
        super().__init__(n_robots)
        self.max_speed = cfg.controller.max_speed
        self.sensor_max = cfg.task.sensor_max
        self.max_fitness = cfg.task.max_fitness
        self.rotation_scale = self.max_speed * (2.0 if cfg.task.rotation_divisor == "twice_max_speed" else 1.0)

    def step_reward(self, motors: np.ndarray, raw: np.ndarray, world=None) -> np.ndarray:
        left, right = motors[:, 0], motors[:, 1]
        s_trans = left + right
        s_rot = np.minimum(np.abs(left - right) / self.rotation_scale, 1.0)
        v_sens = np.clip(raw.max(axis=1) / self.sensor_max, 0.0, 1.0)
        return s_trans * (1.0 - s_rot) * (1.0 - v_sens)


register("task", ObstacleAvoidanceConfig, ObstacleAvoidance)
