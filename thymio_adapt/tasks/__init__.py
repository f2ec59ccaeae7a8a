"""
Tasks: what a robot's behaviour is rewarded for, summed over an evaluation.

The Task contract (a task plug-in implements it; :class:`TaskBase` gives the defaults):

- ``max_fitness``: the theoretical maximum of an evaluation's fitness (for normalising);
- ``begin(world)``: called at the start of the measured part of an evaluation;
- ``step_reward(motors, inputs, world) -> (n,)``: reward of one control step, from the
  ``(n, 2)`` motor commands, the ``(n, n_sensors)`` raw sensor inputs and the world view;
- ``end(world) -> (n,)``: a final reward added when the evaluation ends (default zeros).

``world`` is what the driver can show of the world (:class:`WorldView`): ``poses()`` and
``events()`` (a mapping of event name to an ``(n,)`` array for the last step, e.g.
``"pucks_delivered"``; ``{}`` for the pybullet seed-000 world). A robot driven through ROS shows
no world (``world`` is None), so tasks that need one run in the batch runner only.

A task plug-in is one module with a config section (``task: {name: <key>}``, a
:class:`~thymio_adapt.config.Section` with a Literal ``name`` and ``max_fitness``) and a factory
``(cfg, n_robots, robot) -> Task``, registered with ``thymio_adapt.config.register("task", ...)``.
:func:`make_task` builds the one a configuration names. A task that needs a world set up for it
gives its section a method ``world_kwargs(backend, world_section) -> dict | None``: the world's
factory calls it when present and builds the world with those keyword arguments (None: the
world's own set-up), so the world never imports a task.

ROS-free; may import numpy, :mod:`thymio_adapt.config`, :mod:`thymio_adapt.robots`,
:mod:`thymio_adapt.controllers` and :mod:`thymio_adapt.world` (tasks sit above worlds).
"""

from __future__ import annotations

from typing import Mapping, Protocol

import numpy as np


class WorldView(Protocol):

    def poses(self) -> np.ndarray:
        """(n, 3) x [m], y [m], heading [rad]."""

    def events(self) -> Mapping[str, np.ndarray]:
        """Events of the last step, each an (n,) array."""


class Task(Protocol):
    max_fitness: float

    def begin(self, world: WorldView | None) -> None: ...

    def step_reward(
        self, motors: np.ndarray, inputs: np.ndarray, world: WorldView | None = None
    ) -> np.ndarray: ...

    def end(self, world: WorldView | None) -> np.ndarray: ...


class TaskBase:
    """Defaults of the Task contract for ``n_robots`` robots: nothing at begin, zeros at end."""

    max_fitness: float = 1.0

    def __init__(self, n_robots: int = 1):
        self.n_robots = n_robots

    def begin(self, world: WorldView | None) -> None:
        pass

    def end(self, world: WorldView | None) -> np.ndarray:
        return np.zeros(self.n_robots)


def make_task(cfg, n_robots: int = 1) -> Task:
    """Return the task ``cfg.task`` names, for ``n_robots`` robots (a registry look-up)."""
    from thymio_adapt.config import entry

    factory, _ = entry("task", cfg.task)
    return factory(cfg, n_robots, cfg.robot_model())


__all__ = ["Task", "TaskBase", "WorldView", "make_task"]
