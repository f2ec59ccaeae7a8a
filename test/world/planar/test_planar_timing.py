"""
The planar world's command timing and integration as JBotEvolver steps them.

``Simulator.performOneSimulationStep`` (lines 165-195): controllers decide on the sensors read in
the step before, then each robot moves with the speeds its actuator set in the step before and
only then takes the new ones (``DifferentialDriveRobot.updateActuators``: move along the old
heading, turn, ``actuator.apply``). ``command_delay`` holds a command that many closed-loop steps
before it moves the robot; ``integration="euler"`` steps as ``updateActuators`` does.
"""

import math

import numpy as np
import pytest
from numba import njit

from thymio_adapt.tasks.foraging import ForagingTaskConfig, make_foraging_world
from thymio_adapt.world.planar.controllers import fixed_wheels, no_reward
from thymio_adapt.world.planar.world import PlanarWorld

DT = 0.1


@njit(cache=False)
def counting_wheels(i, prox, inputs, params, state, out):
    """Command k·params[i, 0] at the k-th call (both wheels): a ramp that dates each command."""
    state[i, 0] += 1.0
    out[0] = state[i, 0] * params[i, 0]
    out[1] = state[i, 0] * params[i, 0]


def _world(**kw):
    return PlanarWorld(1, DT, np.random.default_rng(0), arena="open", ir_noise_sd=0.0,
                       wheel_noise_sd=0.0, start_poses=np.array([[0.0, 0.0, 0.0]]), **kw)


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_a_command_moves_the_robot_delay_steps_later(delay):
    w = _world(command_delay=delay)
    upm = w.model.speed_units_per_mps
    unit = 5.0
    xs = []
    state = np.zeros((1, 1))
    for _ in range(6):
        w.run_steps(counting_wheels, np.array([[unit]]), state, 1, reward=no_reward)
        xs.append(w.poses()[0, 0])
    moved = np.diff([0.0] + xs)
    # move s (1-based) uses the command of call s - delay: speed (s - delay)·unit, none before
    expected = [max(0, s - delay) * unit / upm * DT for s in range(1, 7)]
    np.testing.assert_allclose(moved, expected, rtol=0, atol=1e-12)


def test_the_waiting_commands_carry_over_between_runs_and_a_reset_clears_them():
    w = _world(command_delay=2)
    params = np.array([[40.0, 40.0]])
    w.run_steps(fixed_wheels, params, np.zeros((1, 1)), 2, reward=no_reward)
    assert w.poses()[0, 0] == 0.0  # two commands waiting, none applied
    w.run_steps(fixed_wheels, np.zeros((1, 2)), np.zeros((1, 1)), 2, reward=no_reward)
    x = w.poses()[0, 0]  # the two waiting 40s moved it, the zeros wait
    assert x == pytest.approx(2 * 40.0 / w.model.speed_units_per_mps * DT)
    w.reset(np.array([[0.0, 0.0, 0.0]]))
    w.run_steps(fixed_wheels, params, np.zeros((1, 1)), 2, reward=no_reward)
    assert w.poses()[0, 0] == 0.0


def test_euler_moves_along_the_old_heading_then_turns():
    left, right = 20.0, 60.0
    poses = {}
    for integration in ("euler", "arc"):
        w = _world(integration=integration)
        th0 = 0.3
        w.set_pose(0, 0.0, 0.0, th0)
        w.run_steps(fixed_wheels, np.array([[left, right]]), np.zeros((1, 1)), 1, reward=no_reward)
        poses[integration] = w.poses()[0].copy()
    m = w.model
    vl, vr = left / m.speed_units_per_mps, right / m.speed_units_per_mps
    v, om = 0.5 * (vl + vr), (vr - vl) / m.wheel_axis
    np.testing.assert_allclose(
        poses["euler"], [v * DT * math.cos(0.3), v * DT * math.sin(0.3), 0.3 + om * DT],
        rtol=0, atol=1e-12,
    )
    assert poses["arc"][2] == pytest.approx(poses["euler"][2], abs=1e-12)  # the same turn
    assert abs(poses["arc"][1] - poses["euler"][1]) > 1e-6  # along the chord, not the old heading


def test_seed_001_runs_with_the_originals_timing_and_options_are_checked():
    cfg = ForagingTaskConfig()
    assert (cfg.command_delay, cfg.integration) == (2, "euler")
    w = make_foraging_world(cfg, 2, np.random.default_rng(0))
    assert (w.command_delay, w.integration) == (2, "euler")
    with pytest.raises(ValueError, match="command_delay must be an integer 0..2"):
        _world(command_delay=3)
    with pytest.raises(ValueError, match="integration must be 'arc' or 'euler'"):
        _world(integration="rk4")
    with pytest.raises(Exception, match="command_delay"):
        ForagingTaskConfig(command_delay=5)


def test_the_python_step_loop_delays_as_the_closed_loop_does():
    """set_wheel_speeds every step, or once and held: the robot moves d steps after each."""
    for delay in (0, 1, 2):
        w = _world(command_delay=delay)
        upm = w.model.speed_units_per_mps
        xs = []
        for s in range(1, 6):
            w.set_wheel_speeds(np.array([[5.0 * s, 5.0 * s]]))
            w.step()
            xs.append(w.poses()[0, 0])
        expected = np.cumsum([max(0, s - delay) * 5.0 / upm * DT for s in range(1, 6)])
        np.testing.assert_allclose(xs, expected, rtol=0, atol=1e-12)
        held = _world(command_delay=delay)
        held.set_wheel_speeds(np.array([[30.0, 30.0]]))
        held.step_many(4)
        assert held.poses()[0, 0] == pytest.approx((4 - delay) * 30.0 / upm * DT, abs=1e-12)
        assert held.wheel_speeds[0, 0] == 30.0
