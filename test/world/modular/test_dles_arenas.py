"""Arenas of seed 002 as the original scene and the paper: a straight driver cannot solve them."""

import math

import numpy as np
import pytest

from thymio_adapt.robots.modular import CASTER, WHEEL, Body, MorphologyParams, Organ
from thymio_adapt.robots.modular.decode import repair_skeleton
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.world.modular.arena import make_layout
from thymio_adapt.world.modular.mujoco_sim import make_sim
from thymio_adapt.world.modular.sim import REASON_OVERLAPS_ARENA, ConstantController, DlesWorld

P = MorphologyParams()
S = P.voxel_size


def cart():
    """Build two wheels left and right, casters front and back: drives straight along +x."""
    vox, _ = repair_skeleton(np.zeros((P.n,) * 3, bool), P)
    r = 3 * S + S / 2
    organs = (
        Organ(WHEEL, (0.0, r, S / 2), (0.0, 1.0, 0.0), 0.0),
        Organ(WHEEL, (0.0, -r, S / 2), (0.0, -1.0, 0.0), 0.0),
        Organ(CASTER, (r, 0.0, S / 2), (1.0, 0.0, 0.0), 0.0),
        Organ(CASTER, (-r, 0.0, S / 2), (-1.0, 0.0, 0.0), 0.0),
    )
    return Body(vox, organs, P)


def drive(arena, heading, trajectory=None, **kw):
    """Drive the cart straight at full speed for the full 30 s, in seed 002's default engine."""
    cfg = dles_config(arena=arena if arena != "open" else "escape_room", **kw)
    with make_sim(cfg, arena) as w:
        w.load_body(cart(), start_yaw=heading)
        return w.evaluate(ConstantController([1.0, 1.0]), trajectory=trajectory)


@pytest.fixture(scope="module")
def open_diagonal():
    return drive("open", math.pi / 4)


def test_straight_diagonal_driver_reaches_the_target_in_the_open(open_diagonal):
    assert open_diagonal.reached and open_diagonal.fitness > 0.9


@pytest.mark.parametrize("arena", ["amphitheatre", "escape_amphitheatre"])
def test_straight_diagonal_driver_cannot_climb_the_steps(arena, open_diagonal):
    r = drive(arena, math.pi / 4)
    assert not r.reached
    assert r.fitness < open_diagonal.fitness - 0.3
    # stopped at the first step, not by the room's walls
    edge = dles_config().arenas.step_edges[0]
    assert max(abs(v) for v in r.final_xy) < edge


def test_steps_are_the_obstacle_lower_ones_are_climbed():
    assert drive("amphitheatre", math.pi / 4, arenas={"step_height": 0.02}).reached


@pytest.mark.parametrize("heading", [0.0, math.pi / 8, math.pi / 2, math.pi, -math.pi / 2])
def test_escape_room_walls_stop_straight_drivers_off_the_corner_opening(heading, open_diagonal):
    a = dles_config().arenas.room_half_size
    assert max(abs(v) for v in drive("open", heading).final_xy) > 0.8  # free: it crosses
    path = []
    result = drive("escape_room", heading, trajectory=path)
    # stopped by a wall: still inside the room 5 s on (the open cart has gone 1.7 m by then);
    # pressed on, MuJoCo's cart turns and slides along the wall to a corner opening
    assert all(max(abs(x), abs(y)) < a for t, x, y, _ in path if t <= 5.0)
    assert not result.reached and result.fitness < open_diagonal.fitness - 0.3


def test_room_walls_are_the_decoded_scene():
    """AREF escape_room.ttt: 0.25 m New_wall segments at +-0.475, pinwheel of 0.5 m walls."""
    g = dles_config().arenas
    walls = [b for b in make_layout("escape_room", g).boxes if b.kind == "wall"]
    spans = set()
    for b in walls:
        (cx, cy, cz), (hx, hy, hz) = b.centre, b.half
        assert cz - hz == pytest.approx(0.0) and 2 * hz == pytest.approx(0.15)
        if hx > hy:
            spans.add(("y", round(cy, 3), round(cx - hx, 3), round(cx + hx, 3)))
        else:
            spans.add(("x", round(cx, 3), round(cy - hy, 3), round(cy + hy, 3)))
    assert spans == {
        ("y", 0.475, -0.225, 0.275),  # north: New_wall_37 (x -0.1) + New_wall_38 (x 0.15)
        ("x", 0.475, -0.275, 0.225),  # east: New_wall_32 (y -0.15) + New_wall_33 (y 0.1)
        ("y", -0.475, -0.275, 0.225),  # south: New_wall_34 (x -0.15) + New_wall_35 (x 0.1)
        ("x", -0.475, -0.225, 0.275),  # west: New_wall_31 (y -0.1) + New_wall_40 (y 0.15)
    }
    narrow = [b for b in make_layout("escape_amphitheatre", g).boxes if b.kind == "wall"]
    assert sum(max(b.half[:2]) for b in narrow) > sum(max(b.half[:2]) for b in walls)


def test_a_body_spawned_inside_a_wall_is_rejected():
    cfg = dles_config(arena="escape_room")
    a = cfg.arenas.room_half_size
    with DlesWorld("escape_room", cfg) as w:
        w.load_body(cart())
        assert w.reason == "ok" and w.spawn_overlap == 0.0
        w.load_body(cart(), start_xy=(a - 0.03, 0.0))  # the front caster inside the east wall
        assert w.reason == REASON_OVERLAPS_ARENA and w.spawn_overlap > 0.005
        r = w.evaluate(ConstantController([1.0, 1.0]))
        assert r.fitness == 0.0 and r.reason == REASON_OVERLAPS_ARENA and r.sim_time == 0.0
        w.load_body(cart())
        assert w.evaluate(ConstantController([0.0, 0.0]), max_time=0.1).reason == "ok"
