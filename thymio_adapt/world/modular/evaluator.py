"""
Evaluate controllers of one body: genome dicts in, fitness out (the unit a DLES worker runs).

``BodyEvaluator(cfg, body_cppn)`` decodes the body once, builds the world of
``cfg.physics.backend`` once (``mujoco_sim.make_sim``: MuJoCo, seed 002's default, or pybullet),
and scores any number of controller CPPNs on it (HyperNEAT network on the body's substrate, 30 s
or until the target is reached). Each evaluation builds its controller anew, so a recurrent
network's node state never carries over from one evaluation to the next. A body with no actuator
cannot move: it scores the fitness of its start position (0 for the seed's geometry) without
simulation, with reason ``no_actuators``.
May import numpy, pybullet, mujoco, ``robots``, ``controllers`` and this package.
"""

from __future__ import annotations

import math
import time


from thymio_adapt.controllers.hyperneat import HyperNeatController, make_substrate
from thymio_adapt.robots.modular import Body, CompiledCppn, MorphologyParams, decode_body

BODY_IO = (4, 6)
BRAIN_IO = (4, 1)


def morphology_params(body_cfg) -> MorphologyParams:
    """Return the MorphologyParams of a ``DlesBodyConfig`` (every field both have)."""
    return MorphologyParams.from_config(body_cfg)


def decode_genome_body(cfg, body_cppn: dict) -> Body:
    return decode_body(CompiledCppn.from_dict(body_cppn, *BODY_IO), morphology_params(cfg.body))


def bearings(body: Body, indices) -> list[float]:
    return [math.atan2(body.organs[i].mount[1], body.organs[i].mount[0]) for i in indices]


def make_controller(cfg, body: Body, brain_cppn: dict) -> HyperNeatController:
    """Build a fresh controller (a ``recurrent`` one starts at rest) for one evaluation."""
    sub = make_substrate(
        bearings(body, body.sensors), bearings(body, body.actuators), cfg.controller.hidden_layers
    )
    return HyperNeatController(
        sub,
        CompiledCppn.from_dict(brain_cppn, *BRAIN_IO),
        cfg.controller.link_threshold,
        cfg.controller.max_weight,
        cfg.controller.network,
    )


def timed_evaluation(
    cfg, body: Body, brain_cppn: dict, start_yaw: float = 0.0, start_xy=(0.0, 0.0)
):
    """
    Evaluate ``body`` with ``brain_cppn`` once, in a world of its own; return (result, wall s).

    The wall seconds are the evaluation's alone, without building the world or the controller:
    what the seed-002 bench, its cost projection and its convergence tool time.
    """
    from thymio_adapt.world.modular.mujoco_sim import make_sim

    with make_sim(cfg) as world:
        world.load_body(body, start_yaw=start_yaw, start_xy=start_xy)
        controller = make_controller(cfg, body, brain_cppn)
        t0 = time.perf_counter()
        result = world.evaluate(controller)
        return result, time.perf_counter() - t0


class BodyEvaluator:

    def __init__(self, cfg, body_cppn: dict):
        self.cfg = cfg
        self.body = decode_genome_body(cfg, body_cppn)
        self.descriptor = self.body.descriptor()
        self.reason = "ok" if self.body.actuators else "no_actuators"
        self._world = None
        if self.body.actuators:
            # built now so ``reason`` already says whether the world rejects the body
            # (``overlaps_arena``) when a caller reads it before the first evaluation
            self._ensure_world()

    def _ensure_world(self):
        if self._world is None:
            from thymio_adapt.world.modular.mujoco_sim import make_sim

            self._world = make_sim(self.cfg)
            self._world.load_body(self.body)
            self.reason = self._world.reason  # e.g. overlaps_arena: scores 0, counted
        return self._world

    def evaluate(self, brain_cppn: dict) -> float:
        if not self.body.actuators:
            from thymio_adapt.world.modular.target import target_fitness

            g = self.cfg.arenas
            return target_fitness((0.0, 0.0), (g.target_x, g.target_y), self.cfg.d_max)
        world = self._ensure_world()
        controller = make_controller(self.cfg, self.body, brain_cppn)  # new state every evaluation
        return world.evaluate(controller).fitness

    def close(self):
        if self._world is not None:
            self._world.close()
            self._world = None
