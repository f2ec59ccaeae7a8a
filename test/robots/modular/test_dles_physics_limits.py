"""Physics of seed 002 as configured: URDF limits, joint speed clamp, self-collision."""

import xml.etree.ElementTree as ET

import numpy as np
import pybullet as pb

from thymio_adapt.robots.modular import CASTER, JOINT, WHEEL, Body, MorphologyParams, Organ
from thymio_adapt.robots.modular.decode import repair_skeleton
from thymio_adapt.robots.modular.geometry import cuboid_faces
from thymio_adapt.robots.modular.urdf import body_to_urdf
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.world.modular.sim import DlesWorld

P = MorphologyParams()
S = P.voxel_size
R = 3 * S + S / 2  # outer face of the base ring


def _ring():
    return repair_skeleton(np.zeros((P.n,) * 3, bool), P)[0]


def yaw_leg_body():
    """Build a leg turning about z next to a wheel: at +90 deg its cuboid reaches the wheel."""
    organs = (
        Organ(WHEEL, (0.05, R, S / 2), (0.0, 1.0, 0.0), 0.0),
        Organ(WHEEL, (0.0, -R, S / 2), (0.0, -1.0, 0.0), 0.0),
        Organ(CASTER, (-R, 0.0, S / 2), (-1.0, 0.0, 0.0), 0.0),
        Organ(JOINT, (R, 0.04, S / 2), (1.0, 0.0, 0.0), np.pi / 2),
    )
    return Body(_ring(), organs, P)


def pitch_leg_body():
    """Build a leg pitching about a horizontal axis with a caster at its end (a load to swing)."""
    leg = Organ(JOINT, (R, 0.0, S / 2), (1.0, 0.0, 0.0), 0.0)
    face, nrm = cuboid_faces(leg, P)[0]
    organs = (
        Organ(WHEEL, (0.0, R, S / 2), (0.0, 1.0, 0.0), 0.0),
        Organ(WHEEL, (0.0, -R, S / 2), (0.0, -1.0, 0.0), 0.0),
        leg,
        Organ(CASTER, tuple(face), tuple(nrm), 0.0, parent=2, depth=1),
    )
    return Body(_ring(), organs, P)


def swing(w, steps=200):
    """Jump the leg between -1 and +1 every second; (max |joint speed|, min leg-wheel distance)."""
    c = w.client
    pb.restoreState(w._state, physicsClientId=c)
    leg, wheel = w.leg_joints[0], w.wheel_joints[0]
    vmax, dmin = 0.0, np.inf
    for k in range(steps):
        w.act(np.array([0.0, 0.0, 1.0 if (k // 20) % 2 == 0 else -1.0]))
        for _ in range(w.cfg.physics.substeps):
            pb.stepSimulation(physicsClientId=c)
            vmax = max(vmax, abs(pb.getJointState(w.robot, leg, physicsClientId=c)[1]))
            for pt in pb.getClosestPoints(
                w.robot, w.robot, 0.05, linkIndexA=leg, linkIndexB=wheel, physicsClientId=c
            ):
                dmin = min(dmin, pt[8])
    return vmax, dmin


def test_urdf_carries_the_configured_motor_limits():
    mo = dles_config(
        motors={
            "joint_torque": 0.5,
            "joint_max_speed": 3.0,
            "wheel_torque": 0.2,
            "wheel_max_speed": 7.0,
        }
    ).motors
    root = ET.fromstring(body_to_urdf(yaw_leg_body(), motors=mo))
    limits = {
        j.get("type"): j.find("limit") for j in root.iter("joint") if j.get("type") != "fixed"
    }
    assert float(limits["revolute"].get("effort")) == 0.5
    assert float(limits["revolute"].get("velocity")) == 3.0
    assert float(limits["continuous"].get("effort")) == 0.2
    assert float(limits["continuous"].get("velocity")) == 7.0
    default = dles_config().motors
    root = ET.fromstring(body_to_urdf(yaw_leg_body()))
    rev = next(j.find("limit") for j in root.iter("joint") if j.get("type") == "revolute")
    assert float(rev.get("effort")) == default.joint_torque
    assert float(rev.get("velocity")) == default.joint_max_speed


def test_a_jumping_position_command_never_exceeds_the_servo_speed():
    cfg = dles_config(motors={"joint_control": "position"})  # jumps need the position mode
    limit = cfg.motors.joint_max_speed
    with DlesWorld("open", cfg) as w:
        w.load_body(pitch_leg_body())
        vmax, _ = swing(w)
        assert limit * 0.9 < vmax <= limit * 1.001  # moves at the limit, never beyond
        # control: without the clamp (Bullet's default 100 rad/s) the swinging load overshoots
        leg = w.leg_joints[0]
        pb.changeDynamics(w.robot, leg, maxJointVelocity=100.0, physicsClientId=w.client)
        unclamped, _ = swing(w)
        assert unclamped > limit * 1.01


def test_links_of_one_body_do_not_pass_through_each_other():
    with DlesWorld("open", dles_config(motors={"joint_control": "position"})) as w:
        w.load_body(yaw_leg_body())
        leg, wheel = w.leg_joints[0], w.wheel_joints[0]
        assert (min(leg, wheel), max(leg, wheel)) not in w.self_collision_filtered
        _, dmin = swing(w)
        assert dmin > -0.003  # contact, at most solver slop
        # control: the same swing with that pair's collision off goes deep into the wheel
        pb.setCollisionFilterPair(w.robot, w.robot, leg, wheel, 0, physicsClientId=w.client)
        _, through = swing(w)
        assert through < -0.006
