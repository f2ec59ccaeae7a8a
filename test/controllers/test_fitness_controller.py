"""The obstacle-avoidance fitness and the perceptron controller."""

import numpy as np
import pytest

from thymio_adapt.config import ExperimentConfig
from thymio_adapt.controllers.perceptron import Controllers
from thymio_adapt.running.evaluation import EvaluationCycle
from thymio_adapt.tasks.obstacle_avoidance import ObstacleAvoidance

CFG = ExperimentConfig()


def test_straight_free_run_scores_the_theoretical_maximum():
    task = ObstacleAvoidance(CFG)
    motors = np.array([[300.0, 300.0]])
    total = sum(task.step_reward(motors, np.zeros((1, 7)))[0] for _ in range(175))
    assert total == pytest.approx(105000.0)


def test_seed_worked_example_blind_robot_pressed_against_wall():
    """
    Seed 000, III-C: front sensors disabled, full speed into a wall.

    v_sens over all 7 sensors keeps the fitness low; were it over the active (rear) sensors only,
    it would be the maximum.
    """
    cfg = ExperimentConfig()
    genome = np.array([0, 0, 0, 0, 0, 1, 1], dtype=bool)      # only the rear sensors active
    weights = np.zeros(16)
    weights[7] = weights[15] = 4.0                             # biases: both wheels forward
    cycle = EvaluationCycle(cfg, 1)

    class C:
        pass

    c = C()
    c.weights, c.genome = weights, genome
    cycle.begin([c])
    wall = np.array([[3000.0, 4000.0, 4300.0, 4000.0, 3000.0, 0.0, 0.0]])  # front against a wall
    while not cycle.finished:
        motors = cycle.step(wall)
    assert motors[0] == pytest.approx([300 * np.tanh(4.0)] * 2)
    f = cycle.fitness[0]
    v_sens = 4300 / 4500
    expected = 175 * 2 * 300 * np.tanh(4.0) * (1 - v_sens)
    assert f == pytest.approx(expected)
    assert f < 0.05 * CFG.task.max_fitness
    rear_only = ObstacleAvoidance(cfg).step_reward(motors, wall * genome)[0] * 175
    assert rear_only > 0.99 * CFG.task.max_fitness


def test_turning_on_the_spot_scores_nothing():
    task = ObstacleAvoidance(CFG)
    assert task.step_reward(np.array([[300.0, -300.0]]), np.zeros((1, 7)))[0] == 0.0


def test_backwards_scores_negative():
    task = ObstacleAvoidance(CFG)
    assert task.step_reward(np.array([[-100.0, -100.0]]), np.zeros((1, 7)))[0] < 0


def test_controller_ignores_inactive_sensors_and_uses_tanh():
    ctl = Controllers(CFG.controller, 2)
    w = np.arange(16, dtype=float) / 16 - 0.5
    ctl.load(0, w, np.ones(7, dtype=bool))
    ctl.load(1, w, np.array([1, 0, 0, 0, 0, 0, 0], dtype=bool))
    raw = np.array([[4500.0, 1000, 2000, 3000, 4000, 500, 0]] * 2)
    out = ctl(raw)
    s = np.clip((raw[0] - 2250) / 2250, -1, 1)
    left = 300 * np.tanh(np.dot(w[:7], s) + w[7])
    right = 300 * np.tanh(np.dot(w[8:15], s) + w[15])
    assert out[0] == pytest.approx([left, right])
    left1 = 300 * np.tanh(w[0] * s[0] + w[7])
    right1 = 300 * np.tanh(w[8] * s[0] + w[15])
    assert out[1] == pytest.approx([left1, right1])
    # changing an inactive sensor does not change robot 1's output
    raw2 = raw.copy()
    raw2[:, 3] = 0.0
    assert ctl(raw2)[1] == pytest.approx(out[1])
    assert ctl(raw2)[0] != pytest.approx(out[0])


def test_evaluation_cycle_measures_only_after_recovery():
    cfg = ExperimentConfig(timing={"recovery_steps": 3, "evaluation_steps": 4})
    cycle = EvaluationCycle(cfg, 1)

    class C:
        weights = np.r_[np.zeros(7), 4.0, np.zeros(7), 4.0]
        genome = np.ones(7, dtype=bool)

    cycle.begin([C()])
    rewards = []
    for k in range(7):
        cycle.step(np.zeros((1, 7)))
        rewards.append(cycle.fitness[0])
    per_step = 2 * 300 * np.tanh(4.0)
    assert rewards[:3] == [0.0, 0.0, 0.0]
    assert rewards[-1] == pytest.approx(4 * per_step)
    assert cycle.finished
    with pytest.raises(RuntimeError):
        cycle.step(np.zeros((1, 7)))
