"""pybullet world of seed 002: driving, walls, steps, sensors, arenas."""

import numpy as np
import pytest

from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.robots.modular import CASTER, SENSOR, WHEEL, Body, MorphologyParams, Organ
from thymio_adapt.robots.modular.decode import repair_skeleton
from thymio_adapt.world.modular.arena import make_layout
from thymio_adapt.world.modular.sim import ConstantController, DlesWorld

P = MorphologyParams()
S = P.voxel_size


def cart(sensor_front=False):
    """
    Build a body: base ring, wheels left and right.

    Casters front and back (+ a front sensor).
    """
    vox, _ = repair_skeleton(np.zeros((P.n,) * 3, bool), P)
    r = 3 * S + S / 2
    organs = [
        Organ(WHEEL, (0.0, r, S / 2), (0.0, 1.0, 0.0), 0.0),
        Organ(WHEEL, (0.0, -r, S / 2), (0.0, -1.0, 0.0), 0.0),
        Organ(CASTER, (r, 0.0, S / 2), (1.0, 0.0, 0.0), 0.0),
        Organ(CASTER, (-r, 0.0, S / 2), (-1.0, 0.0, 0.0), 0.0),
    ]
    if sensor_front:
        organs.append(Organ(SENSOR, (r, 2 * S, S / 2), (1.0, 0.0, 0.0), 0.0))
    return Body(vox, tuple(organs), P)


def world(arena, **physics):
    return DlesWorld(arena, dles_config(arena=arena, physics=physics))


def test_equal_wheel_commands_drive_straight():
    with world("amphitheatre") as w:
        w.load_body(cart())
        traj = []
        r = w.evaluate(ConstantController([1.0, 1.0]), max_time=1.0, trajectory=traj)
        x, y = r.final_xy
        assert x > 0.2 and abs(y) < 0.1 * x
        back = w.evaluate(ConstantController([-1.0, -1.0]), max_time=1.0)
        assert back.final_xy[0] < -0.2
        turn = w.evaluate(ConstantController([1.0, -1.0]), max_time=1.0)
        assert np.hypot(*turn.final_xy) < 0.05  # opposite commands turn on the spot


def test_walls_stop_the_robot():
    with world("escape_room") as w:
        w.load_body(cart())
        r = w.evaluate(ConstantController([1.0, 1.0]), max_time=6.0)
        half = dles_config().arenas.room_half_size
        assert 0.2 < r.final_xy[0] < half  # pushed against the east wall, not through it


def test_robot_rests_on_a_step_and_does_not_fall_through():
    with world("amphitheatre") as w:
        layout = w.layout
        start = (0.8, 0.0)
        floor = layout.floor_height(*start)
        assert floor == pytest.approx(3 * w.cfg.arenas.step_height)
        w.load_body(cart(), start_xy=start)
        w.evaluate(ConstantController([0.0, 0.0]), max_time=2.0)
        assert w.position()[2] > floor


def test_sensor_sees_walls_and_beacon():
    with world("escape_room") as w:
        w.load_body(cart(sensor_front=True))
        dist, beacon = w.sense()
        assert 0.0 < dist < 1.0  # the east wall is ~0.33 m ahead, inside the 1 m ray
        assert beacon == 0.0  # the beacon is behind the room's wall
    with world("amphitheatre") as w:
        w.load_body(cart(sensor_front=True), start_yaw=np.pi / 4)
        dist, beacon = w.sense()
        assert beacon == 1.0  # facing the beacon, nothing in between


def test_target_reached_stops_early():
    with world("amphitheatre") as w:
        w.load_body(cart(), start_xy=(0.72, 0.72))
        r = w.evaluate(ConstantController([0.0, 0.0]), max_time=5.0)
        assert r.reached and r.sim_time < 0.2 and r.fitness > 0.9


def test_arena_layouts():
    g = dles_config().arenas
    room = make_layout("escape_room", g)
    amph = make_layout("amphitheatre", g)
    both = make_layout("escape_amphitheatre", g)
    assert sum(b.kind == "wall" for b in room.boxes) == 4 and not any(
        b.kind == "step" for b in room.boxes
    )
    assert sum(b.kind == "step" for b in amph.boxes) == 4 * len(g.step_edges)
    walls = [b for b in both.boxes if b.kind == "wall"]
    # narrower gaps in the escape amphitheatre: its walls are longer
    assert sum(max(b.half[:2]) for b in walls) > sum(
        max(b.half[:2]) for b in room.boxes if b.kind == "wall"
    )
    assert (
        amph.floor_height(0.75, 0.75) == pytest.approx(3 * g.step_height)
        and amph.floor_height(0, 0) == 0
    )


