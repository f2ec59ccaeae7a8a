"""
Evaluate controllers of one body: genome dicts in, fitness out (the unit a DLES worker runs).

``BodyEvaluator(cfg, body_cppn)`` decodes the body once, builds the pybullet world once, and scores
any number of controller CPPNs on it (HyperNEAT network on the body's substrate, 30 s or until
the target is reached). A body with no actuator cannot move: it scores the fitness of its start
position (0 for the seed's geometry) without simulation, with reason ``no_actuators``.
May import numpy, pybullet, ``robots``, ``controllers``, ``tasks`` and this package.
"""

from __future__ import annotations

import math


from thymio_adapt.controllers.hyperneat import HyperNeatController, make_substrate
from thymio_adapt.robots.modular import Body, CompiledCppn, MorphologyParams, decode_body

BODY_IO = (4, 6)
BRAIN_IO = (4, 1)


def morphology_params(body_cfg) -> MorphologyParams:
    """Return the MorphologyParams of a ``DlesBodyConfig``."""
    return MorphologyParams(
        head_slots=body_cfg.head_slots,
        max_organs=body_cfg.max_organs,
        max_head_joints=body_cfg.max_head_joints,
        max_chain_depth=body_cfg.max_chain_depth,
        organ_threshold=body_cfg.organ_threshold,
        head_mass=body_cfg.head_mass,
        voxel_mass=body_cfg.voxel_mass,
        wheel_mass=body_cfg.wheel_mass,
        sensor_mass=body_cfg.sensor_mass,
        joint_mass=body_cfg.joint_mass,
        caster_mass=body_cfg.caster_mass,
        wheel_radius=body_cfg.wheel_radius,
        caster_radius=body_cfg.caster_radius,
    )


def decode_genome_body(cfg, body_cppn: dict) -> Body:
    return decode_body(CompiledCppn.from_dict(body_cppn, *BODY_IO), morphology_params(cfg.body))


def bearings(body: Body, indices) -> list[float]:
    return [math.atan2(body.organs[i].mount[1], body.organs[i].mount[0]) for i in indices]


def make_controller(cfg, body: Body, brain_cppn: dict) -> HyperNeatController:
    sub = make_substrate(
        bearings(body, body.sensors), bearings(body, body.actuators), cfg.controller.hidden_layers
    )
    return HyperNeatController(
        sub,
        CompiledCppn.from_dict(brain_cppn, *BRAIN_IO),
        cfg.controller.link_threshold,
        cfg.controller.max_weight,
    )


class BodyEvaluator:

    def __init__(self, cfg, body_cppn: dict):
        self.cfg = cfg
        self.body = decode_genome_body(cfg, body_cppn)
        self.descriptor = self.body.descriptor()
        self.reason = "ok" if self.body.actuators else "no_actuators"
        self._world = None

    def _ensure_world(self):
        if self._world is None:
            from thymio_adapt.world.modular.sim import DlesWorld

            self._world = DlesWorld(self.cfg.arena, self.cfg)
            self._world.load_body(self.body)
        return self._world

    def evaluate(self, brain_cppn: dict) -> float:
        if not self.body.actuators:
            from thymio_adapt.tasks.target_reaching import target_fitness

            g = self.cfg.arenas
            return target_fitness((0.0, 0.0), (g.target_x, g.target_y), self.cfg.d_max)
        world = self._ensure_world()
        return world.evaluate(make_controller(self.cfg, self.body, brain_cppn)).fitness

    def close(self):
        if self._world is not None:
            self._world.close()
            self._world = None
