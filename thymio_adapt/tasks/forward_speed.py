"""
A trivial second task: reward the forward wheel speed, f = Σ_t (left + right)/2.

``task: {name: forward_speed}``. No sensors, no world: it shows that a task is one module and
one config choice, and is the task of the plug-in test. May import numpy and the config.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from thymio_adapt.config.base import Section
from thymio_adapt.config.registry import register
from thymio_adapt.tasks import TaskBase


class ForwardSpeedConfig(Section):
    """Mean commanded wheel speed, summed over the measured steps."""

    name: Literal["forward_speed"] = Field("forward_speed", description="task plug-in")
    max_fitness: float = Field(
        52_500.0,
        gt=0.0,
        le=1e9,
        description="theoretical maximum (m_max·steps " "= 300·175, our choice)",
    )


class ForwardSpeed(TaskBase):

    def __init__(self, cfg, n_robots: int = 1, robot=None):
        super().__init__(n_robots)
        self.max_fitness = cfg.task.max_fitness

    def step_reward(self, motors: np.ndarray, inputs: np.ndarray, world=None) -> np.ndarray:
        return 0.5 * (motors[:, 0] + motors[:, 1])


register("task", ForwardSpeedConfig, ForwardSpeed)
