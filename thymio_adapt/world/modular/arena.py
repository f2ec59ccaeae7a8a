"""
The three arenas of seed 002 as static boxes (P Sec. IV-B1, Fig. 6).

All arenas: 2 m x 2 m inside 0.15 m border walls, start (0, 0), target and beacon at
(0.75, 0.75). Escape room as AREFramework's ``simulation/models/scenes/escape_room.ttt`` (the
binary scene decoded: its eight ``New_wall_*`` objects, 0.25 m x 0.15 m plates centred on
x, y = +-0.475): four walls around the start, each 0.5 m long and shifted 0.025 m along its side,
so every corner is open on both sides, by ``gap`` on one side and ``gap + 2 shift`` on the other
(a pinwheel; 0.20 m / 0.25 m in the scene). The north-east opening faces the beacon; the others
face away from it (see ``_room_walls``). Amphitheatre: square steps rising outwards (edges
``step_edges``, height ``step_height`` each; no original scene exists). Escape amphitheatre: both,
with narrower openings. ``open``: the border only (a sanity reference, not a seed-002 arena).
May import numpy only (geometry is plain data; ``sim`` builds it in pybullet).
"""

from __future__ import annotations

from dataclasses import dataclass

ARENA_NAMES = ("escape_room", "amphitheatre", "escape_amphitheatre", "open")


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


def _room_walls(a: float, gap: float, shift: float, height: float, t: float) -> list[Box]:
    """
    Four walls on the square of half side ``a``, each leaving ``gap`` and ``gap + 2 shift``.

    AREF escape_room.ttt (New_wall_31..40, 0.25 m segments, two per side): north x in
    [-0.225, 0.275], east y in [-0.275, 0.225], south x in [-0.275, 0.225], west y in
    [-0.225, 0.275] at a = 0.475, i.e. each side shifted by ``shift`` = 0.025 m, rotating
    clockwise. Every corner opens to both sides; the north-east one faces the beacon.
    """
    half_len = a - gap - shift
    if half_len <= 0 or shift < 0:
        raise ValueError(
            f"gap {gap} + shift {shift} must be smaller than the room's half side {a}"
        )
    z = height / 2

    def along_x(y, xc):
        return Box((xc, y, z), (half_len, t / 2, z), "wall")

    def along_y(x, yc):
        return Box((x, yc, z), (t / 2, half_len, z), "wall")

    return [
        along_x(a, shift),  # north: NE side open by gap, NW by gap + 2 shift
        along_y(a, -shift),  # east: NE side open by gap + 2 shift, SE by gap
        along_x(-a, -shift),  # south: SE side open by gap + 2 shift, SW by gap
        along_y(-a, shift),  # west: SW side open by gap + 2 shift, NW by gap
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
    if name not in ARENA_NAMES:
        raise ValueError(f"unknown arena {name!r}; allowed: {', '.join(ARENA_NAMES)}")
    s = g.size / 2
    stepped = name in ("amphitheatre", "escape_amphitheatre")
    edges: tuple[float, ...] = tuple(g.step_edges) if stepped else ()
    hz = g.wall_height / 2 + len(edges) * g.step_height / 2
    t = g.wall_thickness
    boxes = [
        Box((0.0, s + t / 2, hz), (s + t, t / 2, hz), "border"),
        Box((0.0, -s - t / 2, hz), (s + t, t / 2, hz), "border"),
        Box((s + t / 2, 0.0, hz), (t / 2, s, hz), "border"),
        Box((-s - t / 2, 0.0, hz), (t / 2, s, hz), "border"),
    ]
    if name == "escape_room":
        gap = g.escape_room_gap
    elif name == "escape_amphitheatre":
        gap = g.escape_amphitheatre_gap
    else:
        gap = None
    if gap is not None:
        boxes += _room_walls(g.room_half_size, gap, g.room_wall_shift, g.wall_height, t)
    boxes += _steps(edges, g.step_height, s)
    return ArenaLayout(name, tuple(boxes), (g.target_x, g.target_y), edges, g.step_height)
