"""
Geometry every physics backend of seed 002 needs from a body and an arena, in one place.

Spawn height, the point whose position is the robot's position (fitness, target reached), the
beacon point, where a sensor's rays start and the field-of-view test. Plain numpy: the pybullet
world (``sim``) and the MuJoCo world (``mujoco_sim``) both place and sense with these.
May import numpy, ``robots`` and this package.
"""

from __future__ import annotations

import numpy as np

from thymio_adapt.robots.modular import Body
from thymio_adapt.robots.modular.urdf import build_model, link_inertial
from thymio_adapt.world.modular.arena import ArenaLayout

SPAWN_CLEARANCE = 0.002  # OURS: gap between the lowest part and the floor at spawn [m]
SENSOR_RAY_MARGIN = 0.005  # OURS: rays start this far beyond the sensor's face [m]


def lowest_point(body: Body) -> float:
    """Lowest z of any part at rest in the body frame (<= 0: wheels and casters hang below)."""
    links, _ = build_model(body)
    low = 0.0
    for ln in links:
        for pt in ln.parts:
            low = min(low, float(pt.centre[2] - pt.half_extents()[2]))
    return low


def spawn_position(body: Body, layout: ArenaLayout, start_xy=(0.0, 0.0)) -> np.ndarray:
    """World position of the body frame at spawn: lowest part ``SPAWN_CLEARANCE`` above floor."""
    floor = layout.floor_height(*start_xy)
    return np.array(
        [start_xy[0], start_xy[1], floor - lowest_point(body) + SPAWN_CLEARANCE], float
    )


def base_com(body: Body) -> np.ndarray:
    """
    Centre of mass of the base link in the body frame.

    pybullet reports a multibody's base position at its base link's inertial frame
    (getBasePositionAndOrientation), so this point is "the robot's position" for the fitness.
    """
    links, _ = build_model(body)
    return link_inertial(links[0])[1] + links[0].origin


def beacon_point(layout: ArenaLayout, sensors_cfg) -> np.ndarray:
    """Return the beacon: ``beacon_height`` above the floor at the target."""
    tx, ty = layout.target
    return np.array([tx, ty, layout.floor_height(tx, ty) + sensors_cfg.beacon_height], float)


def sensor_ray_offset(body: Body) -> float:
    """Distance from a sensor link's frame (box centre) along its normal to where rays start."""
    return body.params.sensor_depth / 2 + SENSOR_RAY_MARGIN


def in_field_of_view(origins, directions, target, half_fov: float) -> np.ndarray:
    """
    Whether ``target`` lies within ``half_fov`` [rad] of each ray.

    ``origins`` and unit ``directions`` are (n, 3); returns (n,) bools (False at the target).
    """
    v = np.asarray(target, float) - np.atleast_2d(origins)
    dist = np.sqrt(np.einsum("ij,ij->i", v, v))
    cos = np.einsum("ij,ij->i", v, np.atleast_2d(directions)) / np.maximum(dist, 1e-12)
    return (dist > 1e-6) & (np.arccos(np.clip(cos, -1.0, 1.0)) <= half_fov)
