"""
The world backend interface: what the runner and the HAL node need from a (simulated) arena.

A backend holds ``n_robots`` robots of one :class:`~thymio_adapt.robots.RobotModel`. All arrays
are indexed by robot. Wheel speeds are in the model's speed units (Thymio: ±500 max; 1 mm/s ≈
2.93 units), proximity readings are raw values (Thymio ``prox.horizontal``: 0 … ~4500, higher =
nearer) in the model's ``sensor_names`` order. Tasks see the world through ``poses()`` and
``events()``.

Optional fast path (:class:`CompiledLoop`): a backend that can run many closed-loop control steps
in compiled code offers ``compiled_loop(controller, reward)``; the evaluation cycle uses it when
the controller and the task supply compiled equivalents (``compiled()``), else it steps the
world one control period at a time. The loop must give the same bits as the step loop.

May import numpy only.
"""

from __future__ import annotations

from typing import Callable, Mapping, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class WorldBackend(Protocol):
    n_robots: int
    control_period: float  # seconds advanced by one step()

    @property
    def time(self) -> float:
        """Return the simulated seconds since reset."""

    def set_wheel_speeds(self, speeds: np.ndarray) -> None:
        """Set (n_robots, 2) left/right targets in Thymio units, held until the next call."""

    def step(self) -> None:
        """Advance the world by one control period."""

    def read_proximity(self) -> np.ndarray:
        """
        Return the raw proximity values as the robots' sensors last refreshed them.

        (n_robots, n_sensors).
        """

    def poses(self) -> np.ndarray:
        """(n_robots, 3) x [m], y [m], heading [rad] in the arena frame."""

    def events(self) -> Mapping[str, np.ndarray]:
        """
        Events of the last step, each an (n_robots,) array (e.g. ``pucks_delivered``).

        {} if none.
        """

    def close(self) -> None:
        """Release the physics client."""


@runtime_checkable
class CompiledLoop(Protocol):
    """What a backend offers to run an evaluation's steps compiled (optional)."""

    def compiled_loop(self, controller, reward) -> "Callable[[int, bool], np.ndarray] | None":
        """
        Return a function running ``n_steps`` control steps in a compiled loop, or None.

        A function ``run(n_steps, measure) -> (n_robots,) summed rewards`` that runs ``n_steps``
        control steps, each one: ``controller.step`` on the sensor readings, the commands held, the
        world stepped, and (when ``measure``) ``reward.step`` summed -- exactly what the step loop
        does; None when this world cannot run the pair (then nothing changed).

        ``controller``: ``step``, ``params``, ``state``, ``max_output``, ``n_sensors`` (see
        :class:`thymio_adapt.controllers.perceptron.CompiledController`); ``reward``: ``step``,
        ``params`` (:class:`thymio_adapt.tasks.obstacle_avoidance.CompiledReward`).
        """
