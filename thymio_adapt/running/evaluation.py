"""
One evaluation period for n robots in lock-step: recovery steps, then measured steps.

Shared by the batch runner (all robots of the arena at once) and the robot agent of the ROS
engine node (n = 1): feed it the sensor inputs of each control step (and the world view tasks
may read), send out the motor commands it returns, and read the fitness from :meth:`end` when
:attr:`finished`. The controller and the task come from their registries.

:meth:`EvaluationCycle.run` drives a whole evaluation on a world in-process: compiled in one go
when the world offers a compiled loop (:class:`~thymio_adapt.world.base.CompiledLoop`) and the
controller and the task supply compiled equivalents (``compiled()``), else step by step. Both
give the same bits; the task's ``begin`` / ``end`` hooks run in Python either way.

May import numpy, the config, :mod:`thymio_adapt.controllers` and :mod:`thymio_adapt.tasks`.
"""

from __future__ import annotations

import numpy as np

from thymio_adapt.config import ExperimentConfig
from thymio_adapt.controllers import make_controllers
from thymio_adapt.tasks import make_task


class EvaluationCycle:
    """The running evaluation of ``n`` robots; ``fast_path=False`` keeps :meth:`run` stepping."""

    def __init__(self, cfg: ExperimentConfig, n: int, fast_path: bool = True):
        self.n = n
        self.fast_path = fast_path
        self.recovery_steps = cfg.timing.recovery_steps
        self.total_steps = cfg.timing.recovery_steps + cfg.timing.evaluation_steps
        self.controllers = make_controllers(cfg, n)
        self.task = make_task(cfg, n)
        self.fitness = np.zeros(n)
        self.steps = self.total_steps  # nothing running until begin()

    def begin(self, candidates) -> None:
        """
        Start evaluating one candidate per robot.

        A candidate is an engine.Candidate or anything with ``weights`` and ``genome``.
        """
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
        """
        (n, n_sensors) raw inputs → (n, 2) wheel targets.

        Accumulates fitness outside recovery.
        """
        if self.finished:
            raise RuntimeError("step() after the evaluation finished; call begin() first")
        motors = self.controllers(raw)
        if self.steps >= self.recovery_steps:
            if self.steps == self.recovery_steps:
                self.task.begin(world)
            self.fitness += self.task.step_reward(motors, raw, world)
        self.steps += 1
        return motors

    def run(self, world) -> np.ndarray:
        """Run the begun evaluation on ``world`` to its end; returns :meth:`end`'s fitness."""
        loop = self.compiled_loop(world) if self.steps == 0 else None
        if loop is None:
            while not self.finished:
                world.set_wheel_speeds(self.step(world.read_proximity(), world))
                world.step()
        else:
            loop(self.recovery_steps, False)
            self.steps = self.recovery_steps
            if self.total_steps > self.recovery_steps:
                self.task.begin(world)
                self.fitness += loop(self.total_steps - self.recovery_steps, True)
            self.steps = self.total_steps
        return self.end(world)

    def compiled_loop(self, world):
        """Return the world's compiled loop for this controller and task, or None (then step)."""
        if not self.fast_path:
            return None
        offer = getattr(world, "compiled_loop", None)
        controller = getattr(self.controllers, "compiled", None)
        reward = getattr(self.task, "compiled", None)
        if offer is None or controller is None or reward is None:
            return None
        controller, reward = controller(), reward()
        if controller is None or reward is None:
            return None
        return offer(controller, reward)

    def end(self, world=None) -> np.ndarray:
        """
        Return the evaluation's (n,) fitness.

        The summed rewards plus the task's final reward.
        """
        self.fitness += self.task.end(world)
        return self.fitness
