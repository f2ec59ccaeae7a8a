"""
Rest-pose geometry of organs.

Primitive parts in the body frame, their boxes, the leg cuboid's faces, the gripper proxy, the
body's bounding box.

Used by the decoder (manufacturability tests of step 4), the URDF export and the world, so all see
the same shapes.
May import numpy and this package only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thymio_adapt.robots.modular.body import Body, Organ
from thymio_adapt.robots.modular.constants import CASTER, JOINT, SENSOR, WHEEL, MorphologyParams


@dataclass(frozen=True)
class Part:
    """
    A primitive of an organ.

    ``moving`` parts ride on the organ's own joint (wheel disc, leg cuboid); ``fixed`` ones belong
    to the link the organ is mounted on; ``own`` is a separate fixed link (caster ball, so it can
    have its own friction; sensor, so it has a frame).
    """

    role: str  # "fixed" | "moving" | "own"
    shape: str  # "box" | "cylinder" | "sphere"
    centre: np.ndarray  # (3,) body frame
    size: (
        np.ndarray
    )  # box: full extents (3,); cylinder: (radius, length, 0); sphere: (radius, 0, 0)
    axis: np.ndarray  # cylinder axis (unit), else zeros
    mass: float

    def half_extents(self) -> np.ndarray:
        if self.shape == "box":
            return 0.5 * self.size
        if self.shape == "sphere":
            return np.full(3, self.size[0])
        r, length = self.size[0], self.size[1]
        a = np.abs(self.axis)
        return 0.5 * length * a + r * np.sqrt(np.clip(1.0 - a * a, 0.0, 1.0))


def _box(role, centre, size, mass):
    return Part(
        role, "box", np.asarray(centre, float), np.abs(np.asarray(size, float)), np.zeros(3), mass
    )


def _local(organ: Organ, dn: float, dt: float, dz: float) -> np.ndarray:
    n, t, up = organ.frame()
    return np.asarray(organ.mount) + dn * n + dt * t + dz * up


def _aligned_size(organ: Organ, sn: float, st: float, sz: float) -> np.ndarray:
    n, t, _ = organ.frame()
    return np.abs(n) * sn + np.abs(t) * st + np.array([0.0, 0.0, sz])


def organ_parts(organ: Organ, p: MorphologyParams) -> list[Part]:
    k = organ.kind
    if k == WHEEL:
        hub = 0.03  # motor housing cross-section [m] (OURS)
        return [
            _box(
                "fixed",
                _local(organ, p.wheel_offset / 2, 0, 0),
                _aligned_size(organ, p.wheel_offset, hub, hub),
                0.3 * p.wheel_mass,
            ),
            Part(
                "moving",
                "cylinder",
                _local(organ, p.wheel_offset + p.wheel_width / 2, 0, -p.wheel_drop),
                np.array([p.wheel_radius, p.wheel_width, 0.0]),
                np.asarray(organ.normal, float),
                0.7 * p.wheel_mass,
            ),
        ]
    if k == SENSOR:
        return [
            _box(
                "own",
                _local(organ, p.sensor_depth / 2, 0, 0),
                _aligned_size(organ, p.sensor_depth, p.sensor_size, p.sensor_size),
                p.sensor_mass,
            )
        ]
    if k == CASTER:
        hub = 0.03
        zc = (
            -(p.wheel_drop + p.wheel_radius) + p.caster_radius
        )  # ball bottom level with the wheel bottom
        return [
            _box(
                "fixed",
                _local(organ, p.caster_offset / 2, 0, 0),
                _aligned_size(organ, p.caster_offset, hub, hub),
                0.5 * p.caster_mass,
            ),
            Part(
                "own",
                "sphere",
                _local(organ, p.caster_offset, 0, zc),
                np.array([p.caster_radius, 0.0, 0.0]),
                np.zeros(3),
                0.5 * p.caster_mass,
            ),
        ]
    if k == JOINT:
        j, c = p.joint_size, p.cuboid_size
        return [
            _box("fixed", _local(organ, j / 2, 0, 0), _aligned_size(organ, j, j, j), p.joint_mass),
            _box(
                "moving",
                _local(organ, j + c / 2, 0, 0),
                _aligned_size(organ, c, c, c),
                p.cuboid_mass,
            ),
        ]
    raise ValueError(f"unknown organ kind {k}")


def hinge_point(organ: Organ, p: MorphologyParams) -> np.ndarray:
    """Where the organ's own joint sits: wheel disc centre, or the servo shaft (housing centre)."""
    if organ.kind == WHEEL:
        return _local(organ, p.wheel_offset + p.wheel_width / 2, 0, -p.wheel_drop)
    if organ.kind == JOINT:
        return _local(organ, p.joint_size / 2, 0, 0)
    raise ValueError("only wheels and joints have a hinge")


