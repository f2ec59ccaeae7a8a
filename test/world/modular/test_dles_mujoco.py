"""MuJoCo world of seed 002: the same body and arena as pybullet's, cross-validated against it."""

import mujoco
import numpy as np
import pytest

from thymio_adapt.robots.modular import JOINT, Body, Organ
from thymio_adapt.robots.modular.urdf import build_model, link_inertial
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.world.modular.mujoco_sim import MujocoWorld, make_sim
from thymio_adapt.world.modular.sim import ConstantController, DlesWorld

from test_dles_world import P, S, cart

R = 3 * S + S / 2
DISTANCE_TOLERANCE = 0.15  # relative: MuJoCo's soft contacts against Bullet's (measured 5-8 %)


def leg_cart():
    """Cart with one leg joint at the back (hinge horizontal: the leg swings up and down)."""
    c = cart()
    leg = Organ(JOINT, (-R, 2 * S, S / 2), (-1.0, 0.0, 0.0), 0.0)
    return Body(c.voxels, c.organs + (leg,), P)


POSITION = {"joint_control": "position"}  # the leg's command is its target angle


#: the step MuJoCo's leg servo was matched to pybullet's at (``mujoco_sim.POSITION_GAIN``):
#: pybullet's POSITION_CONTROL tracks its target more tightly as its step shrinks (gain 0.1 per
#: step), MuJoCo's servo does not; on the one-leg body the two legs differ by at most 0.07 rad at
#: 4 x 10, 0.30 at 12 x 50 and 0.35 at 24 x 100 (docs/seed002.md)
CALIBRATION = {"substeps": 4, "solver_iterations": 10}


def both(arena="amphitheatre", motors=None, **physics):
    cfg = dles_config(arena=arena, physics={**CALIBRATION, **physics}, motors=motors or {})
    return DlesWorld(arena, cfg), MujocoWorld(arena, cfg)


class Periodic:
    """Square wave on the last output (a leg), wheels still: a stateful controller."""

    def __init__(self, n_out, period_steps):
        self.n, self.period = n_out, period_steps
        self.reset()

    def reset(self):
        self.k = 0

    def step(self, sensors):
        out = np.zeros(self.n)
        out[-1] = 1.0 if (self.k // self.period) % 2 == 0 else -1.0
        self.k += 1
        return out


def test_model_has_the_bodys_shapes_masses_and_limits():
    body = leg_cart()
    cfg = dles_config()
    with MujocoWorld("amphitheatre", cfg) as w:
        w.load_body(body)
        m = w.model
        links, joints = build_model(body)
        robot_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
        assert len(robot_geoms) == sum(len(ln.parts) for ln in links)
        assert sum(m.body_mass[1:]) == pytest.approx(sum(link_inertial(ln)[0] for ln in links))
        hinge = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "leg_4_joint")
        assert m.jnt_limited[hinge]
        assert np.allclose(m.jnt_range[hinge], [-P.joint_range, P.joint_range])
        mo = cfg.motors
        assert np.allclose(m.actuator_forcerange[:2], [-mo.wheel_torque, mo.wheel_torque])
        assert np.allclose(m.actuator_forcerange[2], [-mo.joint_torque, mo.joint_torque])
        assert np.allclose(m.actuator_ctrlrange[2], [-mo.joint_max_speed, mo.joint_max_speed])
        # casters are low-friction spheres, the rest of the robot grips; the robot's friction
        # decides its contacts (MuJoCo would take the floor's larger one otherwise)
        assert min(m.geom_priority[robot_geoms]) > max(m.geom_priority[: min(robot_geoms)])
        fr = {int(m.geom_type[g]): m.geom_friction[g][0] for g in robot_geoms}
        assert fr[mujoco.mjtGeom.mjGEOM_SPHERE] == pytest.approx(cfg.physics.caster_friction)
        assert fr[mujoco.mjtGeom.mjGEOM_CYLINDER] == pytest.approx(cfg.physics.wheel_friction)


