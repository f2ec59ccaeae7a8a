"""
The planar (2-D kinematic) world compiled with numba: ``world.backend: planar``.

:class:`PlanarWorld` implements :class:`thymio_adapt.world.base.WorldBackend` (plus ``events()``,
``read_sensors()`` and a compiled closed loop ``run_steps``); :func:`make_planar_world` builds it
from a :class:`PlanarWorldConfig`. Modules: ``kernel`` (numba steps and loop runners, with
``kernel_layout``, ``kernel_physics``, ``kernel_sensing``, ``kernel_foraging``), ``jit_cache``
(cached closed loops), ``world`` (the class), ``foraging_setup``, ``model`` (robot data),
``arenas``, ``controllers`` (compiled controllers), ``neat_controller``, ``config``. Its bench and
the cross-check against pybullet are tools of the running room (``running.planar_bench``,
``running.planar_crossval``). Only ``config`` loads eagerly (numba loads on first use).

May import numpy, numba, pydantic and thymio_adapt's robots, world.arena and config.
"""

from thymio_adapt.world.planar.config import PlanarWorldConfig, make_planar_world

_LAZY = {"PlanarWorld": "world", "ForagingSetup": "foraging_setup", "PlanarRobot": "model",
         "planar_robot": "model", "PLANAR_ROBOTS": "model"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(name)


__all__ = ["ForagingSetup", "PLANAR_ROBOTS", "PlanarRobot", "PlanarWorld", "PlanarWorldConfig",
           "make_planar_world", "planar_robot"]