@pytest.mark.parametrize("arena", ["escape_room", "escape_amphitheatre"])
def test_the_beacon_is_seen_through_the_openings_mostly_the_north_east_one(arena):
    import pybullet as pb

    with world(arena) as w:
        a = w.cfg.arenas.room_half_size
        walls = [b for b in w.layout.boxes if b.kind == "wall"]
        pts = [
            (x, y, 0.05)
            for x in np.linspace(-a + 0.05, a - 0.05, 9)
            for y in np.linspace(-a + 0.05, a - 0.05, 9)
        ]
        hits = pb.rayTestBatch(pts, [tuple(w.beacon)] * len(pts), physicsClientId=w.client)
        visible = [p for p, h in zip(pts, hits) if h[0] < 0]
        assert 0 < len(visible) < len(pts)  # the walls hide the beacon from part of the room
        north_east = 0
        for x, y, _ in visible:
            # where the line of sight leaves the room: never through a wall, so in an opening
            bx, by = w.beacon[:2]
            t = min((a - x) / (bx - x), (a - y) / (by - y))
            qx, qy = x + t * (bx - x), y + t * (by - y)
            for b in walls:
                (cx, cy, _), (hx, hy, _) = b.centre, b.half
                assert not (abs(qx - cx) < hx - 1e-6 and abs(qy - cy) < hy - 1e-6)
            north_east += qx > 0 and qy > 0
        assert north_east >= 0.9 * len(visible)  # P: only one gap gives sight of the beacon


def test_a_body_without_actuators_scores_zero_without_simulation():
    from thymio_adapt.world.modular.evaluator import BodyEvaluator

    empty = {"nodes": [[k, -1.0, 1.0, "nn2_linear", "sum"] for k in range(6)], "connections": []}
    ev = BodyEvaluator(dles_config(), empty)
    assert ev.body.n_voxels == 24 and ev.descriptor == (0, 0, 0, 0)  # repaired to the base ring
    assert ev.reason == "no_actuators"
    assert ev.evaluate({"nodes": [[0, 0.0, 1.0, "nn2_linear", "sum"]], "connections": []}) == 0.0
    assert ev._world is None
    ev.close()


def test_decoded_random_bodies_simulate():
    import random

    import neat

    from thymio_adapt.studies.seed002.genome import dual_to_dict, outer_config
    from thymio_adapt.world.modular.evaluator import BodyEvaluator

    random.seed(4)
    c = dles_config(arena="escape_amphitheatre", physics={"evaluation_time": 1.0})
    pop = neat.Population(outer_config(c.neat, 8))
    moved = 0
    for g in pop.population.values():
        d = dual_to_dict(g)
        ev = BodyEvaluator(c, d["body"])
        f = ev.evaluate(d["brain"])
        assert 0.0 <= f <= 1.0
        if ev._world is not None:
            moved += 1
            assert abs(ev._world.position()[2]) < 1.0  # nothing exploded or fell through the floor
        ev.close()
    assert moved > 0


def chained_legs():
    """Build two legs of two joints each on opposite faces (restoreState alone was not enough)."""
    from thymio_adapt.robots.modular import JOINT
    from thymio_adapt.robots.modular.geometry import cuboid_faces

    vox, _ = repair_skeleton(np.zeros((P.n,) * 3, bool), P)
    r = 3 * S + S / 2
    organs = []
    for normal in ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)):
        first = Organ(JOINT, (normal[0] * r, 0.0, S / 2), normal, 0.0)
        face, nrm = cuboid_faces(first, P)[0]
        organs += [first, Organ(JOINT, tuple(face), tuple(nrm), 0.0, parent=len(organs), depth=1)]
    return Body(vox, tuple(organs), P)


class Waves:
    """Commands from a step counter (Python-side state that ``reset`` clears)."""

    def __init__(self, rate, n):
        self.rate, self.n = rate, n
        self.reset()

    def reset(self):
        self.k = 0

    def step(self, sensors):
        self.k += 1
        return np.sin(self.k * 0.1 * self.rate + np.arange(self.n))


@pytest.mark.parametrize("joint_control", ["oscillatory", "position"])
def test_an_evaluation_does_not_depend_on_what_ran_before_in_the_world(joint_control):
    cfg = dles_config(arena="escape_room", motors={"joint_control": joint_control})
    with DlesWorld("escape_room", cfg) as fresh:
        fresh.load_body(chained_legs())
        a_fresh = fresh.evaluate(Waves(1.0, 4), max_time=3.0)
    with DlesWorld("escape_room", cfg) as w:
        w.load_body(chained_legs())
        a = Waves(1.0, 4)
        first = w.evaluate(a, max_time=3.0)
        other = w.evaluate(Waves(2.3, 4), max_time=3.0)
        again = w.evaluate(a, max_time=3.0)  # the same object: its reset() is called
    assert other.final_xy != first.final_xy  # B really did something else
    assert first == again == a_fresh  # bit-identical, also to a new world


def test_the_evaluator_reports_the_worlds_rejection_before_evaluating(monkeypatch):
    import thymio_adapt.world.modular.sim as sim_mod
    from thymio_adapt.world.modular import evaluator as ev_mod

    loaded = []

    class Rejecting(DlesWorld):

        def load_body(self, body, **kw):
            super().load_body(body, **kw)
            loaded.append(body)
            self.reason = "overlaps_arena"

    monkeypatch.setattr(ev_mod, "decode_genome_body", lambda cfg, genome: cart())
    monkeypatch.setattr(sim_mod, "DlesWorld", Rejecting)
    ev = ev_mod.BodyEvaluator(dles_config(physics={"backend": "pybullet"}), {})
    try:
        assert loaded and ev.reason == "overlaps_arena"  # read before any evaluation
        brain = {"nodes": [[0, 0.0, 1.0, "nn2_linear", "sum"]], "connections": []}
        assert ev.evaluate(brain) == 0.0
    finally:
        ev.close()
