"""
Plug-in points of the configuration: one registry per kind of part, keyed by a discriminator.

- ``world``: section field ``world``, discriminator ``backend``, factory
  ``(section, n_robots, control_period, rng, robot, **kw) -> WorldBackend``;
- ``task``: field ``task``, discriminator ``name``, factory ``(cfg, n_robots, robot) -> Task``;
- ``learner``: field ``learning``, discriminator ``type``, factory
  ``(section, memome_space) -> Learner``;
- ``controller``: field ``controller``, discriminator ``type``, factory
  ``(cfg, n_robots, robot) -> Controllers``.

How a new plug-in registers (one module, one config choice)::

    from typing import Literal
    from pydantic import Field
    from thymio_adapt.config import Section, register

    class ForagingTask(Section):
        name: Literal["foraging"] = "foraging"
        max_fitness: float = Field(10.0, gt=0, description="...")

    def make(cfg, robot):
        return Foraging(cfg.task, robot)

    register("task", ForagingTask, make)

and the module is imported before configurations are validated: shipped plug-ins are listed in
:data:`BUILTIN_PLUGINS`; others are named in the environment variable ``THYMIO_ADAPT_PLUGINS``
(comma-separated module names; inherited by the ROS graph's processes) or imported by the caller.
Registering rebuilds :class:`~thymio_adapt.config.ExperimentConfig` in place, so the new choice
validates at once (``task: {name: foraging}``). A section lacking its discriminator gets the
kind's default (so seed-000 YAML files need none).

May import pydantic and :mod:`.base` only; plug-in modules are imported by name:
:data:`BUILTIN_PLUGINS` is the one place the configuration names higher rooms' modules (the
layout test allows only modules of ``world``, ``tasks``, ``controllers`` and ``adapt`` that call
:func:`register` there).
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field
from typing import Any, Callable

from thymio_adapt.config.base import Section


@dataclass
class PluginKind:
    """One plug-in point: the ExperimentConfig field it fills and how variants are told apart."""

    kind: str
    field: str
    discriminator: str
    default: str
    sections: dict[str, type[Section]] = field(default_factory=dict)
    factories: dict[str, Callable] = field(default_factory=dict)
    extras: dict[str, dict[str, Any]] = field(default_factory=dict)

    def key_of(self, section: type[Section] | Section) -> str:
        cls = section if isinstance(section, type) else type(section)
        return cls.model_fields[self.discriminator].default


KINDS: dict[str, PluginKind] = {
    "world": PluginKind("world", "world", "backend", "pybullet"),
    "task": PluginKind("task", "task", "name", "obstacle_avoidance"),
    "learner": PluginKind("learner", "learning", "type", "es"),
    "controller": PluginKind("controller", "controller", "type", "perceptron"),
}

#: modules holding the shipped plug-ins (each registers its sections on import)
BUILTIN_PLUGINS = (
    "thymio_adapt.world.sections",
    "thymio_adapt.tasks.obstacle_avoidance",
    "thymio_adapt.tasks.forward_speed",
    "thymio_adapt.controllers.perceptron",
    "thymio_adapt.adapt.learners.es",
    "thymio_adapt.adapt.learners.random_search",
    "thymio_adapt.world.planar.config",
    "thymio_adapt.tasks.foraging",
    "thymio_adapt.adapt.neat.params",
)
PLUGINS_ENV = "THYMIO_ADAPT_PLUGINS"

_on_change: list[Callable[[PluginKind], None]] = []


def register(kind: str, section: type[Section], factory: Callable, **extras: Any) -> type[Section]:
    """
    Register ``section`` and its ``factory`` under plug-in point ``kind``.

    Register ``section`` (a Section with a Literal discriminator field) and its ``factory`` under
    plug-in point ``kind``; ``extras`` are further per-variant callables (e.g. a controller's
    ``memome_space``). Re-registering a key replaces it. Returns ``section``.
    """
    pk = KINDS[kind]
    info = section.model_fields.get(pk.discriminator)
    if info is None or not isinstance(info.default, str):
        raise TypeError(
            f"{section.__name__}: a {kind} section needs a Literal field "
            f"{pk.discriminator!r} with a default"
        )
    key = info.default
    pk.sections[key] = section
    pk.factories[key] = factory
    pk.extras[key] = extras
    for cb in _on_change:
        cb(pk)
    return section


def unregister(kind: str, key: str) -> None:
    """Withdraw variant ``key`` of ``kind`` (not the default one)."""
    pk = KINDS[kind]
    if key == pk.default:
        raise ValueError(f"the default {kind} {key!r} cannot be withdrawn")
    for d in (pk.sections, pk.factories, pk.extras):
        d.pop(key, None)
    for cb in _on_change:
        cb(pk)


def entry(kind: str, section: Section) -> tuple[Callable, dict[str, Any]]:
    """Return (factory, extras) registered for the variant ``section`` is an instance of."""
    pk = KINDS[kind]
    key = pk.key_of(section)
    return pk.factories[key], pk.extras[key]


def choices(kind: str) -> list[str]:
    return list(KINDS[kind].sections)


_loaded: set[str] = set()


def load_plugins(modules=None) -> None:
    """
    Import the built-in plug-ins and the named ones.

    Those named in ``$THYMIO_ADAPT_PLUGINS`` (or ``modules``).
    """
    names = list(BUILTIN_PLUGINS) if modules is None else list(modules)
    if modules is None:
        names += [m.strip() for m in os.environ.get(PLUGINS_ENV, "").split(",") if m.strip()]
    for name in names:
        if name not in _loaded:
            _loaded.add(name)
            importlib.import_module(name)
