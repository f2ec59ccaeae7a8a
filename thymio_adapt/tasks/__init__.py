"""Tasks: per-step reward of the robots' behaviour, summed over an evaluation."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..config import ExperimentConfig
from .obstacle_avoidance import ObstacleAvoidance


class Task(Protocol):
    max_fitness: float

    def step_reward(self, motors: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """(n, 2) motor commands and (n, 7) raw proximity → (n,) reward of this step."""


def make_task(cfg: ExperimentConfig) -> Task:
    if cfg.task.name == "obstacle_avoidance":
        return ObstacleAvoidance(cfg)
    raise ValueError(f"unknown task {cfg.task.name!r}")


__all__ = ["Task", "ObstacleAvoidance", "make_task"]
