"""
Arena geometry as plain data, shared by the pybullet world and the analytic sensor.

The arena frame has its origin at the centre of the free floor, x to the east and y to the north;
heading 0 points along +x. All lengths are metres.

Seed arena (``"seed000"``)
--------------------------
The seed paper's arena is 2 m × 2.5 m with outer walls and inner walls as obstacles; its figure is
not available, so this layout is our own plausible design::

    y=+1.25 +----------------------------+
            |               |            |      north room (0.95 m deep),
            |               | stub       |      a stub wall hanging from the north wall
            |                            |
    y=+0.30 |=============    ===========|      dividing wall with a 0.30 m doorway
            |                            |      (≈ 2.5 robot widths: the narrow region)
            |                            |
    y=-0.60 |      ===============       |      free-standing wall, 0.60 m passages either side
            |                            |
    y=-1.25 +----------------------------+
          x=-1                          x=+1

Outer walls stand *outside* the 2 × 2.5 m free floor (their inner faces are the bounds) and are
extended at the corners so the box is closed. Inner walls are centred on their segment. Every
wall is ``WALL_THICKNESS`` = 2 cm thick and ``WALL_HEIGHT`` = 5 cm high, standing on z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WALL_THICKNESS = 0.02
WALL_HEIGHT = 0.05


@dataclass(frozen=True)
class Wall:
    """A straight wall: the segment (x0, y0)–(x1, y1) is its centre line in plan view."""

    x0: float
    y0: float
    x1: float
    y1: float
    thickness: float = WALL_THICKNESS
    height: float = WALL_HEIGHT

    @property
    def length(self) -> float:
        return math.hypot(self.x1 - self.x0, self.y1 - self.y0)

    def box(self) -> tuple[float, float, float, float, float]:
        """(cx, cy, half_length, half_thickness, yaw): the wall as an oriented box in plan view."""
        cx = 0.5 * (self.x0 + self.x1)
        cy = 0.5 * (self.y0 + self.y1)
        yaw = math.atan2(self.y1 - self.y0, self.x1 - self.x0)
        return cx, cy, 0.5 * self.length, 0.5 * self.thickness, yaw


@dataclass(frozen=True)
class Arena:
    name: str
    #: free floor: (x_min, x_max, y_min, y_max)
    bounds: tuple[float, float, float, float]
    walls: tuple[Wall, ...]

    @property
    def size(self) -> tuple[float, float]:
        x0, x1, y0, y1 = self.bounds
        return x1 - x0, y1 - y0

    def wall_boxes(self) -> np.ndarray:
        """
        (n_walls, 6) float64 rows ``cx, cy, cos(yaw), sin(yaw), half_length, half_thickness``.

        The layout the numba ray caster takes.
        """
        rows = []
        for w in self.walls:
            cx, cy, hl, ht, yaw = w.box()
            rows.append((cx, cy, math.cos(yaw), math.sin(yaw), hl, ht))
        return np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(-1, 6))

    def distance_to_walls(self, x: float, y: float) -> float:
        """Plan-view distance from (x, y) to the nearest wall surface (0 inside a wall)."""
        return float(np.min(_point_box_distance(np.array([x, y]), self.wall_boxes())))

    def inside(self, x: float, y: float) -> bool:
        x0, x1, y0, y1 = self.bounds
        return x0 <= x <= x1 and y0 <= y <= y1

    def sample_start_poses(
        self,
        n: int,
        rng: np.random.Generator,
        body_radius: float,
        body_offset: float = 0.0,
        clearance: float = 0.03,
        max_tries: int = 100_000,
    ) -> np.ndarray:
        """
        (n, 3) random poses x, y, heading whose bodies are clear of walls and of each other.

        A robot's body is a disc of ``body_radius`` centred ``body_offset`` ahead of its pose
        point. Each disc keeps ``clearance`` from every wall and ``2·clearance`` from every other
        disc. Only ``rng`` is used (uniform draws, rejection sampling), so the same generator state
        gives the same poses. Raises RuntimeError when the robots do not fit.
        """
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        boxes = self.wall_boxes()
        x0, x1, y0, y1 = self.bounds
        margin = body_radius + clearance
        poses = np.zeros((n, 3))
        centres = np.zeros((n, 2))
        placed = 0
        tries = 0
        while placed < n:
            tries += 1
            if tries > max_tries:
                raise RuntimeError(
                    f"could not place {n} robots in arena {self.name!r} (placed {placed})"
                )
            cx, cy = rng.uniform((x0 + margin, y0 + margin), (x1 - margin, y1 - margin))
            theta = rng.uniform(-math.pi, math.pi)
            if np.min(_point_box_distance(np.array([cx, cy]), boxes)) < margin:
                continue
            if (
                placed
                and np.min(np.hypot(centres[:placed, 0] - cx, centres[:placed, 1] - cy))
                < 2 * margin
            ):
                continue
            centres[placed] = cx, cy
            poses[placed] = (
                cx - body_offset * math.cos(theta),
                cy - body_offset * math.sin(theta),
                theta,
            )
            placed += 1
        return poses


def _point_box_distance(p: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Distance from point p (2,) to each oriented box row (see :meth:`Arena.wall_boxes`)."""
    dx = p[0] - boxes[:, 0]
    dy = p[1] - boxes[:, 1]
    c, s = boxes[:, 2], boxes[:, 3]
    lx = np.abs(c * dx + s * dy) - boxes[:, 4]
    ly = np.abs(-s * dx + c * dy) - boxes[:, 5]
    return np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))


def _outer_walls(x0: float, x1: float, y0: float, y1: float, t: float) -> list[Wall]:
    h = t / 2
    return [
        Wall(x0 - t, y0 - h, x1 + t, y0 - h, t),  # south
        Wall(x0 - t, y1 + h, x1 + t, y1 + h, t),  # north
        Wall(x0 - h, y0, x0 - h, y1, t),  # west
        Wall(x1 + h, y0, x1 + h, y1, t),  # east
    ]


def seed000_arena() -> Arena:
    """Return the 2 m × 2.5 m seed arena (layout in the module docstring)."""
    x0, x1, y0, y1 = -1.0, 1.0, -1.25, 1.25
    t = WALL_THICKNESS
    walls = _outer_walls(x0, x1, y0, y1, t) + [
        Wall(x0, 0.30, -0.15, 0.30),  # dividing wall, west part
        Wall(0.15, 0.30, x1, 0.30),  # dividing wall, east part (0.30 m doorway between)
        Wall(-0.40, -0.60, 0.40, -0.60),  # free-standing wall in the south room
        Wall(0.40, y1, 0.40, 0.85),  # stub hanging from the north wall
    ]
    return Arena("seed000", (x0, x1, y0, y1), tuple(walls))


def open_arena(width: float = 2.0, depth: float = 2.5) -> Arena:
    """Return an empty walled box (tests and calibration)."""
    x0, x1, y0, y1 = -width / 2, width / 2, -depth / 2, depth / 2
    return Arena("open", (x0, x1, y0, y1), tuple(_outer_walls(x0, x1, y0, y1, WALL_THICKNESS)))


ARENAS = {"seed000": seed000_arena, "open": open_arena}


def make_arena(name: str) -> Arena:
    try:
        return ARENAS[name]()
    except KeyError:
        raise ValueError(f"unknown arena {name!r}; known: {', '.join(ARENAS)}") from None
