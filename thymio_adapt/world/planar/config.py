"""
Configuration section of the planar world (``world.backend: planar``) and its factory.

Defaults reproduce seed 000's set-up on the Thymio (the pybullet world's numbers). A task that
needs a world of its own (seed 001's foraging: robot, arena, pucks, collisions, noise) says so
through its section's ``world_kwargs(backend, world_section)`` (the seam :func:`make_planar_world`
calls); the world never imports a task.

May import pydantic, numpy, :mod:`thymio_adapt.config`, :mod:`thymio_adapt.robots` and this
package.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from thymio_adapt.config.base import Section
from thymio_adapt.config.registry import register


class PlanarWorldConfig(Section):
    """Planar (2-D kinematic, numba) world."""

    backend: Literal["planar"] = "planar"
    arena: Literal["seed000", "open", "forage"] = Field(
        "seed000",
        description="arena layout: seed000 (world/arena.py, our design of seed 000's 2 x 2.5 m), "
        "open (empty box), forage (seed 001: 4 x 4 m, JBotEvolver Environment.java)",
    )
    robot: Literal["thymio", "epuck"] = Field(
        "thymio", description="robot model (thymio_adapt.robots); a task may override it"
    )
    separate_arenas: bool = Field(
        False,
        description="every robot in an arena of its own (seed 001 sec. 4: robots never meet)",
    )
    sensor_period: float = Field(
        0.1,
        gt=0.0,
        le=1.0,
        description="IR refresh [s] (Thymio prox.horizontal: 0.1, as the pybullet world)",
    )
    ir_noise_sd: float | None = Field(
        None,
        ge=0.0,
        le=1000.0,
        description="Gaussian IR noise [raw units]; None = the robot's own (Thymio 10, "
        "the pybullet world's default; e-puck 0, ConeTypeSensor.java)",
    )
    wheel_noise_sd: float | None = Field(
        None,
        ge=0.0,
        le=1.0,
        description="multiplicative wheel-speed noise SD; None = the robot's own "
        "(Thymio 0, e-puck 0.05 TwoWheelActuator.java)",
    )
    collision: Literal["slide", "revert"] = Field(
        "slide",
        description="slide: pushed out along the contact normal (like the pybullet contacts); "
        "revert: back to the previous position (JBotEvolver SimpleCollisionManager)",
    )
    start_clearance: float = Field(
        0.03,
        ge=0.0,
        le=1.0,
        description="gap to walls / robots of random start poses [m] (pybullet world's)",
    )


def make_planar_world(
    cfg_section: PlanarWorldConfig,
    n_robots: int,
    control_period: float,
    rng: np.random.Generator,
    robot=None,
    task=None,
    **overrides,
):
    """
    Build a :class:`~.world.PlanarWorld` from its config section.

    The world registry's factory signature. ``robot``: a
    :class:`~thymio_adapt.robots.model.RobotModel` (default: the section's ``robot``); ``task``: a
    task section; when it has ``world_kwargs`` and that returns keyword arguments for
    ``"planar"``, they set the world up (the task's own robot and mechanics; ``robot`` is then
    unused), else seed 000's set-up; ``overrides`` go to the world.
    """
    from thymio_adapt.world.planar.model import as_planar_robot
    from thymio_adapt.world.planar.world import PlanarWorld

    world_kwargs = getattr(task, "world_kwargs", None)
    kwargs = world_kwargs("planar", cfg_section) if world_kwargs is not None else None
    if kwargs is not None:
        kwargs.update(overrides)
        return PlanarWorld.from_config(cfg_section, n_robots, control_period, rng, **kwargs)
    if robot is not None and "robot" not in overrides:
        overrides["robot"] = as_planar_robot(robot)
    return PlanarWorld.from_config(cfg_section, n_robots, control_period, rng, **overrides)


register("world", PlanarWorldConfig, make_planar_world)