@pytest.mark.parametrize("cmd", [(1.0, 1.0), (-1.0, -1.0), (1.0, 0.5)])
def test_cart_drives_the_same_way_in_both_backends(cmd):
    pb_world, mj_world = both()
    with pb_world, mj_world:
        ends = []
        for w in (pb_world, mj_world):
            w.load_body(cart())
            ends.append(np.asarray(w.evaluate(ConstantController(cmd), max_time=1.0).final_xy))
        a, b = ends
        assert np.linalg.norm(a) > 0.2  # it did drive
        assert np.sign(a[0]) == np.sign(b[0])
        assert abs(np.linalg.norm(a) - np.linalg.norm(b)) < DISTANCE_TOLERANCE * np.linalg.norm(a)
        heading = np.degrees(np.arctan2(a[1], a[0]) - np.arctan2(b[1], b[0]))
        assert abs((heading + 180) % 360 - 180) < 10
        if cmd[0] != cmd[1]:
            assert np.sign(a[1]) == np.sign(b[1]) != 0  # turned to the same side


def test_opposite_commands_turn_on_the_spot_in_both():
    pb_world, mj_world = both()
    with pb_world, mj_world:
        for w in (pb_world, mj_world):
            w.load_body(cart(sensor_front=True))
            w.evaluate(ConstantController([1.0, -1.0]), max_time=1.0)
            assert np.hypot(*w.position()[:2]) < 0.05
        # both turned clockwise (right wheel backwards): the sensor now looks to -y
        for w in (pb_world, mj_world):
            w.evaluate(ConstantController([1.0, -1.0]), max_time=0.5)
        mj_dir = mj_world.data.site_xmat[mj_world.sensor_sites[0]].reshape(3, 3)[:, 0]
        import pybullet as pb

        q = pb.getBasePositionAndOrientation(pb_world.robot, physicsClientId=pb_world.client)[1]
        pb_dir = np.asarray(pb.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 0]
        assert np.sign(np.cross([1, 0, 0], mj_dir)[2]) == np.sign(np.cross([1, 0, 0], pb_dir)[2])


@pytest.mark.parametrize("yaw, reached", [(np.pi / 4, True), (-3 * np.pi / 4, False)])
def test_target_reached_in_both_or_neither(yaw, reached):
    pb_world, mj_world = both("escape_room")
    with pb_world, mj_world:
        results = []
        for w in (pb_world, mj_world):
            w.load_body(cart(), start_yaw=yaw, start_xy=(0.5, 0.5))
            results.append(w.evaluate(ConstantController([1.0, 1.0]), max_time=2.0))
        assert [r.reached for r in results] == [reached, reached]
        if reached:
            assert all(r.sim_time < 1.9 and r.fitness > 0.85 for r in results)
        else:
            assert all(r.fitness < 0.5 for r in results)


@pytest.mark.parametrize("cmd", [1.0, -1.0, 0.3])
def test_leg_joint_goes_where_pybullets_goes(cmd):
    import pybullet as pb

    pb_world, mj_world = both(motors=POSITION)
    with pb_world, mj_world:
        body = leg_cart()
        for w in (pb_world, mj_world):
            w.load_body(body)
            z0 = w.position()[2]
            w.evaluate(ConstantController([0.0, 0.0, cmd]), max_time=2.0)
            w.dz = w.position()[2] - z0
        q_pb = pb.getJointState(pb_world.robot, pb_world.leg_joints[0],
                                physicsClientId=pb_world.client)[0]
        q_mj = float(mj_world.data.qpos[mj_world.leg_qpos[0]])
        target = cmd * dles_config().motors.joint_range
        assert abs(q_mj - target) < 0.05  # the servo reaches its command
        assert abs(q_pb - q_mj) < 0.3
        # the leg pushing down (+) lifts the back in both; swinging up (-) leaves the body be
        assert (pb_world.dz > 0.004) == (mj_world.dz > 0.004) == (cmd == 1.0)


@pytest.mark.parametrize("limit", [6.0, 3.0])
def test_leg_speed_limit_is_respected_and_reached(limit):
    cfg = dles_config(arena="amphitheatre", motors={"joint_max_speed": limit, **POSITION})
    with MujocoWorld("amphitheatre", cfg) as w:
        w.load_body(leg_cart())
        speeds = []
        w.evaluate(Periodic(3, 10), max_time=3.0,
                   monitor=lambda world, d: speeds.append(abs(world.leg_speeds(d)[0])))
        assert max(speeds) <= 1.05 * limit
        assert max(speeds) > 0.8 * limit  # the limit, not the torque, bounds the motion


