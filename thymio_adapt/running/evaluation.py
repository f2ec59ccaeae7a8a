"""One evaluation period for n robots in lock-step: recovery steps, then measured steps.

Shared by the batch runner (all robots of the arena at once) and the robot agent of the ROS
engine node (n = 1): feed it the sensor inputs of each control step (and the world view tasks
may read), send out the motor commands it returns, and read the fitness from :meth:`end` when
:attr:`finished`. The controller and the task come from their registries.

May import numpy, the config, :mod:`thymio_adapt.controllers` and :mod:`thymio_adapt.tasks`.
"""

from __future__ import annotations

import numpy as np

from ..config import ExperimentConfig
from ..controllers import make_controllers
from ..tasks import make_task


class EvaluationCycle:
    def __init__(self, cfg: ExperimentConfig, n: int):
        self.n = n
        self.recovery_steps = cfg.timing.recovery_steps
        self.total_steps = cfg.timing.recovery_steps + cfg.timing.evaluation_steps
        self.controllers = make_controllers(cfg, n)
        self.task = make_task(cfg, n)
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

    def step(self, raw: np.ndarray, world=None) -> np.ndarray:
        """(n, n_sensors) raw inputs → (n, 2) wheel targets; accumulates fitness outside recovery."""
        if self.finished:
            raise RuntimeError("step() after the evaluation finished; call begin() first")
        motors = self.controllers(raw)
        if self.steps >= self.recovery_steps:
            if self.steps == self.recovery_steps:
                self.task.begin(world)
            self.fitness += self.task.step_reward(motors, raw, world)
        self.steps += 1
        return motors

    def end(self, world=None) -> np.ndarray:
        """The evaluation's (n,) fitness: the summed rewards plus the task's final reward."""
        self.fitness += self.task.end(world)
        return self.fitness