def cuboid_faces(organ: Organ, p: MorphologyParams) -> list[tuple[np.ndarray, np.ndarray]]:
    """
    (face centre, outward normal) of the leg cuboid's faces that may carry an organ.

    The end face and the two side faces; top and bottom are excluded as on the head's skeleton
    (RoboFab cannot place organs pointing up or down, GD exploreSkeleton).
    """
    n, t, _ = organ.frame()
    j, c = p.joint_size, p.cuboid_size
    centre = _local(organ, j + c / 2, 0, 0)
    return [(centre + n * c / 2, n), (centre + t * c / 2, t), (centre - t * c / 2, -t)]


def boxes_overlap(lo1, hi1, lo2, hi2, eps: float = 1e-4) -> bool:
    return bool(np.all(lo1 < hi2 - eps) and np.all(lo2 < hi1 - eps))


def gripper_envelope(
    organ: Organ, boxes: list[tuple[np.ndarray, np.ndarray]], p: MorphologyParams
) -> tuple[np.ndarray, np.ndarray]:
    """
    Box (lo, hi) the assembly gripper sweeps to press ``organ`` (part boxes ``boxes``) in place.

    From the mount face outward along the normal to ``gripper_reach`` (or the organ's far end if
    longer), across the organ's extent plus ``gripper_clearance`` on every side; proxy of the
    gripper models ORG isGripperCollision places on the organ's connector (see ``constants``).
    """
    lo = np.min([b[0] for b in boxes], axis=0) - p.gripper_clearance
    hi = np.max([b[1] for b in boxes], axis=0) + p.gripper_clearance
    n = np.asarray(organ.normal, float)
    a = int(np.argmax(np.abs(n)))
    face = float(organ.mount[a])
    if n[a] > 0:
        lo[a], hi[a] = face, max(hi[a] - p.gripper_clearance, face + p.gripper_reach)
    else:
        lo[a], hi[a] = min(lo[a] + p.gripper_clearance, face - p.gripper_reach), face
    return lo, hi


def skeleton_head_bounds(vox: np.ndarray, p: MorphologyParams) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo, hi) of the filled voxels and the head in the body frame."""
    s, h = p.voxel_size, p.half_extent
    hx, hy, hz = p.head_size
    lo, hi = np.array([-hx / 2, -hy / 2, 0.0]), np.array([hx / 2, hy / 2, hz])
    idx = np.argwhere(vox)
    if len(idx):
        c_lo = np.array([(idx[:, 0].min() - h - 0.5) * s, (idx[:, 1].min() - h - 0.5) * s,
                         idx[:, 2].min() * s])
        c_hi = np.array([(idx[:, 0].max() - h + 0.5) * s, (idx[:, 1].max() - h + 0.5) * s,
                         (idx[:, 2].max() + 1) * s])
        lo, hi = np.minimum(lo, c_lo), np.maximum(hi, c_hi)
    return lo, hi


def body_bounds(body: Body) -> tuple[np.ndarray, np.ndarray]:
    """
    Axis-aligned bounding box (lo, hi) of the body at rest pose, in the body frame.

    Skeleton, head and every organ part (wheels and casters reach below z = 0). The frame is the
    one a spawn position places (``world.modular.body_geometry.spawn_position``): add that
    position to get the box in the arena; ``lo[:2], hi[:2]`` is the footprint. The decoder keeps
    ``hi - lo`` within ``params.size_limit`` on every axis.
    """
    p = body.params
    lo, hi = skeleton_head_bounds(body.voxels, p)
    for organ in body.organs:
        for pt in organ_parts(organ, p):
            lo = np.minimum(lo, pt.centre - pt.half_extents())
            hi = np.maximum(hi, pt.centre + pt.half_extents())
    return lo, hi
