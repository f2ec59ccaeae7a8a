"""
The numba kernel of the planar world: n differential-drive robots, IR rays, collisions, foraging.

Everything here works on plain arrays (struct of arrays, robot index first) so one call advances
many robots -- and many independent arenas -- at once. :class:`~.world.PlanarWorld` owns the
arrays and documents their meaning; the layout of the small parameter vectors is given by the
``MP_*``, ``WP_*``, ``FP_*``, ``IS_*`` and ``EV_*`` indices below.

One world step, for every robot in index order
  1. wheels: commanded speeds (robot units), optional multiplicative noise (1 + sd·N), clipped to
     ± max, then the *exact* differential-drive arc over the control period (in substeps so that no
     robot moves more than half its radius at once in the "slide" collision mode);
  2. collisions, kinematic: "slide" pushes the body disc out of walls along the contact normal and
     pushes overlapping robots of the same arena apart (half each); "revert" (JBotEvolver's
     ``SimpleCollisionManager``) puts a robot that touches a wall back at its previous position,
     its heading unchanged;
  3. foraging (when on): a carried puck is delivered when its robot's centre is inside the nest and
     respawns at once at a random place; then a robot carrying nothing picks the nearest free puck
     whose centre is within ``pick`` of its rim; free pucks a robot runs into are pushed aside;
  4. sensors, when a sensor period has elapsed: IR rays vs walls and vs the discs of other robots
     in the same arena, the robot's value curve, mean over the rays of a sensor, additive noise;
     puck and nest sensors (cone, range) and the carrying flag.

Random numbers come from two pools of pre-drawn numbers (standard normals, uniforms) that the
Python side refills from seeded generators; a step that could run a pool dry returns first.

The per-step functions (``_hot``) run without numba's reference counting: they allocate nothing,
and the counting of their array arguments was most of a step's time. ``run_loop`` keeps it (the
controllers it is given may allocate). The closed loop of a known (controller, reward) pair is
cached on disk (:func:`cached_loop`, with a freshness stamp covering every file it inlines).

May import numpy, numba, the standard library and the shared ray tests of
:mod:`thymio_adapt.world.raycast`.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import os
from pathlib import Path
import types

import numpy as np

from thymio_adapt.numba_cache import ensure_cache_dir

ensure_cache_dir()

from numba import njit  # noqa: E402

from thymio_adapt.world.raycast import ray_box, ray_circle  # noqa: E402

#: small helpers of the hot loops, inlined into their callers
_inl = njit(cache=True, error_model="numpy", inline="always")
#: the per-step functions (no Python division-by-zero checks: a zero divisor cannot occur by
#: construction); they allocate nothing, so they run without numba's reference counting
#: (``_nrt=False``). With it, every call increfs and decrefs each array argument (atomic updates):
#: 20-50 of them per robot-step, about half of its time (the move alone: 170 -> 64 ns).
#: Results are unchanged (no arithmetic differs).
_hot = njit(cache=True, error_model="numpy", _nrt=False)

# model parameters (mp)
(
    MP_RADIUS,
    MP_OFFSET,
    MP_AXIS,
    MP_UPM,
    MP_MAXU,
    MP_IR_RANGE,
    MP_WHEEL_NOISE,
    MP_IR_NOISE,
    MP_IR_ROUND,
    MP_IR_SCALE,
    MP_REACH,
) = range(11)
N_MP = 11
# world parameters (wp)
(
    WP_DT, WP_SENSOR_PERIOD, WP_BOX, WP_X0, WP_X1, WP_Y0, WP_Y1, WP_COLLISION, WP_FORAGE,
    WP_CMD_DELAY, WP_EULER,
) = range(11)  # fmt: skip
N_WP = 11
#: the most control steps a command may wait before it moves the robot (``WP_CMD_DELAY``); the
#: world's command array holds the applied pair and this many waiting pairs
MAX_CMD_DELAY = 2
COLLISION_SLIDE, COLLISION_REVERT = 0, 1
# foraging parameters (fp)
(
    FP_NEST_X,
    FP_NEST_Y,
    FP_NEST_R,
    FP_PICK,
    FP_CONE_COS,
    FP_PUCK_RANGE,
    FP_NEST_RANGE,
    FP_RMIN,
    FP_RMAX,
    FP_PUCK_R,
    FP_PUSH,
) = range(11)
N_FP = 11
# integer state (istate)
IS_NPOS, IS_UPOS, IS_STEPS, IS_NEXT_REFRESH = range(4)
N_IS = 4
# events (ev), per robot
EV_DELIVERED, EV_PICKED, EV_DELIVERED_TOTAL, EV_PICKED_TOTAL = range(4)
N_EV = 4
#: task inputs appended after the IR values when foraging is on (original code's input order:
#: WallRaySensor id 1, PreyCarriedSensor id 2, PreySensor id 3, NestSensor id 4 in forage.conf)
TASK_INPUTS = ("carrying", "puck", "nest")
_EPS_T = 1e-9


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
def _wrap(a):
    """Angle in (−π, π]."""
    while a > math.pi:
        a -= 2.0 * math.pi
    while a <= -math.pi:
        a += 2.0 * math.pi
    return a


@_inl
def _push_walls(cx, cy, r, walls):
    """Push the disc (cx, cy, r) out of every wall box it overlaps; returns (cx, cy, hit)."""
    hit = False
    for w in range(walls.shape[0]):
        wx = walls[w, 0]
        wy = walls[w, 1]
        c = walls[w, 2]
        s = walls[w, 3]
        hx = walls[w, 4]
        hy = walls[w, 5]
        dx = cx - wx
        dy = cy - wy
        lx = c * dx + s * dy
        ly = -s * dx + c * dy
        if abs(lx) >= hx + r or abs(ly) >= hy + r:
            continue
        qx = min(max(lx, -hx), hx)
        qy = min(max(ly, -hy), hy)
        ex = lx - qx
        ey = ly - qy
        d2 = ex * ex + ey * ey
        if d2 >= r * r:
            continue
        hit = True
        if d2 > 1e-24:
            d = math.sqrt(d2)
            k = (r - d) / d
            lx += ex * k
            ly += ey * k
        elif hx - abs(lx) < hy - abs(ly):  # centre inside the box: out through the nearest face
            lx = math.copysign(hx + r, lx)
        else:
            ly = math.copysign(hy + r, ly)
        cx = wx + c * lx - s * ly
        cy = wy + s * lx + c * ly
    return cx, cy, hit


@_inl
def _touches_walls(cx, cy, r, walls):
    for w in range(walls.shape[0]):
        dx = cx - walls[w, 0]
        dy = cy - walls[w, 1]
        c = walls[w, 2]
        s = walls[w, 3]
        lx = abs(c * dx + s * dy) - walls[w, 4]
        ly = abs(-s * dx + c * dy) - walls[w, 5]
        ex = max(lx, 0.0)
        ey = max(ly, 0.0)
        if ex * ex + ey * ey < r * r:
            return True
    return False


@_inl
def _keep_out_of_walls(cx, cy, r, walls, wp):
    if wp[WP_BOX] != 0.0:
        cx = min(max(cx, wp[WP_X0] + r), wp[WP_X1] - r)
        cy = min(max(cy, wp[WP_Y0] + r), wp[WP_Y1] - r)
        return cx, cy
    for _ in range(4):
        cx, cy, hit = _push_walls(cx, cy, r, walls)
        if not hit:
            break
    return cx, cy


@_inl
def _disc_touches_walls(cx, cy, r, walls, wp):
    if wp[WP_BOX] != 0.0:
        return cx < wp[WP_X0] + r or cx > wp[WP_X1] - r or cy < wp[WP_Y0] + r or cy > wp[WP_Y1] - r
    return _touches_walls(cx, cy, r, walls)


@_hot
def _separate_robots(poses, gstart, mp):
    """
    Push overlapping robot discs of the same arena apart.

    Half each (JBotEvolver and pybullet both share the correction).
    """
    r = mp[MP_RADIUS]
    off = mp[MP_OFFSET]
    two_r = 2.0 * r
    moved = False
    for g in range(gstart.shape[0] - 1):
        lo = gstart[g]
        hi = gstart[g + 1]
        for i in range(lo, hi):
            for j in range(i + 1, hi):
                cix = poses[i, 0] + off * math.cos(poses[i, 2])
                ciy = poses[i, 1] + off * math.sin(poses[i, 2])
                cjx = poses[j, 0] + off * math.cos(poses[j, 2])
                cjy = poses[j, 1] + off * math.sin(poses[j, 2])
                dx = cjx - cix
                dy = cjy - ciy
                d2 = dx * dx + dy * dy
                if d2 >= two_r * two_r:
                    continue
                d = math.sqrt(d2)
                if d < 1e-12:
                    dx = 1.0
                    dy = 0.0
                    d = 1.0
                    h = r
                else:
                    h = 0.5 * (two_r - d)
                ux = dx / d * h
                uy = dy / d * h
                poses[i, 0] -= ux
                poses[i, 1] -= uy
                poses[j, 0] += ux
                poses[j, 1] += uy
                moved = True
    return moved


@_hot
def update_centres(poses, mp, centres):
    """``centres`` (n, 4) = body-disc centre x, y and cos, sin of the heading of every robot."""
    off = mp[MP_OFFSET]
    for i in range(poses.shape[0]):
        ct = math.cos(poses[i, 2])
        st = math.sin(poses[i, 2])
        centres[i, 0] = poses[i, 0] + off * ct
        centres[i, 1] = poses[i, 1] + off * st
        centres[i, 2] = ct
        centres[i, 3] = st


@_hot
def _move_and_collide(poses, prev, cmd, mp, wp, walls, gstart, centres, npool, istate):
    n = poses.shape[0]
    dt = wp[WP_DT]
    r = mp[MP_RADIUS]
    off = mp[MP_OFFSET]
    inv_axis = 1.0 / mp[MP_AXIS]
    inv_upm = 1.0 / mp[MP_UPM]
    maxu = mp[MP_MAXU]
    wsd = mp[MP_WHEEL_NOISE]
    revert = wp[WP_COLLISION] == COLLISION_REVERT
    n_sub = 1
    if not revert:
        vmax = 0.0
        for i in range(n):
            sp = (abs(cmd[i, 0]) + abs(cmd[i, 1])) * (0.5 + off * inv_axis) * inv_upm
            if sp > vmax:
                vmax = sp
        if wsd > 0.0:
            vmax *= 1.0 + 6.0 * wsd
        n_sub = max(1, int(math.ceil(vmax * dt / (0.5 * r))))
    h_dt = dt / n_sub
    euler = wp[WP_EULER] != 0.0
    for i in range(n):
        left = cmd[i, 0]
        right = cmd[i, 1]
        if wsd > 0.0:
            p = istate[IS_NPOS]
            left *= 1.0 + wsd * npool[p]
            right *= 1.0 + wsd * npool[p + 1]
            istate[IS_NPOS] = p + 2
        left = min(max(left, -maxu), maxu) * inv_upm
        right = min(max(right, -maxu), maxu) * inv_upm
        v = 0.5 * (left + right)
        w = (right - left) * inv_axis
        x = poses[i, 0]
        y = poses[i, 1]
        th = poses[i, 2]
        prev[i, 0] = x
        prev[i, 1] = y
        prev[i, 2] = th
        half = 0.5 * w * h_dt
        sh = math.sin(half)
        ch = math.cos(half)
        chord = v * h_dt * (sh / half if half != 0.0 else 1.0)
        ct = math.cos(th)
        st = math.sin(th)
        # rotation by 2·half per substep: cos/sin by the double-angle formulas (no more trig)
        c2 = 1.0 - 2.0 * sh * sh
        s2 = 2.0 * sh * ch
        for _ in range(n_sub):
            if euler:
                # JBotEvolver's DifferentialDriveRobot.updateActuators: along the old heading
                x += v * h_dt * ct
                y += v * h_dt * st
                th = _wrap(th + w * h_dt)
                ct = math.cos(th)
                st = math.sin(th)
            else:
                # the arc's chord points half-way between the old and the new heading
                x += chord * (ct * ch - st * sh)
                y += chord * (st * ch + ct * sh)
                th = _wrap(th + w * h_dt)
                ct, st = ct * c2 - st * s2, st * c2 + ct * s2
            cx = x + off * ct
            cy = y + off * st
            if revert:
                if _disc_touches_walls(cx, cy, r, walls, wp):
                    # JBotEvolver: back to the previous position, keep the new heading
                    x = prev[i, 0]
                    y = prev[i, 1]
                    cx = x + off * ct
                    cy = y + off * st
                    if off != 0.0 and _disc_touches_walls(
                        cx, cy, r, walls, wp
                    ):  # turning an offset body
                        cx, cy = _keep_out_of_walls(cx, cy, r, walls, wp)
                        x = cx - off * ct
                        y = cy - off * st
            else:
                cx2, cy2 = _keep_out_of_walls(cx, cy, r, walls, wp)
                x += cx2 - cx
                y += cy2 - cy
                cx = cx2
                cy = cy2
        poses[i, 0] = x
        poses[i, 1] = y
        poses[i, 2] = th
        centres[i, 0] = cx
        centres[i, 1] = cy
        centres[i, 2] = ct
        centres[i, 3] = st
    if gstart.shape[0] - 1 < n:  # some arena holds more than one robot
        for _ in range(n_sub):
            if not _separate_robots(poses, gstart, mp):
                break
            for i in range(n):
                ct = math.cos(poses[i, 2])
                st = math.sin(poses[i, 2])
                cx = poses[i, 0] + off * ct
                cy = poses[i, 1] + off * st
                cx2, cy2 = _keep_out_of_walls(cx, cy, r, walls, wp)
                poses[i, 0] += cx2 - cx
                poses[i, 1] += cy2 - cy
        update_centres(poses, mp, centres)


@_hot
def respawn_puck(pucks, g, p, fp, upool, istate):
    """
    Put puck p of arena g in a new random place.

    Radius U(r_min, r_max) and angle U(0, 2π) around the nest
    (RoundForageEnvironment.newRandomPosition).
    """
    u = istate[IS_UPOS]
    rad = fp[FP_RMIN] + upool[u] * (fp[FP_RMAX] - fp[FP_RMIN])
    ang = upool[u + 1] * 2.0 * math.pi
    istate[IS_UPOS] = u + 2
    pucks[g, p, 0] = fp[FP_NEST_X] + rad * math.cos(ang)
    pucks[g, p, 1] = fp[FP_NEST_Y] + rad * math.sin(ang)


@_hot
def _forage(centres, mp, wp, fp, grp, pucks, carrier, carried, ev, upool, istate):
    n = centres.shape[0]
    r = mp[MP_RADIUS]
    nest_r2 = fp[FP_NEST_R] * fp[FP_NEST_R]
    n_p = pucks.shape[1]
    pr = fp[FP_PUCK_R]
    push = fp[FP_PUSH] != 0.0
    reach = r + fp[FP_PICK]
    for i in range(n):
        ev[i, EV_DELIVERED] = 0.0
        ev[i, EV_PICKED] = 0.0
        g = grp[i]
        cx = centres[i, 0]
        cy = centres[i, 1]
        # deliveries first, then pick-ups (RoundForageEnvironment.update order)
        p = carried[i]
        if p >= 0:
            dx = cx - fp[FP_NEST_X]
            dy = cy - fp[FP_NEST_Y]
            if dx * dx + dy * dy < nest_r2:
                carrier[g, p] = -1
                carried[i] = -1
                respawn_puck(pucks, g, p, fp, upool, istate)
                ev[i, EV_DELIVERED] += 1.0
                ev[i, EV_DELIVERED_TOTAL] += 1.0
            else:
                # a carried puck rides on its robot (Prey.getPosition returns the holder's
                # position)
                pucks[g, p, 0] = cx
                pucks[g, p, 1] = cy
        if carried[i] < 0:
            best = -1
            best_d2 = reach * reach
            for q in range(n_p):
                if carrier[g, q] >= 0:
                    continue
                dx = pucks[g, q, 0] - cx
                dy = pucks[g, q, 1] - cy
                d2 = dx * dx + dy * dy
                if d2 < best_d2:  # |p - c| - r < pick  <=>  |p - c|^2 < (r + pick)^2
                    best_d2 = d2
                    best = q
            if best >= 0:
                carrier[g, best] = i
                carried[i] = best
                pucks[g, best, 0] = cx
                pucks[g, best, 1] = cy
                ev[i, EV_PICKED] += 1.0
                ev[i, EV_PICKED_TOTAL] += 1.0
        if push:
            lim = r + pr
            for q in range(n_p):
                if carrier[g, q] >= 0:
                    continue
                dx = pucks[g, q, 0] - cx
                dy = pucks[g, q, 1] - cy
                d2 = dx * dx + dy * dy
                if d2 >= lim * lim:
                    continue
                d = math.sqrt(d2)
                if d < 1e-12:
                    dx = centres[i, 2]
                    dy = centres[i, 3]
                    d = 1.0
                px = cx + dx / d * lim
                py = cy + dy / d * lim
                pucks[g, q, 0] = min(max(px, wp[WP_X0] + pr), wp[WP_X1] - pr)
                pucks[g, q, 1] = min(max(py, wp[WP_Y0] + pr), wp[WP_Y1] - pr)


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
def sense(
    poses,
    mp,
    wp,
    fp,
    sens,
    rays,
    walls,
    curve_x,
    curve_y,
    gstart,
    grp,
    pucks,
    carrier,
    carried,
    prox,
    dist,
    inputs,
    centres,
    near,
    npool,
    istate,
):
    """
    Refresh every robot's IR values and, when foraging, the carrying / puck / nest inputs.

    IR values: ``prox`` raw, ``dist`` nearest ray distance, ``inputs`` normalised. ``centres`` must
    be current (:func:`update_centres`).
    """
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


@_hot
def delivered_reward(i, cmd, prox, inputs, ev, rparams):
    """
    Pucks robot i delivered in the step (seed 001's fitness), a ``run_loop`` reward.

    The same value as :func:`thymio_adapt.world.planar.controllers.delivered_reward`, without
    reference counting.
    """
    return ev[i, EV_DELIVERED]


@_hot
def clip_speeds(speeds, max_units, out):
    """
    Copy (n, 2) speeds clipped to ± max_units into ``out``.

    False (``out`` untouched) when any is NaN or infinite.
    """
    n = speeds.shape[0]
    for i in range(n):
        for j in range(2):
            if not math.isfinite(speeds[i, j]):
                return False
    for i in range(n):
        for j in range(2):
            out[i, j] = min(max(speeds[i, j], -max_units), max_units)
    return True


@_hot
def pools_ok(n, k, mp, wp, npool, upool, istate):
    """Whether both pools hold enough numbers for one more world step of n robots."""
    need_n = 0
    if mp[MP_WHEEL_NOISE] > 0.0:
        need_n += 2 * n
    if mp[MP_IR_NOISE] > 0.0:
        need_n += k * n
    need_u = 2 * n if wp[WP_FORAGE] != 0.0 else 0
    return (npool.shape[0] - istate[IS_NPOS] >= need_n) and (
        upool.shape[0] - istate[IS_UPOS] >= need_u
    )


@_hot
def step_all(
    poses,
    prev,
    cmd,
    mp,
    wp,
    fp,
    sens,
    rays,
    walls,
    curve_x,
    curve_y,
    gstart,
    grp,
    pucks,
    carrier,
    carried,
    ev,
    prox,
    dist,
    inputs,
    centres,
    near,
    istate,
    npool,
    upool,
):
    """One control step of the whole world (the caller has checked :func:`pools_ok`)."""
    _move_and_collide(poses, prev, cmd, mp, wp, walls, gstart, centres, npool, istate)
    if wp[WP_FORAGE] != 0.0:
        _forage(centres, mp, wp, fp, grp, pucks, carrier, carried, ev, upool, istate)
    istate[IS_STEPS] += 1
    dt = wp[WP_DT]
    sp = wp[WP_SENSOR_PERIOD]
    t = istate[IS_STEPS] * dt
    if t + _EPS_T >= istate[IS_NEXT_REFRESH] * sp:
        sense(
            poses,
            mp,
            wp,
            fp,
            sens,
            rays,
            walls,
            curve_x,
            curve_y,
            gstart,
            grp,
            pucks,
            carrier,
            carried,
            prox,
            dist,
            inputs,
            centres,
            near,
            npool,
            istate,
        )
        istate[IS_NEXT_REFRESH] = int(math.floor(t / sp + _EPS_T)) + 1


@_hot
def step_n(
    n_steps,
    poses,
    prev,
    cmd,
    mp,
    wp,
    fp,
    sens,
    rays,
    walls,
    curve_x,
    curve_y,
    gstart,
    grp,
    pucks,
    carrier,
    carried,
    ev,
    prox,
    dist,
    inputs,
    centres,
    near,
    istate,
    npool,
    upool,
):
    """
    Up to ``n_steps`` steps with the held commands.

    Returns the steps done (fewer when a pool ran low).
    """
    n = poses.shape[0]
    k = sens.shape[0]
    for s in range(n_steps):
        if not pools_ok(n, k, mp, wp, npool, upool, istate):
            return s
        step_all(
            poses,
            prev,
            cmd,
            mp,
            wp,
            fp,
            sens,
            rays,
            walls,
            curve_x,
            curve_y,
            gstart,
            grp,
            pucks,
            carrier,
            carried,
            ev,
            prox,
            dist,
            inputs,
            centres,
            near,
            istate,
            npool,
            upool,
        )
    return n_steps


def _run_loop(
    ctrl,
    cparams,
    cstate,
    reward,
    rparams,
    n_steps,
    measure_from,
    rewards,
    seen_prox,
    seen_inputs,
    keep_seen,
    out,
    world_args,
):
    """
    Run the closed loop, compiled.

    Every step each robot's controller turns its sensors into wheel commands, the world steps
    (with the command of ``WP_CMD_DELAY`` steps before, 0 = this step's), and
    from step ``measure_from`` on the reward of the step is added to ``rewards``. Returns the steps
    done (fewer when a pool ran low; call again for the rest). ``world_args``: the world's arrays
    as one tuple, in :func:`step_all` order.

    ``ctrl(i, prox, inputs, params, state, out2)`` writes robot i's (left, right) commands in
    robot speed units into ``out2``, reading row i of the 2-D arrays ``prox`` (n, n_ir) raw IR,
    ``inputs`` (n, n_inputs), ``params`` (n, P), ``state`` (n, S) (rows, not views, so no array
    is created per call); ``reward(i, cmd, prox_seen, inputs_seen, ev, rparams) -> float`` scores
    robot i's step from row i of the commands, of the sensor values the controller saw and of the
    step's events (``ev[i, EV_DELIVERED]``). Both must be numba-compiled functions.
    ``keep_seen`` False skips the copies into ``seen_prox`` / ``seen_inputs`` for a reward that
    never reads them (seed 001's pucks delivered: 4 % of a step). ``out``: a scratch of 2 floats
    for the controller's commands (the loop allocates nothing, see :data:`run_loop`).
    """
    (
        poses,
        prev,
        cmd,
        mp,
        wp,
        fp,
        sens,
        rays,
        walls,
        curve_x,
        curve_y,
        gstart,
        grp,
        pucks,
        carrier,
        carried,
        ev,
        prox,
        dist,
        inputs,
        centres,
        near,
        istate,
        npool,
        upool,
    ) = world_args
    n = poses.shape[0]
    k = sens.shape[0]
    n_in = inputs.shape[1]
    delay = int(wp[WP_CMD_DELAY])
    last = 2 * delay  # the newest command's column
    for s in range(n_steps):
        if not pools_ok(n, k, mp, wp, npool, upool, istate):
            return s
        for i in range(n):
            out[0] = 0.0
            out[1] = 0.0
            ctrl(i, prox, inputs, cparams, cstate, out)
            a = out[0]
            b = out[1]
            for c in range(last):  # the waiting commands move up; the oldest is applied
                cmd[i, c] = cmd[i, c + 2]
            cmd[i, last] = a if math.isfinite(a) else 0.0
            cmd[i, last + 1] = b if math.isfinite(b) else 0.0
        if keep_seen and s >= measure_from:
            for i in range(n):
                for j in range(k):
                    seen_prox[i, j] = prox[i, j]
                for j in range(n_in):
                    seen_inputs[i, j] = inputs[i, j]
        step_all(  # spelled out: numba inlines no call with *args
            poses,
            prev,
            cmd,
            mp,
            wp,
            fp,
            sens,
            rays,
            walls,
            curve_x,
            curve_y,
            gstart,
            grp,
            pucks,
            carrier,
            carried,
            ev,
            prox,
            dist,
            inputs,
            centres,
            near,
            istate,
            npool,
            upool,
        )
        if s >= measure_from:
            for i in range(n):
                rewards[i] += reward(i, cmd, seen_prox, seen_inputs, ev, rparams)
    return n_steps


# Not cached on disk: the controller and reward arrive as first-class functions, so every process
# compiles its own specialisation and numba's cache index for it only grows (and was seen to
# break: 'underlying object has vanished'). Compiling it costs ~2 s once per process; the known
# pairs run cached loops instead (:func:`cached_loop`). With reference counting: its controller
# and reward may allocate.
run_loop = njit(cache=False, error_model="numpy")(_run_loop)


def _twin(fn, **callees):
    """
    Return an inlined twin of the ``_hot`` function ``fn``: its code, callees swapped by name.

    For the cached closed loops, which run without reference counting: there the parts of a world
    step are inlined (numba IR) instead of called. Called, each took its array arguments as
    separate scalars (nine per 2-D array, about 500 per robot-step): inlined, a seed-001 step
    takes 0.29 instead of 0.42 us, the same operations in the same order. Not for counted
    callers (:data:`run_loop`, whose controllers may allocate): inlined there, every array use
    would be counted and cost more, not less. Not cached itself (only ever inlined).
    """
    py = fn.py_func if hasattr(fn, "py_func") else fn
    scope = dict(py.__globals__)
    scope.update(callees)
    twin = types.FunctionType(py.__code__, scope, py.__name__, py.__defaults__, py.__closure__)
    twin.__qualname__ = py.__qualname__
    return njit(error_model="numpy", _nrt=False, inline="always")(twin)


_step_all_inline = _twin(
    step_all,
    _move_and_collide=_twin(_move_and_collide),
    _forage=_twin(_forage),
    sense=_twin(sense),
)
#: :func:`_run_loop` for a :func:`cached_loop`, inlined into it with the step's parts inlined too
#: (there the pair are globals, no function pointers, so numba can cache the whole). The loop
#: allocates nothing and is compiled without reference counting: so must be the pair.
run_loop_inline = _twin(_run_loop, step_all=_step_all_inline, pools_ok=_twin(pools_ok))


# ------------------------------------------------------------------ cached closed loops
# ``run_loop`` takes the controller and the reward as arguments, so it cannot be cached and every
# process compiles it (1-2 s). For the known (controller, reward) pairs a module defines a
# *specialised* loop with :func:`cached_loop`: a plain ``@njit(cache=True)`` function that calls
# ``run_loop_inline`` with the pair as globals (the same code, so the same bits; passed on to
# ``run_loop``, a dispatcher, the pair would become function pointers, which numba refuses to
# cache: "uses dynamic globals"). Like ``run_loop`` it takes the world's arrays as one tuple
# (cheap to dispatch: numba type-checks a tuple of arrays in C, while each function argument
# costs microseconds per call). ``PlanarWorld`` runs a pair's cached loop when one is
# registered, ``run_loop`` otherwise.
#
# Staleness: numba only checks the hash of the file that defines a cached function, yet the
# specialised loop holds the compiled code of everything it calls (this file, the controller's
# and the reward's modules, :mod:`thymio_adapt.world.raycast`, ...). :func:`cached_loop`
# therefore adds the hashes of all those files to the cache's freshness stamp: a change to any
# callee's source file makes the stored loop stale and it is compiled anew.
_LOOPS: dict = {}


def _code_names(code) -> set:
    names = set(code.co_names)
    for c in code.co_consts:
        if hasattr(c, "co_names"):
            names |= _code_names(c)
    return names


def compiled_sources(dispatcher) -> list[str]:
    """
    Return the source files of ``dispatcher`` and of every numba function it reaches, sorted.

    Reached through its globals (also as ``module.function``).
    """
    from types import ModuleType

    from numba.core.dispatcher import Dispatcher

    seen: set = set()
    files: set = set()
    todo = [dispatcher]
    while todo:
        d = todo.pop()
        if id(d) in seen:
            continue
        seen.add(id(d))
        py = d.py_func
        files.add(os.path.abspath(inspect.getfile(py)))
        names = _code_names(py.__code__)
        for name in names:
            obj = py.__globals__.get(name)
            if isinstance(obj, Dispatcher):
                todo.append(obj)
            elif isinstance(obj, ModuleType):
                attrs = (getattr(obj, n, None) for n in names)
                todo.extend(a for a in attrs if isinstance(a, Dispatcher))
    return sorted(files)


def _sources_stamp(files) -> tuple:
    return tuple((f, hashlib.sha256(Path(f).read_bytes()).hexdigest()) for f in files)


def cached_loop(ctrl, reward):
    """
    Register the decorated loop as the cached loop of its (controller, reward) pair.

    Decorator registering ``fn(cparams, cstate, rparams, n_steps, measure_from, rewards, seen_prox,
    seen_inputs, out, world_args)`` -- which must return ``run_loop_inline(ctrl, ..., keep_seen,
    out, world_args)`` with ``ctrl`` and ``reward`` as globals and ``keep_seen`` a constant -- as
    the cached loop of that pair. Compiled with ``cache=True`` and without reference counting (the
    pair must allocate nothing), its cache fresh only while every source file it reaches is
    unchanged (see above); where numba's cache internals differ from 0.68's, it is compiled
    uncached instead.
    """

    def register(fn):
        try:
            loop = njit(cache=True, error_model="numpy", _nrt=False)(fn)
            stamp_file = loop._cache._cache_file
            stamp_file._source_stamp = (
                stamp_file._source_stamp,
                _sources_stamp(compiled_sources(loop)),
            )
        except (AttributeError, OSError, RuntimeError):
            # not numba 0.68's cache, or no cache folder (read-only install): compile per process
            loop = njit(cache=False, error_model="numpy", _nrt=False)(fn)
        _LOOPS[(ctrl, reward)] = loop
        return loop

    return register


def loop_for(ctrl, reward):
    """
    Return the registered cached loop of (``ctrl``, ``reward``).

    Or None (then use ``run_loop``).
    """
    return _LOOPS.get((ctrl, reward))
