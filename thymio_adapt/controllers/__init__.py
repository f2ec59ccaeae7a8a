"""
Controllers built from a factory.

The seed-000 perceptron, compiled NEAT networks, HyperNEAT substrates.

A controller plug-in is one module with its config section (``controller: {type: <key>}``), a
factory ``(cfg, n_robots, robot) -> Controllers`` -- an object with ``load(index, weights,
genome)`` and ``__call__(inputs (n, n_sensors)) -> (n, 2) motor targets`` -- and a
``memome_space(cfg, robot)`` extra (what learners and social learning work on), registered with
``thymio_adapt.config.register("controller", Section, factory, memome_space=...)``.
:func:`make_controllers` builds the one a configuration names.

ROS-free: may import numpy, numba, ``robots`` and ``config``.
"""

from __future__ import annotations


def make_controllers(cfg, n_robots: int):
    """
    Return the controllers ``cfg.controller`` names for ``n_robots`` robots.

    A registry look-up.
    """
    from thymio_adapt.config import entry

    factory, _ = entry("controller", cfg.controller)
    return factory(cfg, n_robots, cfg.robot_model())


__all__ = ["make_controllers"]
