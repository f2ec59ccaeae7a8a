"""Obstacle-avoidance fitness of seed 000: f = Σ_t s_trans·(1 − s_rot)·(1 − v_sens)."""

from __future__ import annotations

import numpy as np

from ..config import ExperimentConfig


class ObstacleAvoidance:
    """Per-step reward from the commanded wheel speeds and all 7 proximity sensors.

    - s_trans: left + right speed as assigned to the motors (not normalised);
    - s_rot: |left − right| / (2·m_max), in [0, 1];
    - v_sens: the reading of the sensor nearest to an obstacle / sensor_max, in [0, 1], over
      all 7 sensors whatever the genome (else a robot without front sensors pressed against a
      wall at full speed would score the maximum, seed 000 sec. III-C).
    """

    def __init__(self, cfg: ExperimentConfig):
        self.max_speed = cfg.controller.max_speed
        self.sensor_max = cfg.task.sensor_max
        self.max_fitness = cfg.task.max_fitness

    def step_reward(self, motors: np.ndarray, raw: np.ndarray) -> np.ndarray:
        left, right = motors[:, 0], motors[:, 1]
        s_trans = left + right
        s_rot = np.abs(left - right) / (2.0 * self.max_speed)
        v_sens = np.clip(raw.max(axis=1) / self.sensor_max, 0.0, 1.0)
        return s_trans * (1.0 - s_rot) * (1.0 - v_sens)
