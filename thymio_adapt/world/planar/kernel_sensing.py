"""
The planar kernel's sensing: IR rays, puck and nest sensors, the carrying flag.

IR: rays vs walls and vs the discs of other robots in the same arena, the robot's value curve,
mean over the rays of a sensor, additive noise from the normal pool (a robot nothing is near
uses its noise numbers all the same, so the pool's position never depends on the scene), optional
rounding. Puck and nest sensors (foraging): (range - d)/range of the nearest free puck and of
the nest inside the cone, else 0.

May import numpy, numba, :mod:`.kernel_layout` and the shared ray tests of
:mod:`thymio_adapt.world.raycast`.
"""

import math

import numpy as np

from thymio_adapt.world.planar.kernel_layout import (
    _hot,
    _inl,
    FP_CONE_COS,
    FP_NEST_RANGE,
    FP_NEST_X,
    FP_NEST_Y,
    FP_PUCK_RANGE,
    IS_NPOS,
    MP_IR_NOISE,
    MP_IR_RANGE,
    MP_IR_ROUND,
    MP_IR_SCALE,
    MP_RADIUS,
    MP_REACH,
    WP_BOX,
    WP_FORAGE,
    WP_X0,
    WP_X1,
    WP_Y0,
    WP_Y1,
)
from thymio_adapt.world.raycast import ray_box, ray_circle


@_inl
def interp_curve(d, xs, ys):
    """
    Linear interpolation of the IR value curve.

    ``ys[0]`` at or below ``xs[0]``, 0 at or beyond the last distance (and for d = inf).
    """
    n = xs.shape[0]
    if d >= xs[n - 1]:
        return 0.0
    if d <= xs[0]:
        return ys[0]
    k = 1
    while xs[k] < d:
        k += 1
    return ys[k - 1] + (ys[k] - ys[k - 1]) * (d - xs[k - 1]) / (xs[k] - xs[k - 1])


@_inl
def _box_exit(ox, oy, dx, dy, x0, x1, y0, y1, max_d):
    """
    Distance along the unit ray to the rim of the rectangle (0 if o is outside it).

    Or inf when farther than max_d (divides only when a wall is in range).
    """
    if ox <= x0 or ox >= x1 or oy <= y0 or oy >= y1:
        return 0.0
    t = math.inf
    if dx > 0.0:
        if x1 - ox < max_d * dx:
            t = (x1 - ox) / dx
    elif dx < 0.0:
        if x0 - ox > max_d * dx:
            t = (x0 - ox) / dx
    if dy > 0.0:
        if y1 - oy < max_d * dy:
            t = min(t, (y1 - oy) / dy)
    elif dy < 0.0:
        if y0 - oy > max_d * dy:
            t = min(t, (y0 - oy) / dy)
    return t


@_inl
def _cone_reaches_box(ox, oy, ca, sa, hc, hs, x0, x1, y0, y1, max_d):
    """
    Tell whether any direction of the cone can reach the rectangle's rim within max_d from o.

    Cone: axis (ca, sa), half opening with cos hc, sin hs < pi/2. Always True when o is outside the
    rectangle.
    """
    if ox <= x0 or ox >= x1 or oy <= y0 or oy >= y1:
        return True
    c_lo = ca * hc + sa * hs  # cos(a - h)
    c_hi = ca * hc - sa * hs  # cos(a + h)
    s_lo = sa * hc - ca * hs  # sin(a - h)
    s_hi = sa * hc + ca * hs  # sin(a + h)
    max_dx = 1.0 if ca >= hc else max(c_lo, c_hi)
    min_dx = -1.0 if -ca >= hc else min(c_lo, c_hi)
    max_dy = 1.0 if sa >= hc else max(s_lo, s_hi)
    min_dy = -1.0 if -sa >= hc else min(s_lo, s_hi)
    return (
        (max_dx > 0.0 and x1 - ox < max_d * max_dx)
        or (min_dx < 0.0 and ox - x0 < -max_d * min_dx)
        or (max_dy > 0.0 and y1 - oy < max_d * max_dy)
        or (min_dy < 0.0 and oy - y0 < -max_d * min_dy)
    )


@_inl
def _in_cone(dot, d2, cone, cone2):
    """
    Tell whether dot > sqrt(d2)·cone, without the root (cone = cos of the half opening).

    d2 = 0 counts as in.
    """
    if d2 == 0.0:
        return True
    if cone >= 0.0:
        return dot > 0.0 and dot * dot > d2 * cone2
    return dot >= 0.0 or dot * dot < d2 * cone2


