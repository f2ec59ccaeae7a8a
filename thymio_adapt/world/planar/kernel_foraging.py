"""
The planar kernel's foraging: deliveries, pick-ups, pushed pucks and puck respawns (seed 001).

A carried puck is delivered when its robot's centre is inside the nest and respawns at once at a
random place; then a robot carrying nothing picks the nearest free puck whose centre is within
``pick`` of its rim; free pucks a robot runs into are pushed aside. Respawn places come from the
uniform pool.

May import numba and :mod:`.kernel_layout`.
"""

import math

from thymio_adapt.world.planar.kernel_layout import (
    _hot,
    EV_DELIVERED,
    EV_DELIVERED_TOTAL,
    EV_PICKED,
    EV_PICKED_TOTAL,
    FP_NEST_R,
    FP_NEST_X,
    FP_NEST_Y,
    FP_PICK,
    FP_PUCK_R,
    FP_PUSH,
    FP_RMAX,
    FP_RMIN,
    IS_UPOS,
    MP_RADIUS,
    WP_X0,
    WP_X1,
    WP_Y0,
    WP_Y1,
)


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


@_hot
def delivered_reward(i, cmd, prox, inputs, ev, rparams):
    """
    Pucks robot i delivered in the step (seed 001's fitness), a ``run_loop`` reward.

    The same value as :func:`thymio_adapt.world.planar.controllers.delivered_reward`, without
    reference counting.
    """
    return ev[i, EV_DELIVERED]