@pytest.mark.parametrize("joint_control", ["oscillatory", "position"])
def test_evaluations_are_deterministic_and_independent(joint_control):
    cfg = dles_config(arena="escape_amphitheatre", motors={"joint_control": joint_control})
    with MujocoWorld(cfg.arena, cfg) as fresh:
        fresh.load_body(leg_cart())
        a_fresh = fresh.evaluate(Periodic(3, 7), max_time=2.0)
    with MujocoWorld(cfg.arena, cfg) as w:
        w.load_body(leg_cart())
        a = Periodic(3, 7)
        first = w.evaluate(a, max_time=2.0)
        other = w.evaluate(ConstantController([1.0, -0.3, 0.8]), max_time=2.0)  # B between
        again = w.evaluate(a, max_time=2.0)  # the same object: its reset() is called
        assert other.final_xy != first.final_xy
        assert first == again == a_fresh  # A, B, A: bit-identical, also to a new world
        together = w.evaluate_many(
            [Periodic(3, 7), ConstantController([1.0, -0.3, 0.8]), Periodic(3, 5)], max_time=2.0
        )
        assert together[0] == first
        assert together[1] == w.evaluate(ConstantController([1.0, -0.3, 0.8]), max_time=2.0)
        assert together[2] == w.evaluate(Periodic(3, 5), max_time=2.0)
        assert together[1] != together[0]


def test_sensors_read_as_pybullets():
    for arena, yaw in (("escape_room", 0.0), ("amphitheatre", np.pi / 4)):
        pb_world, mj_world = both(arena)
        with pb_world, mj_world:
            readings = []
            for w in (pb_world, mj_world):
                w.load_body(cart(sensor_front=True), start_yaw=yaw)
                readings.append(w.sense())
            assert np.allclose(readings[0], readings[1], atol=1e-3)
            assert readings[1][1] == (1.0 if arena == "amphitheatre" else 0.0)
            if arena == "escape_room":
                assert 0.0 < readings[1][0] < 1.0  # the east wall is inside the ray


def test_a_body_spawned_into_a_wall_is_not_simulated_in_either():
    pb_world, mj_world = both("escape_room")
    half = dles_config().arenas.room_half_size
    with pb_world, mj_world:
        for w in (pb_world, mj_world):
            w.load_body(cart(), start_xy=(half, 0.0))
            r = w.evaluate(ConstantController([1.0, 1.0]), max_time=1.0)
            assert r.reason == "overlaps_arena" and r.sim_time == 0.0 and r.fitness == 0.0
        mj_world.load_body(cart(), start_xy=(0.0, 0.0))
        assert mj_world.reason == "ok"


def test_make_sim_follows_the_configured_backend():
    with make_sim(dles_config()) as w:
        assert isinstance(w, MujocoWorld)  # seed 002's default
    with make_sim(dles_config(physics={"backend": "pybullet"}), arena="escape_room") as w:
        assert isinstance(w, DlesWorld) and w.layout.name == "escape_room"


def test_a_leg_swinging_into_a_wheel_stops_in_both():
    """Self-collision: a horizontal-swinging leg next to a wheel is blocked at the same angle."""
    import pybullet as pb

    c = cart()
    side_leg = Organ(JOINT, (2 * S, R, S / 2), (0.0, 1.0, 0.0), np.pi / 2)  # axis vertical
    body = Body(c.voxels, c.organs + (side_leg,), P)
    pb_world, mj_world = both(motors=POSITION)
    cfg = dles_config(arena="amphitheatre", motors=POSITION)
    with pb_world, mj_world, MujocoWorld("amphitheatre", cfg, self_collision=False) as free:
        for w in (pb_world, mj_world, free):
            w.load_body(body)
            w.evaluate(ConstantController([0.0, 0.0, 1.0]), max_time=1.0)
        angles = [
            pb.getJointState(pb_world.robot, pb_world.leg_joints[0],
                             physicsClientId=pb_world.client)[0],
            float(mj_world.data.qpos[mj_world.leg_qpos[0]]),
            float(free.data.qpos[free.leg_qpos[0]]),
        ]
        assert angles[2] == pytest.approx(P.joint_range, abs=0.02)  # nothing in the way
        assert angles[1] < 0.6 * P.joint_range  # the wheel stops it
        assert abs(angles[0] - angles[1]) < 0.15


