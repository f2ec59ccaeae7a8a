"""HyperNEAT controller shapes for any body, and the target-reaching fitness of equation 1."""

import math

import numpy as np
import pytest

from thymio_adapt.controllers.hyperneat import NETWORKS, HyperNeatController, make_substrate
from thymio_adapt.world.modular.target import target_fitness


@pytest.mark.parametrize("network", NETWORKS)
@pytest.mark.parametrize("n_sensors,n_actuators", [(0, 1), (1, 2), (5, 3), (16, 16), (3, 0)])
def test_substrate_network_matches_the_body(n_sensors, n_actuators, network):
    rng = np.random.default_rng(n_sensors)
    sub = make_substrate(rng.uniform(-3, 3, n_sensors), rng.uniform(-3, 3, n_actuators))
    n_in = 1 + 2 * n_sensors
    assert sub.shape == (n_in, 10, 10, n_actuators)
    ctrl = HyperNeatController(
        sub, lambda q: np.sin(q.sum(axis=1, keepdims=True)), network=network
    )
    if network == "layered":
        shapes = [w.shape for w in ctrl.weights]
        assert shapes == [(10, n_in), (10, 10), (n_actuators, 10)]
    else:  # MultiNEAT: one pool of hidden nodes
        shapes = [w.shape for w in (ctrl.w_in, ctrl.w_hh, ctrl.w_out, ctrl.w_oh)]
        assert shapes == [(20, n_in), (20, 20), (n_actuators, 20), (20, n_actuators)]
    out = ctrl.step(rng.uniform(0, 1, 2 * n_sensors))
    assert out.shape == (n_actuators,) and np.all(np.abs(out) <= 1)


def _weights(ctrl):
    if ctrl.network == "layered":
        return ctrl.weights
    return [ctrl.w_in, ctrl.w_hh, ctrl.w_out, ctrl.w_oh]


@pytest.mark.parametrize("network", NETWORKS)
def test_weights_are_scaled_like_multineat_and_thresholded_on_request(network):
    sub = make_substrate([0.0], [0.0])

    def constant(v):
        return lambda q: np.full((len(q), 1), v)

    # MultiNEAT with m_query_weights_only (threshold 0): every link kept, weight = 5 q
    kept = HyperNeatController(sub, constant(0.1), max_weight=5.0, network=network)
    assert all(np.allclose(w, 0.5) for w in _weights(kept))
    weak = HyperNeatController(
        sub, constant(0.1), link_threshold=0.2, max_weight=5.0, network=network
    )
    assert all(np.all(w == 0) for w in _weights(weak))
    strong = HyperNeatController(
        sub, constant(-0.6), link_threshold=0.2, max_weight=5.0, network=network
    )
    assert all(np.allclose(w, -2.5) for w in _weights(strong))


@pytest.mark.parametrize("network", NETWORKS)
def test_weights_depend_on_node_coordinates(network):
    sub = make_substrate([0.0, math.pi / 2], [1.0])
    ctrl = HyperNeatController(sub, lambda q: np.tanh(q[:, [1]] - q[:, [3]]), network=network)
    w = _weights(ctrl)[0]
    assert not np.allclose(
        w[:, 1], w[:, 3]
    )  # the two sensors' distance inputs get different weights


def test_fitness_equation_1():
    assert target_fitness((0.75, 0.75)) == pytest.approx(1.0)
    assert target_fitness((0.375, 0.375)) == pytest.approx(1 - math.hypot(0.375, 0.375) / 1.06)
    assert target_fitness((0.0, 0.0)) == 0.0  # d = 1.0607 >= d_max
    assert target_fitness((-0.5, -0.5)) == 0.0
    assert target_fitness((0.75, 0.0)) == pytest.approx(1 - 0.75 / 1.06)
