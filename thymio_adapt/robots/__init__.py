"""
Robot models as data.

Geometry, sensor poses, speed units, IR curves (Thymio II, e-puck, modular bodies).

:class:`~.model.RobotModel` is what worlds, controllers, the social filter and the HAL take;
:func:`robot_model` looks a registered model up by the name the configuration's ``robot`` field
holds. A new robot is one module that builds a RobotModel and calls :func:`register_robot`, plus
its import in :data:`BUILTIN` below.

ROS-free and physics-free: may import numpy only (and each other).
"""

from __future__ import annotations

import importlib

from thymio_adapt.robots.model import RobotModel

_MODELS: dict[str, RobotModel] = {}
#: modules that register the shipped robot models (imported on first look-up)
BUILTIN = ("thymio_adapt.robots.thymio", "thymio_adapt.robots.epuck")


def register_robot(model: RobotModel) -> RobotModel:
    """Make ``model`` available as ``robot: <model.name>`` in configurations."""
    _MODELS[model.name] = model
    return model


def _load() -> None:
    for mod in BUILTIN:
        importlib.import_module(mod)


def robot_model(name: str = "thymio") -> RobotModel:
    """Return the registered model called ``name`` (KeyError naming the known ones)."""
    if name not in _MODELS:
        _load()
    try:
        return _MODELS[name]
    except KeyError:
        raise KeyError(f"unknown robot {name!r}; known: {', '.join(sorted(_MODELS))}") from None


def robot_names() -> list[str]:
    _load()
    return sorted(_MODELS)


__all__ = ["RobotModel", "register_robot", "robot_model", "robot_names"]
