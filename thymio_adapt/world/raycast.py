"""
Analytic plan-view ray caster: rays vs oriented wall boxes and robot discs (numba).

All sensors, walls and robot bodies overlap in height (rays run at the body's mid height, walls are
5 cm high), so the 3-D ray test reduces to 2-D: a wall is an oriented rectangle, a robot a disc.
A ray that starts inside a wall or another robot's disc has distance 0; a robot's own disc is never
tested. The poses come from pybullet, so this sensor sees exactly the scene the physics holds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def ray_box(ox, oy, dx, dy, cx, cy, c, s, hx, hy, max_dist):
    """
    Distance along the unit ray (o, d) to the box (centre, cos/sin yaw, half extents).

    Or inf.
    """
    px = ox - cx
    py = oy - cy
    lx = c * px + s * py
    ly = -s * px + c * py
    ldx = c * dx + s * dy
    ldy = -s * dx + c * dy
    if abs(lx) <= hx and abs(ly) <= hy:
        return 0.0
    t_near = -math.inf
    t_far = math.inf
    # slab x
    if ldx == 0.0:
        if abs(lx) > hx:
            return math.inf
    else:
        t1 = (-hx - lx) / ldx
        t2 = (hx - lx) / ldx
        if t1 > t2:
            t1, t2 = t2, t1
        t_near = max(t_near, t1)
        t_far = min(t_far, t2)
    # slab y
    if ldy == 0.0:
        if abs(ly) > hy:
            return math.inf
    else:
        t1 = (-hy - ly) / ldy
        t2 = (hy - ly) / ldy
        if t1 > t2:
            t1, t2 = t2, t1
        t_near = max(t_near, t1)
        t_far = min(t_far, t2)
    if t_near > t_far or t_far < 0.0 or t_near > max_dist:
        return math.inf
    return t_near


@njit(cache=True)
def ray_circle(ox, oy, dx, dy, cx, cy, r, max_dist):
    """Distance along the unit ray (o, d) to the disc (c, r), 0 if o is inside, or inf."""
    px = ox - cx
    py = oy - cy
    c = px * px + py * py - r * r
    if c <= 0.0:
        return 0.0
    b = px * dx + py * dy
    if b >= 0.0:  # pointing away
        return math.inf
    disc = b * b - c
    if disc < 0.0:
        return math.inf
    t = -b - math.sqrt(disc)
    if t > max_dist:
        return math.inf
    return t


@njit(cache=True)
def cast_sensors(poses, sensors, walls, body_offset, body_radius, max_dist, out):
    """
    Fill ``out`` (n, k) with the distance each robot's sensor sees (inf = nothing in range).

    poses: (n, 3) x, y, heading of each robot's reference point (wheel-axis midpoint).
    sensors: (k, 3) x, y, yaw of each sensor in the robot frame.
    walls: (m, 6) ``cx, cy, cos, sin, half_length, half_thickness`` (``Arena.wall_boxes``).
    Robot bodies are discs of ``body_radius`` centred ``body_offset`` ahead of the pose point.
    """
    n = poses.shape[0]
    k = sensors.shape[0]
    m = walls.shape[0]
    bx = np.empty(n)
    by = np.empty(n)
    for i in range(n):
        bx[i] = poses[i, 0] + body_offset * math.cos(poses[i, 2])
        by[i] = poses[i, 1] + body_offset * math.sin(poses[i, 2])
    for i in range(n):
        x = poses[i, 0]
        y = poses[i, 1]
        ct = math.cos(poses[i, 2])
        st = math.sin(poses[i, 2])
        for j in range(k):
            ox = x + ct * sensors[j, 0] - st * sensors[j, 1]
            oy = y + st * sensors[j, 0] + ct * sensors[j, 1]
            a = poses[i, 2] + sensors[j, 2]
            dx = math.cos(a)
            dy = math.sin(a)
            best = math.inf
            for w in range(m):
                t = ray_box(
                    ox,
                    oy,
                    dx,
                    dy,
                    walls[w, 0],
                    walls[w, 1],
                    walls[w, 2],
                    walls[w, 3],
                    walls[w, 4],
                    walls[w, 5],
                    max_dist,
                )
                if t < best:
                    best = t
            for r in range(n):
                if r == i:
                    continue
                t = ray_circle(ox, oy, dx, dy, bx[r], by[r], body_radius, max_dist)
                if t < best:
                    best = t
            if best > max_dist:
                best = math.inf
            out[i, j] = best


def sensor_rays(poses: np.ndarray, sensors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    World-frame sensor origins (n, k, 2) and unit directions (n, k, 2).

    Numpy, for ray tests.
    """
    x, y, th = poses[:, 0:1], poses[:, 1:2], poses[:, 2:3]
    ct, st = np.cos(th), np.sin(th)
    ox = x + ct * sensors[None, :, 0] - st * sensors[None, :, 1]
    oy = y + st * sensors[None, :, 0] + ct * sensors[None, :, 1]
    a = th + sensors[None, :, 2]
    return np.stack((ox, oy), axis=-1), np.stack((np.cos(a), np.sin(a)), axis=-1)


def warm_up() -> None:
    """Compile (or load from cache) every kernel with the argument types the world uses."""
    poses = np.zeros((2, 3))
    poses[1, 0] = 0.5
    sensors = np.zeros((1, 3))
    walls = np.array([[1.0, 0.0, 1.0, 0.0, 0.1, 0.01]])
    out = np.empty((2, 1))
    cast_sensors(poses, sensors, walls, 0.0, 0.05, 0.1, out)