# --- leg oscillator (motors.joint_control = oscillatory, the default) ---
ANGLE_TOLERANCE = 0.12  # rad: measured 0.04-0.08 max |pybullet - MuJoCo| on a 2.7 rad swing


class LegRecorder:
    """Send a constant command; record the leg's target and measured angle at every step."""

    def __init__(self, world, command):
        self.world, self.command, self.targets, self.angles = world, command, [], []

    def step(self, sensors):
        import pybullet as pb

        w = self.world
        if isinstance(w, DlesWorld):
            self.targets.append(w._joint_target.copy())
            self.angles.append(
                pb.getJointState(w.robot, w.leg_joints[0], physicsClientId=w.client)[0]
            )
        else:
            self.targets.append(w.leg_targets())
            self.angles.append(float(w.data.qpos[w.leg_qpos[0]]))
        return np.array([self.command])


def leg_records(command, seconds=6.0):
    from test_dles_joint_control import one_leg

    cfg = dles_config(physics=CALIBRATION)
    out = []
    for world in (DlesWorld("open", cfg), MujocoWorld("open", cfg)):
        with world:
            world.load_body(one_leg())
            rec = LegRecorder(world, command)
            world.evaluate(rec, max_time=seconds)
            out.append((np.array(rec.targets)[:, 0], np.array(rec.angles)))
    return out


@pytest.mark.parametrize("command", [0.0, 0.6, 1.0])
def test_the_oscillator_sends_the_same_targets_and_the_leg_follows_in_both(command):
    (pb_target, pb_angle), (mj_target, mj_angle) = leg_records(command)
    assert np.array_equal(pb_target, mj_target)  # one arithmetic rule: bit-identical
    assert np.ptp(mj_target) > 2.0  # an oscillation (position mode would hold one angle)
    assert np.ptp(pb_angle) > 2.0 and np.ptp(mj_angle) > 2.0  # both legs swing
    assert np.abs(pb_angle - mj_angle).max() < ANGLE_TOLERANCE


def test_the_oscillator_restarts_with_every_evaluation():
    from test_dles_joint_control import one_leg

    with MujocoWorld("open", dles_config()) as w:
        w.load_body(one_leg())
        runs = []
        for command in (0.6, -0.2, 0.6):
            rec = LegRecorder(w, command)
            w.evaluate(rec, max_time=2.0)
            runs.append(np.array(rec.targets))
        assert runs[0][0] == 0.0  # the first step starts from target 0 at time 0
        assert np.array_equal(runs[0], runs[2]) and not np.array_equal(runs[0], runs[1])


def test_the_evaluator_runs_seed_002_bodies_in_the_configured_backend():
    import random

    import neat

    from thymio_adapt.studies.seed002.genome import dual_to_dict, outer_config
    from thymio_adapt.world.modular.evaluator import BodyEvaluator, make_controller

    random.seed(4)
    physics = {"evaluation_time": 1.0, "backend": "mujoco"}
    c = dles_config(arena="escape_amphitheatre", physics=physics)
    pop = neat.Population(outer_config(c.neat, 8))
    simulated = 0
    for g in pop.population.values():
        d = dual_to_dict(g)
        ev = BodyEvaluator(c, d["body"])
        try:
            f = ev.evaluate(d["brain"])
            assert 0.0 <= f <= 1.0
            if ev.body.actuators:
                assert isinstance(ev._world, MujocoWorld) and ev.reason == ev._world.reason
                assert ev.evaluate(d["brain"]) == f  # pure: the same again
                with MujocoWorld(c.arena, c) as w:  # and the same as a world of its own
                    w.load_body(ev.body)
                    assert w.evaluate(make_controller(c, ev.body, d["brain"])).fitness == f
                simulated += ev.reason == "ok"
        finally:
            ev.close()
    assert simulated > 0