@_hot
def sense(a):
    """
    Refresh every robot's IR values and, when foraging, the carrying / puck / nest inputs.

    ``a``: the world's :class:`~.kernel_layout.KernelArrays`. IR values: ``prox`` raw, ``dist``
    nearest ray distance, ``inputs`` normalised. ``centres`` must be current
    (:func:`~.kernel_physics.update_centres`).
    """
    poses = a.poses
    mp = a.mp
    wp = a.wp
    fp = a.fp
    sens = a.sens
    rays = a.rays
    walls = a.walls
    curve_x = a.curve_x
    curve_y = a.curve_y
    gstart = a.gstart
    grp = a.grp
    pucks = a.pucks
    carrier = a.carrier
    carried = a.carried
    prox = a.prox
    dist = a.dist
    inputs = a.inputs
    centres = a.centres
    near = a.near
    npool = a.npool
    istate = a.istate
    n = poses.shape[0]
    k = sens.shape[0]
    n_rays = rays.shape[0]
    inv_rays = 1.0 / n_rays
    m = walls.shape[0]
    r = mp[MP_RADIUS]
    rng_ir = mp[MP_IR_RANGE]
    reach = mp[MP_REACH]
    nsd = mp[MP_IR_NOISE]
    inv_scale = 1.0 / mp[MP_IR_SCALE]
    do_round = mp[MP_IR_ROUND] != 0.0
    box = wp[WP_BOX] != 0.0
    x0 = wp[WP_X0]
    x1 = wp[WP_X1]
    y0 = wp[WP_Y0]
    y1 = wp[WP_Y1]
    forage = wp[WP_FORAGE] != 0.0
    cone = fp[FP_CONE_COS]
    cone2 = cone * cone
    prange = fp[FP_PUCK_RANGE]
    nrange = fp[FP_NEST_RANGE]
    n_p = pucks.shape[1]
    # half opening of a sensor's cone of rays (rays are symmetric: first = -h, last = +h)
    h_cos = rays[n_rays - 1, 0]
    h_sin = abs(rays[n_rays - 1, 1])
    for i in range(n):
        x = poses[i, 0]
        y = poses[i, 1]
        ct = centres[i, 2]
        st = centres[i, 3]
        g = grp[i]
        lo = gstart[g]
        hi = gstart[g + 1]
        # what can this robot's rays reach at all?
        n_near = 0
        if box:
            wall_near = min(min(x - x0, x1 - x), min(y - y0, y1 - y)) < reach
        else:
            for w in range(m):
                dx = x - walls[w, 0]
                dy = y - walls[w, 1]
                c = walls[w, 2]
                s = walls[w, 3]
                lx = max(abs(c * dx + s * dy) - walls[w, 4], 0.0)
                ly = max(abs(-s * dx + c * dy) - walls[w, 5], 0.0)
                if lx * lx + ly * ly < reach * reach:
                    near[n_near] = w
                    n_near += 1
            wall_near = n_near > 0
        robot_near = False
        for j in range(lo, hi):
            if j != i:
                dx = centres[j, 0] - x
                dy = centres[j, 1] - y
                if dx * dx + dy * dy < (reach + r) * (reach + r):
                    robot_near = True
        if not (wall_near or robot_near):
            for s_i in range(k):
                prox[i, s_i] = 0.0
                dist[i, s_i] = math.inf
                inputs[i, s_i] = 0.0
            if nsd > 0.0:
                istate[IS_NPOS] += k
        else:
            for s_i in range(k):
                best_d = math.inf
                total = 0.0
                ox = x + ct * sens[s_i, 0] - st * sens[s_i, 1]
                oy = y + st * sens[s_i, 0] + ct * sens[s_i, 1]
                ca = ct * sens[s_i, 3] - st * sens[s_i, 4]
                sa = st * sens[s_i, 3] + ct * sens[s_i, 4]
                see_walls = wall_near
                if box and see_walls:
                    see_walls = _cone_reaches_box(
                        ox, oy, ca, sa, h_cos, h_sin, x0, x1, y0, y1, rng_ir
                    )
                if see_walls or robot_near:
                    for q in range(n_rays):
                        dx = ca * rays[q, 0] - sa * rays[q, 1]
                        dy = sa * rays[q, 0] + ca * rays[q, 1]
                        d = math.inf
                        if see_walls:
                            if box:
                                d = _box_exit(ox, oy, dx, dy, x0, x1, y0, y1, rng_ir)
                            else:
                                for t in range(n_near):
                                    w = near[t]
                                    dd = ray_box(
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
                                        rng_ir,
                                    )
                                    if dd < d:
                                        d = dd
                        if robot_near:
                            for j in range(lo, hi):
                                if j != i:
                                    dd = ray_circle(
                                        ox, oy, dx, dy, centres[j, 0], centres[j, 1], r, rng_ir
                                    )
                                    if dd < d:
                                        d = dd
                        if d < rng_ir:
                            if d < best_d:
                                best_d = d
                            total += interp_curve(d, curve_x, curve_y)
                v = total * inv_rays
                if nsd > 0.0:
                    p = istate[IS_NPOS]
                    istate[IS_NPOS] = p + 1
                    if v > 0.0:
                        v += nsd * npool[p]
                        if v < 0.0:
                            v = 0.0
                if do_round and v > 0.0:
                    v = np.rint(v)
                prox[i, s_i] = v
                dist[i, s_i] = best_d
                inputs[i, s_i] = v * inv_scale
        if forage:
            cx = centres[i, 0]
            cy = centres[i, 1]
            inputs[i, k] = 1.0 if carried[i] >= 0 else 0.0
            # puck sensor: nearest free puck inside the cone (LightTypeSensor: (range - d)/range);
            # in the cone <=> dot > d·cos(cone/2), tested on squares
            best2 = prange * prange
            found = False
            for q in range(n_p):
                if carrier[g, q] >= 0:
                    continue
                dx = pucks[g, q, 0] - cx
                dy = pucks[g, q, 1] - cy
                d2 = dx * dx + dy * dy
                if d2 >= best2:
                    continue
                dot = dx * ct + dy * st
                if _in_cone(dot, d2, cone, cone2):
                    best2 = d2
                    found = True
            inputs[i, k + 1] = (prange - math.sqrt(best2)) / prange if found else 0.0
            dx = fp[FP_NEST_X] - cx
            dy = fp[FP_NEST_Y] - cy
            d2 = dx * dx + dy * dy
            val = 0.0
            if d2 < nrange * nrange:
                dot = dx * ct + dy * st
                if _in_cone(dot, d2, cone, cone2):
                    val = (nrange - math.sqrt(d2)) / nrange
            inputs[i, k + 2] = val
