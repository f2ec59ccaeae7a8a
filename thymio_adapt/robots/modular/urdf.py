"""
Body -> kinematic model (links, joints, inertials) -> URDF text that pybullet and RViz load.

All link frames keep the body frame's orientation at rest, so a joint's origin is a translation
and its axis is written in body coordinates. Skeleton voxels are merged into few boxes (greedy
meshing): the collision shape is exactly the voxel set with far fewer primitives.
May import numpy and this package only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from thymio_adapt.robots.modular.body import Body
from thymio_adapt.robots.modular.constants import JOINT, SENSOR, WHEEL
from thymio_adapt.robots.modular.geometry import Part, hinge_point, organ_parts


class MotorLimits(Protocol):
    """What the URDF's joint limits are read from (a ``DlesMotorConfig`` in seed 002)."""

    wheel_torque: float
    wheel_max_speed: float
    joint_torque: float
    joint_max_speed: float


@dataclass(frozen=True)
class DefaultMotorLimits:
    """Motor limits when none are given: DlesMotorConfig's defaults (AREF organs README)."""

    wheel_torque: float = 0.183
    wheel_max_speed: float = 10.0
    joint_torque: float = 0.287
    joint_max_speed: float = 6.0


@dataclass
class LinkSpec:
    name: str
    origin: np.ndarray  # body frame position of the link frame at rest
    parts: list[Part] = field(default_factory=list)
    organ: int = -1  # index into Body.organs (-1: the base)


@dataclass(frozen=True)
class JointSpec:
    name: str
    kind: str  # "continuous" | "revolute" | "fixed"
    parent: str
    child: str
    axis: tuple[float, float, float]
    organ: int


def merge_voxels(vox: np.ndarray) -> list[tuple[tuple[int, int, int], tuple[int, int, int]]]:
    """
    Greedy box cover of a boolean 3D array.

    [(lo index, hi index exclusive)], disjoint, exact.
    """
    todo = vox.copy()
    boxes = []
    nx, ny, nz = vox.shape
    for c in range(nz):
        for b in range(ny):
            for a in range(nx):
                if not todo[a, b, c]:
                    continue
                a1 = a + 1
                while a1 < nx and todo[a1, b, c]:
                    a1 += 1
                b1 = b + 1
                while b1 < ny and todo[a:a1, b1, c].all():
                    b1 += 1
                c1 = c + 1
                while c1 < nz and todo[a:a1, b:b1, c1].all():
                    c1 += 1
                todo[a:a1, b:b1, c:c1] = False
                boxes.append(((a, b, c), (a1, b1, c1)))
    return boxes


def skeleton_parts(body: Body) -> list[Part]:
    p = body.params
    s, h = p.voxel_size, p.half_extent
    boxes = merge_voxels(body.voxels)
    n_vox = body.n_voxels
    mass = p.skeleton_mass(n_vox)
    parts = []
    for lo, hi in boxes:
        lo_m = np.array([(lo[0] - h - 0.5) * s, (lo[1] - h - 0.5) * s, lo[2] * s])
        hi_m = np.array([(hi[0] - h - 0.5) * s, (hi[1] - h - 0.5) * s, hi[2] * s])
        count = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])
        parts.append(
            Part("fixed", "box", (lo_m + hi_m) / 2, hi_m - lo_m, np.zeros(3), mass * count / n_vox)
        )
    hx, hy, hz = p.head_size
    parts.append(
        Part(
            "fixed",
            "box",
            np.array([0.0, 0.0, hz / 2]),
            np.array(p.head_size),
            np.zeros(3),
            p.head_mass,
        )
    )
    return parts


def build_model(body: Body) -> tuple[list[LinkSpec], list[JointSpec]]:
    p = body.params
    base = LinkSpec("base", np.zeros(3), skeleton_parts(body))
    links = {-1: base}
    order = [base]
    joints = []
    carrier_link = {-1: base}  # organ index of a joint -> the link of its moving cuboid
    for idx, organ in enumerate(body.organs):
        parent = carrier_link[organ.parent]
        parts = organ_parts(organ, p)
        parent.parts.extend(pt for pt in parts if pt.role == "fixed")
        if organ.kind in (WHEEL, JOINT):
            origin = hinge_point(organ, p)
            name = f"{'wheel' if organ.kind == WHEEL else 'leg'}_{idx}"
            link = LinkSpec(name, origin, [pt for pt in parts if pt.role == "moving"], idx)
            if organ.kind == WHEEL:
                # axle along the normal, signed towards +x/+y: a left/right (front/back) pair given
                # equal commands turns the same way and drives straight
                nrm = np.asarray(organ.normal, float)
                axis = nrm if nrm.sum() > 0 else -nrm
            else:
                axis = organ.hinge_axis()
            joints.append(
                JointSpec(
                    f"{name}_joint",
                    "continuous" if organ.kind == WHEEL else "revolute",
                    parent.name,
                    name,
                    tuple(float(v) for v in axis),
                    idx,
                )
            )
            if organ.kind == JOINT:
                carrier_link[idx] = link
        else:
            own = [pt for pt in parts if pt.role == "own"]
            name = f"{'sensor' if organ.kind == SENSOR else 'caster'}_{idx}"
            link = LinkSpec(name, own[0].centre.copy(), own, idx)
            joints.append(
                JointSpec(f"{name}_joint", "fixed", parent.name, name, (1.0, 0.0, 0.0), idx)
            )
        links[idx] = link
        order.append(link)
    return order, joints


