"""
Arenas of the planar world beyond :mod:`thymio_adapt.world.arena`.

Seed 001's foraging square, and the test that lets the kernel treat a plain walled box
analytically.

May import numpy and :mod:`thymio_adapt.world.arena`.
"""

from __future__ import annotations

import numpy as np

from thymio_adapt.world.arena import Arena, Wall, make_arena

#: Seed 001 arena side [m]: JBotSim/src/simulation/environment/Environment.java, ``width`` and
#: ``height`` default 4 (EvolutionAutomator/forage.conf sets neither).
FORAGE_WIDTH = 4.0
#: Wall thickness [m]: RoundForageEnvironment.java ``wallThickness = 0.1`` (walls stand outside the
#: free floor, centred half a thickness beyond it).
FORAGE_WALL_THICKNESS = 0.1


def forage_arena(
    width: float = FORAGE_WIDTH, wall_thickness: float = FORAGE_WALL_THICKNESS
) -> Arena:
    """
    Seed 001's empty square arena.

    Free floor ``width`` × ``width`` centred on the origin (the nest).
    """
    if not (width > 0 and wall_thickness > 0):
        raise ValueError(f"width and wall_thickness must be > 0, got {width}, {wall_thickness}")
    h = width / 2
    t = wall_thickness
    walls = (
        Wall(-h - t, -h - t / 2, h + t, -h - t / 2, t),
        Wall(-h - t, h + t / 2, h + t, h + t / 2, t),
        Wall(-h - t / 2, -h, -h - t / 2, h, t),
        Wall(h + t / 2, -h, h + t / 2, h, t),
    )
    return Arena("forage", (-h, h, -h, h), walls)


def planar_arena(name: str) -> Arena:
    """
    Arena by name.

    ``forage`` (seed 001) or any of :func:`thymio_adapt.world.arena.make_arena`.
    """
    if name == "forage":
        return forage_arena()
    return make_arena(name)


def is_plain_box(arena: Arena) -> bool:
    """
    Tell whether the floor is just ``arena.bounds`` closed by walls.

    True when the free floor is exactly ``arena.bounds`` closed by walls and nothing else stands
    inside: then a ray's wall distance is its exit distance from the bounds rectangle.
    """
    boxes = arena.wall_boxes()
    if boxes.shape[0] == 0:
        return False
    x0, x1, y0, y1 = arena.bounds
    tol = 1e-9
    for cx, cy, c, s, hl, ht in boxes:
        if not (abs(s) < 1e-12 or abs(c) < 1e-12):
            return False
        hx, hy = (hl, ht) if abs(s) < 1e-12 else (ht, hl)
        # the wall's rectangle must not reach into the open floor
        if cx + hx > x0 + tol and cx - hx < x1 - tol and cy + hy > y0 + tol and cy - hy < y1 - tol:
            return False
    # every point just outside the floor (corners included) must lie inside some wall
    eps = 1e-6
    xs = np.linspace(x0 - eps, x1 + eps, 101)
    ys = np.linspace(y0 - eps, y1 + eps, 101)
    pts = np.concatenate(
        [
            np.stack((xs, np.full_like(xs, y0 - eps)), 1),
            np.stack((xs, np.full_like(xs, y1 + eps)), 1),
            np.stack((np.full_like(ys, x0 - eps), ys), 1),
            np.stack((np.full_like(ys, x1 + eps), ys), 1),
        ]
    )
    for px, py in pts:
        dx = px - boxes[:, 0]
        dy = py - boxes[:, 1]
        lx = np.abs(boxes[:, 2] * dx + boxes[:, 3] * dy) - boxes[:, 4]
        ly = np.abs(-boxes[:, 3] * dx + boxes[:, 2] * dy) - boxes[:, 5]
        if not np.any((lx <= tol) & (ly <= tol)):
            return False
    return True


def wall_distance(arena: Arena, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest wall surface (0 inside a wall), vectorised."""
    b = arena.wall_boxes()
    dx = x[:, None] - b[None, :, 0]
    dy = y[:, None] - b[None, :, 1]
    lx = np.abs(b[:, 2] * dx + b[:, 3] * dy) - b[:, 4]
    ly = np.abs(-b[:, 3] * dx + b[:, 2] * dy) - b[:, 5]
    return np.min(np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0)), axis=1)
