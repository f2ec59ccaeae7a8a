"""HyperNEAT controller shapes for any body, and the target-reaching fitness of equation 1."""

import math

import numpy as np
import pytest

from thymio_adapt.controllers.hyperneat import HyperNeatController, make_substrate
from thymio_adapt.tasks.target_reaching import target_fitness


@pytest.mark.parametrize("n_sensors,n_actuators", [(0, 1), (1, 2), (5, 3), (16, 16), (3, 0)])
def test_substrate_network_matches_the_body(n_sensors, n_actuators):
    rng = np.random.default_rng(n_sensors)
    sub = make_substrate(rng.uniform(-3, 3, n_sensors), rng.uniform(-3, 3, n_actuators))
    assert sub.shape == (1 + 2 * n_sensors, 10, 10, n_actuators)
    ctrl = HyperNeatController(sub, lambda q: np.sin(q.sum(axis=1, keepdims=True)))
    assert [w.shape for w in ctrl.weights] == [
        (10, 1 + 2 * n_sensors),
        (10, 10),
        (n_actuators, 10),
    ]
    out = ctrl.step(rng.uniform(0, 1, 2 * n_sensors))
    assert out.shape == (n_actuators,) and np.all(np.abs(out) <= 1)


def test_weights_are_thresholded_and_scaled_like_multineat():
    sub = make_substrate([0.0], [0.0])
    weak = HyperNeatController(
        sub, lambda q: np.full((len(q), 1), 0.1), link_threshold=0.2, max_weight=5.0
    )
    assert all(np.all(w == 0) for w in weak.weights)
    strong = HyperNeatController(
        sub, lambda q: np.full((len(q), 1), -0.6), link_threshold=0.2, max_weight=5.0
    )
    assert all(np.allclose(w, -2.5) for w in strong.weights)


def test_weights_depend_on_node_coordinates():
    sub = make_substrate([0.0, math.pi / 2], [1.0])
    ctrl = HyperNeatController(sub, lambda q: np.tanh(q[:, [1]] - q[:, [3]]), link_threshold=0.0)
    w = ctrl.weights[0]
    assert not np.allclose(
        w[:, 1], w[:, 3]
    )  # the two sensors' distance inputs get different weights


def test_fitness_equation_1():
    assert target_fitness((0.75, 0.75)) == pytest.approx(1.0)
    assert target_fitness((0.375, 0.375)) == pytest.approx(1 - math.hypot(0.375, 0.375) / 1.06)
    assert target_fitness((0.0, 0.0)) == 0.0  # d = 1.0607 >= d_max
    assert target_fitness((-0.5, -0.5)) == 0.0
    assert target_fitness((0.75, 0.0)) == pytest.approx(1 - 0.75 / 1.06)