def _part_inertia(pt: Part) -> np.ndarray:
    m = pt.mass
    if pt.shape == "box":
        a, b, c = pt.size
        return np.diag([m * (b * b + c * c), m * (a * a + c * c), m * (a * a + b * b)]) / 12.0
    if pt.shape == "sphere":
        return np.eye(3) * 0.4 * m * pt.size[0] ** 2
    r, length = pt.size[0], pt.size[1]
    along = 0.5 * m * r * r
    perp = m * (3 * r * r + length * length) / 12.0
    a = np.asarray(pt.axis, float)
    return perp * np.eye(3) + (along - perp) * np.outer(a, a)


def link_inertial(link: LinkSpec) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, COM relative to the link frame, inertia tensor about the COM)."""
    mass = sum(pt.mass for pt in link.parts)
    if mass <= 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(pt.mass * pt.centre for pt in link.parts) / mass
    inertia = np.zeros((3, 3))
    for pt in link.parts:
        d = pt.centre - com
        inertia += _part_inertia(pt) + pt.mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return mass, com - link.origin, inertia


def expected_inertials(body: Body) -> dict[str, tuple[float, np.ndarray]]:
    """Link name -> (mass, COM in the link frame): what a loaded URDF must show."""
    links, _ = build_model(body)
    return {ln.name: link_inertial(ln)[:2] for ln in links}


def _f(v) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def _geometry(pt: Part) -> tuple[str, str]:
    if pt.shape == "box":
        return f'<box size="{_f(pt.size)}"/>', "0 0 0"
    if pt.shape == "sphere":
        return f'<sphere radius="{pt.size[0]:.6g}"/>', "0 0 0"
    ax = np.abs(pt.axis)
    rpy = "0 1.5708 0" if ax[0] > 0.5 else ("1.5708 0 0" if ax[1] > 0.5 else "0 0 0")
    return f'<cylinder radius="{pt.size[0]:.6g}" length="{pt.size[1]:.6g}"/>', rpy


_COLOURS = {
    "base": "0.9 0.9 0.85 1",
    "wheel": "0.8 0.1 0.1 1",
    "sensor": "0.1 0.7 0.1 1",
    "leg": "0.1 0.2 0.8 1",
    "caster": "0.1 0.1 0.1 1",
}


def body_to_urdf(body: Body, name: str = "are_robot", motors: MotorLimits | None = None) -> str:
    """
    URDF text of the body (primitives only, no meshes; one material per organ type).

    Joint ``<limit>`` effort and velocity are the motors' torque and speed limits (wheels:
    ``wheel_torque`` / ``wheel_max_speed``, legs: ``joint_torque`` / ``joint_max_speed``), so the
    exported model states what the simulation enforces.
    """
    mo = motors if motors is not None else DefaultMotorLimits()
    links, joints = build_model(body)
    out = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    for key, rgba in _COLOURS.items():
        out.append(f'  <material name="{key}"><color rgba="{rgba}"/></material>')
    for ln in links:
        mass, com, inertia = link_inertial(ln)
        mass = max(mass, 1e-4)
        inertia = inertia + np.eye(3) * 1e-9
        out.append(f'  <link name="{ln.name}">')
        out.append(
            f'    <inertial><origin xyz="{_f(com)}" rpy="0 0 0"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{inertia[0, 0]:.6g}" ixy="{inertia[0, 1]:.6g}" '
            f'ixz="{inertia[0, 2]:.6g}" '
            f'iyy="{inertia[1, 1]:.6g}" iyz="{inertia[1, 2]:.6g}" '
            f'izz="{inertia[2, 2]:.6g}"/></inertial>'
        )
        material = ln.name.split("_")[0]
        for pt in ln.parts:
            geom, rpy = _geometry(pt)
            xyz = _f(pt.centre - ln.origin)
            out.append(
                f'    <visual><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{geom}</geometry>'
                f'<material name="{material}"/></visual>'
            )
            out.append(
                f'    <collision><origin xyz="{xyz}" '
                f'rpy="{rpy}"/><geometry>{geom}</geometry></collision>'
            )
        out.append("  </link>")
    origin = {ln.name: ln.origin for ln in links}
    p = body.params
    for j in joints:
        xyz = _f(origin[j.child] - origin[j.parent])
        out.append(f'  <joint name="{j.name}" type="{j.kind}">')
        out.append(f'    <parent link="{j.parent}"/><child link="{j.child}"/>')
        out.append(f'    <origin xyz="{xyz}" rpy="0 0 0"/>')
        if j.kind != "fixed":
            out.append(f'    <axis xyz="{_f(j.axis)}"/>')
        if j.kind == "revolute":
            out.append(
                f'    <limit lower="{-p.joint_range:.6g}" upper="{p.joint_range:.6g}" '
                f'effort="{mo.joint_torque:.6g}" velocity="{mo.joint_max_speed:.6g}"/>'
            )
        elif j.kind == "continuous":
            out.append(
                f'    <limit effort="{mo.wheel_torque:.6g}" velocity="{mo.wheel_max_speed:.6g}"/>'
            )
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"
