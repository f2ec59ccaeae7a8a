"""
Simulated worlds: the :class:`WorldBackend` interface, its registry and the pybullet backend.

``make_world(cfg.world, n_robots, control_period, rng, robot)`` is the one way the runner and the
arena node build a world: a registry look-up by ``world.backend``. A new backend is one module
with a config section (a :class:`~thymio_adapt.config.Section` with a Literal ``backend``) and a
factory ``(section, n_robots, control_period, rng, robot, **kw) -> WorldBackend``, registered
with ``thymio_adapt.config.register("world", Section, factory)`` (see :mod:`.sections`).

May import numpy, numba, pybullet, :mod:`thymio_adapt.robots` and the config; never ``adapt``,
``running`` or ``ros``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from thymio_adapt.world.arena import Arena, Wall, make_arena, open_arena, seed000_arena
from thymio_adapt.world.base import WorldBackend

if TYPE_CHECKING:
    from thymio_adapt.robots import RobotModel

__all__ = [
    "Arena",
    "PyBulletWorld",
    "Wall",
    "WorldBackend",
    "ir_value",
    "make_arena",
    "make_world",
    "open_arena",
    "seed000_arena",
]


_LAZY = {"ir_value": "ir_model", "PyBulletWorld": "pybullet_world"}


def __getattr__(name: str):
    """Load pybullet and numba on first use, so the world sections stay cheap to import."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(name)


def make_world(world, n_robots: int, control_period: float, rng: np.random.Generator,
               robot: "RobotModel | None" = None, **kwargs) -> WorldBackend:
    """
    Build the world backend ``world.backend`` names.

    Build the backend ``world.backend`` names (``world`` is its validated section) holding
    ``n_robots`` robots of model ``robot`` (default the Thymio II) stepped every ``control_period``
    seconds; ``rng`` draws the start poses and all sensor noise (same generator state ⇒ same
    world). ``kwargs`` go to the backend (e.g. ``start_poses``).
    """
    from thymio_adapt.config import entry
    from thymio_adapt.robots import robot_model

    factory, _ = entry("world", world)
    return factory(world, n_robots, control_period, rng, robot or robot_model("thymio"), **kwargs)
