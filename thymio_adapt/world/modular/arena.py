"""
The three arenas of seed 002 as static boxes (P Sec. IV-B1, Fig. 6).

All arenas: 2 m x 2 m with border walls, start (0, 0), target and beacon at (0.75, 0.75). Escape
room: four walls around the start with openings at the corners; only the north-east one gives sight
of the beacon (see ``_room_walls``). Amphitheatre: square steps rising outwards (edges
``step_edges``, height ``step_height`` each). Escape amphitheatre: both, with the narrower gap. May
import numpy only (geometry is plain data; ``sim`` builds it in pybullet).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Box:
    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    kind: str  # "border" | "wall" | "step"


@dataclass(frozen=True)
class ArenaLayout:
    name: str
    boxes: tuple[Box, ...]
    target: tuple[float, float]
    step_edges: tuple[float, ...]
    step_height: float

    def floor_height(self, x: float, y: float) -> float:
        r = max(abs(x), abs(y))
        return self.step_height * sum(1 for e in self.step_edges if r >= e)


def _room_walls(a: float, gap: float, height: float, t: float) -> list[Box]:
    """
    Four walls around the start with an opening of ``gap`` at each corner.

    The openings at the north-west, south-east and south-west corners face west, south and west;
    only the north-east one opens both ways, so it is the only one a line of sight to the beacon
    (north-east of the room) can pass (the beacon lies beyond the north and east sides).
    """
    if not 0 < gap < a:
        raise ValueError(f"gap {gap} must lie in (0, {a}) for a room of half side {a}")
    z = height / 2
    e = t / 2  # walls run to the outer corner so closed corners are sealed

    def span_x(y, x0, x1):
        return Box(((x0 + x1) / 2, y, z), ((x1 - x0) / 2, t / 2, z), "wall")

    def span_y(x, y0, y1):
        return Box((x, (y0 + y1) / 2, z), (t / 2, (y1 - y0) / 2, z), "wall")

    return [
        span_x(a, -a - e, a - gap),  # north: closed at NW, open at NE
        span_y(a, -a - e, a - gap),  # east: closed at SE, open at NE
        span_x(-a, -a - e, a - gap),  # south: closed at SW, open at SE (facing south)
        span_y(-a, -a + gap, a - gap),  # west: open at SW and NW (facing west)
    ]


def _steps(edges, height: float, s: float) -> list[Box]:
    out = []
    for i, e in enumerate(edges):
        z = (i + 0.5) * height
        hz = height / 2
        w = (s - e) / 2
        out += [
            Box((0.0, e + w, z), (s, w, hz), "step"),
            Box((0.0, -e - w, z), (s, w, hz), "step"),
            Box((e + w, 0.0, z), (w, e, hz), "step"),
            Box((-e - w, 0.0, z), (w, e, hz), "step"),
        ]
    return out


def make_layout(name: str, g) -> ArenaLayout:
    """``g`` is a ``DlesArenaGeometry`` (or anything with its fields)."""
    s = g.size / 2
    hz = g.wall_height / 2 + (len(g.step_edges) * g.step_height if name != "escape_room" else 0.0)
    t = g.wall_thickness
    boxes = [
        Box((0.0, s + t / 2, hz), (s + t, t / 2, hz), "border"),
        Box((0.0, -s - t / 2, hz), (s + t, t / 2, hz), "border"),
        Box((s + t / 2, 0.0, hz), (t / 2, s, hz), "border"),
        Box((-s - t / 2, 0.0, hz), (t / 2, s, hz), "border"),
    ]
    edges: tuple[float, ...] = ()
    if name == "escape_room":
        boxes += _room_walls(g.room_half_size, g.escape_room_gap, g.wall_height, t)
    elif name == "amphitheatre":
        edges = tuple(g.step_edges)
    elif name == "escape_amphitheatre":
        boxes += _room_walls(g.room_half_size, g.escape_amphitheatre_gap, g.wall_height, t)
        edges = tuple(g.step_edges)
    else:
        raise ValueError(
            f"unknown arena {name!r}; allowed: escape_room, amphitheatre, escape_amphitheatre"
        )
    boxes += _steps(edges, g.step_height, s)
    return ArenaLayout(name, tuple(boxes), (g.target_x, g.target_y), edges, g.step_height)
