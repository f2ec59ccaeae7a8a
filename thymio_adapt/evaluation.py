"""One evaluation period for n robots in lock-step: recovery steps, then measured steps.

Shared by the in-process runner (all robots of the arena at once) and the ROS engine node
(n = 1): feed it the proximity readings of each control step, send out the motor commands it
returns, and read the fitness when :attr:`finished`.
"""

from __future__ import annotations

import numpy as np

from .config import ExperimentConfig
from .controller import Controllers
from .tasks import make_task


class EvaluationCycle:
    def __init__(self, cfg: ExperimentConfig, n: int):
        self.n = n
        self.recovery_steps = cfg.timing.recovery_steps
        self.total_steps = cfg.timing.recovery_steps + cfg.timing.evaluation_steps
        self.controllers = Controllers(cfg.controller, n)
        self.task = make_task(cfg)
        self.fitness = np.zeros(n)
        self.steps = self.total_steps  # nothing running until begin()

    def begin(self, candidates) -> None:
        """Start evaluating one candidate per robot (engine.Candidate or anything with
        ``weights`` and ``genome``)."""
        if len(candidates) != self.n:
            raise ValueError(f"expected {self.n} candidates, got {len(candidates)}")
        for i, c in enumerate(candidates):
            self.controllers.load(i, c.weights, c.genome)
        self.fitness[:] = 0.0
        self.steps = 0

    @property
    def finished(self) -> bool:
        return self.steps >= self.total_steps

    @property
    def measuring(self) -> bool:
        return self.recovery_steps <= self.steps < self.total_steps

    def step(self, raw: np.ndarray) -> np.ndarray:
        """(n, 7) raw proximity → (n, 2) wheel targets; accumulates fitness outside recovery."""
        if self.finished:
            raise RuntimeError("step() after the evaluation finished; call begin() first")
        motors = self.controllers(raw)
        if self.steps >= self.recovery_steps:
            self.fitness += self.task.step_reward(motors, raw)
        self.steps += 1
        return motors
