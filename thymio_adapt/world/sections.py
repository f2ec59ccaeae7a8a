"""
Config sections of the shipped world backends.

Registered by ``backend`` (cheap to import: the physics loads only when a world is built).

Each section holds only what its world uses; the world takes it already validated.
May import pydantic and the config; the backend module is imported by its factory.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from thymio_adapt.config.base import Section
from thymio_adapt.config.registry import register


class PyBulletWorldConfig(Section):
    """The seed-000 arena in pybullet (kinematic drive, contact solver, analytic IR rays)."""

    backend: Literal["pybullet"] = Field("pybullet", description="world plug-in")
    arena: Literal["seed000", "open"] = Field(
        "seed000",
        description="arena layout (world.arena; "
        "seed000 is our design after the paper's 2 m x 2.5 m)",
    )
    physics_substeps: int = Field(
        2, ge=1, le=50, description="physics steps per control period (our choice)"
    )
    sensor_period: float = Field(
        0.1, gt=0.0, le=1.0, description="prox.horizontal refresh [s] (Thymio firmware: 0.1)"
    )
    sensing: Literal["analytic", "raytest"] = Field(
        "analytic",
        description="IR distance measurement: " "analytic ray caster or pybullet rayTestBatch",
    )
    ir_noise_sd: float = Field(
        10.0,
        ge=0.0,
        le=1000.0,
        description="Gaussian noise on IR readings [units] " "(our choice)",
    )
    wheel_gain_sd: float = Field(
        0.0,
        ge=0.0,
        le=0.3,
        description="robots differ: each wheel of each robot turns at its command times "
        "1 + N(0, sd), drawn once per run (our choice; 0 = identical robots)",
    )
    ir_gain_sd: float = Field(
        0.0,
        ge=0.0,
        le=0.5,
        description="robots differ: each IR sensor of each robot reads its value times "
        "1 + N(0, sd), drawn once per run (our choice; 0 = identical sensors)",
    )
    body_shape: Literal["sphere", "cylinder"] = Field(
        "sphere",
        description="robot collision shape; same disc in plan view, sphere contacts are cheaper",
    )


def _make_pybullet(section, n_robots, control_period, rng, robot, **kw):
    from thymio_adapt.world.pybullet_world import PyBulletWorld

    return PyBulletWorld.from_config(section, n_robots, control_period, rng, robot=robot, **kw)


register("world", PyBulletWorldConfig, _make_pybullet)
