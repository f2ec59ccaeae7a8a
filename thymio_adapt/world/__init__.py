"""Simulated worlds: the :class:`WorldBackend` interface and its pybullet implementation.

``make_world(config.world, n_robots, control_period, rng)`` is the one way the runner and the HAL
node should build a world.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .arena import Arena, Wall, make_arena, open_arena, seed000_arena
from .base import WorldBackend

if TYPE_CHECKING:
    from ..config import WorldConfig

__all__ = [
    "Arena",
    "BODY_OFFSET",
    "BODY_RADIUS",
    "PyBulletWorld",
    "SENSOR_POSES",
    "Wall",
    "WorldBackend",
    "ir_value",
    "make_arena",
    "make_world",
    "open_arena",
    "seed000_arena",
]


_LAZY = {"ir_value": "ir_model", "BODY_OFFSET": "pybullet_world", "BODY_RADIUS": "pybullet_world",
         "SENSOR_POSES": "pybullet_world", "PyBulletWorld": "pybullet_world"}


def __getattr__(name: str):
    """pybullet and numba load on first use, so ``world.ir_table`` stays cheap to import."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(name)


def make_world(world: WorldConfig, n_robots: int, control_period: float, rng: np.random.Generator) -> WorldBackend:
    """Build the backend ``world.backend`` (a :class:`~thymio_adapt.config.WorldConfig`) holding
    ``n_robots`` robots stepped every ``control_period`` seconds; ``rng`` draws the start poses
    and all sensor noise (same generator state ⇒ same world)."""
    if world.backend == "pybullet":
        from .pybullet_world import PyBulletWorld

        return PyBulletWorld.from_config(world, n_robots, control_period, rng)
    raise ValueError(f"unknown world backend {world.backend!r}")
