"""
The planar kernel's motion: differential-drive wheels and kinematic collisions.

Wheels: commanded speeds (robot units), optional multiplicative noise (1 + sd·N), clipped to
± max, then the *exact* differential-drive arc over the control period (or JBotEvolver's Euler
step), in substeps so that no robot moves more than half its radius at once in the "slide"
collision mode. Collisions: "slide" pushes the body disc out of walls along the contact normal
and pushes overlapping robots of the same arena apart (half each); "revert" (JBotEvolver's
``SimpleCollisionManager``) puts a robot that touches a wall back at its previous position, its
heading unchanged.

May import numba and :mod:`.kernel_layout`.
"""

import math

from thymio_adapt.world.planar.kernel_layout import (
    _hot,
    _inl,
    COLLISION_REVERT,
    IS_NPOS,
    MP_AXIS,
    MP_MAXU,
    MP_OFFSET,
    MP_RADIUS,
    MP_UPM,
    MP_WHEEL_NOISE,
    WP_BOX,
    WP_COLLISION,
    WP_DT,
    WP_EULER,
    WP_X0,
    WP_X1,
    WP_Y0,
    WP_Y1,
)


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
