"""Leg joint control of seed 002: the original oscillator (AREF jointControllerType 2)."""

import numpy as np
import pybullet as pb
import pytest

from thymio_adapt.robots.modular import JOINT, Body, MorphologyParams, Organ
from thymio_adapt.robots.modular.decode import repair_skeleton
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.world.modular.sim import DlesWorld

P = MorphologyParams()
S = P.voxel_size
R = 3 * S + S / 2  # outer face of the base ring
LIMIT = np.radians(80.0)


def one_leg():
    """Build the base ring with one leg turning about z (free of the floor at any angle)."""
    ring = repair_skeleton(np.zeros((P.n,) * 3, bool), P)[0]
    return Body(ring, (Organ(JOINT, (R, 0.0, S / 2), (1.0, 0.0, 0.0), np.pi / 2),), P)


class Recorder:
    """Send a constant command, record the leg's measured angle at every control step."""

    def __init__(self, world, command):
        self.world, self.command, self.angles = world, command, []

    def step(self, sensors):
        w = self.world
        self.angles.append(pb.getJointState(w.robot, w.leg_joints[0], physicsClientId=w.client)[0])
        return np.array([self.command])


def angles(command, seconds, **motors):
    with DlesWorld("open", dles_config(motors=motors)) as w:
        w.load_body(one_leg())
        rec = Recorder(w, command)
        w.evaluate(rec, max_time=seconds)
        return np.array(rec.angles), w.cfg.physics.control_period


def dominant_frequency(a, dt):
    """Angular frequency [rad/s] whose sine best fits the series (least squares over a grid)."""
    t = np.arange(len(a)) * dt
    a = a - a.mean()
    grid = np.arange(0.3, 6.0, 0.005)
    power = [np.hypot(a @ np.sin(f * t), a @ np.cos(f * t)) for f in grid]
    return grid[int(np.argmax(power))]


@pytest.mark.parametrize("command", [0.0, 0.6, 1.0])
def test_a_constant_command_sets_the_frequency_of_a_bounded_oscillation(command):
    a, dt = angles(command, 12.0)
    f = 1.5 * (command + 1.0)
    assert dominant_frequency(a[40:], dt) == pytest.approx(f, rel=0.05)
    assert np.abs(a).max() <= LIMIT + 0.02  # the original's +-80 deg clip
    assert a.max() - a.min() > 2 * LIMIT * 0.9  # swings across the whole 160 deg
    # a sine, not a target racing into its clip: little time near the bounds
    assert np.mean(np.abs(a) > 0.97 * LIMIT) < 0.3


def test_command_minus_one_holds_the_leg_still():
    a, _ = angles(-1.0, 3.0)
    assert np.abs(a).max() < 1e-3


def test_the_oscillation_stays_inside_a_narrower_joint_range():
    a, _ = angles(1.0, 6.0, joint_range=0.6)
    assert np.abs(a).max() <= 0.6 + 0.02
    assert a.max() > 0.55 and a.min() < -0.55  # the bound is reached on both sides


def test_position_mode_holds_the_commanded_angle():
    a, _ = angles(0.5, 4.0, joint_control="position")
    half = a[len(a) // 2:]
    rng = dles_config().motors.joint_range
    assert half.std() < 0.01 and half.mean() == pytest.approx(0.5 * rng, abs=0.05)
