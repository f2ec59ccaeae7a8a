"""Seed-002 HyperNEAT networks: recurrent state, its reset per evaluation, the original's flush."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from thymio_adapt.controllers.hyperneat import (
    NETWORKS,
    HyperNeatController,
    Links,
    make_substrate,
)
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.world.modular import evaluator as evaluator_mod

STEPS = 120  # 6 s at the 50 ms control period


def rotating_cppn(q):
    """Weight 0.3 (sin + cos) of the angle from source to target: a rotating ring of nodes."""
    d = q[:, [3]] - q[:, [1]]
    return 0.3 * (np.sin(d) + np.cos(d))


def sensorless(network, links=Links(), cppn=rotating_cppn):
    """Build the controller of a body with no sensor (bias input only) and two actuators."""
    return HyperNeatController(make_substrate([], [0.0, 1.0]), cppn, network=network, links=links)


def commands(ctrl, steps=STEPS, sensors=None):
    sensors = np.zeros((steps, 0)) if sensors is None else sensors
    return np.array([ctrl.step(s) for s in sensors])


def period(seq, settle=STEPS // 2):
    """Smallest P >= 1 with seq[t + P] == seq[t] over the settled tail (None: no period)."""
    tail = seq[settle:]
    for p in range(1, len(tail) // 3):
        if np.allclose(tail[p:], tail[:-p], atol=1e-9):
            return p
    return None


def assert_oscillates(seq):
    tail = seq[STEPS // 2:]
    assert np.ptp(tail, axis=0).max() > 0.5, "commands settle to a constant"
    assert (period(seq) or 0) >= 2, "commands are not periodic"


def test_a_sensorless_body_gets_periodic_commands_from_the_recurrent_network():
    assert_oscillates(commands(sensorless("recurrent")))


@pytest.mark.parametrize(
    "network,links",
    [
        ("recurrent", Links(hidden_hidden=False, looped_hidden=False, output_hidden=False)),
        ("multineat", Links()),
        ("layered", Links()),
    ],
    ids=["recurrent links removed", "flushed each step (original)", "layered"],
)
def test_without_recurrence_the_same_cppn_gives_constant_commands(network, links):
    seq = commands(sensorless(network, links))
    with pytest.raises(AssertionError):
        assert_oscillates(seq)
    assert period(seq, settle=2) == 1


def test_state_resets_so_the_same_evaluation_gives_the_same_commands():
    ctrl = sensorless("recurrent")
    first = commands(ctrl, 30)
    carried = commands(ctrl, 30)  # no reset: the network goes on from where it stopped
    assert not np.allclose(first, carried)
    ctrl.reset()
    assert np.array_equal(commands(ctrl, 30), first)
    assert np.array_equal(commands(sensorless("recurrent"), 30), first)


class _RecordingWorld:
    """Stands in for DlesWorld: steps a controller with no sensors and keeps its commands."""

    def __init__(self):
        self.runs = []

    def evaluate(self, controller):
        self.runs.append(commands(controller, 40))
        return SimpleNamespace(fitness=0.0)


def test_the_evaluator_starts_every_evaluation_from_rest(monkeypatch):
    organs = {0: SimpleNamespace(mount=(0.1, 0.0, 0.0)), 1: SimpleNamespace(mount=(0.0, 0.1, 0.0))}
    body = SimpleNamespace(
        organs=organs, sensors=[], actuators=[0, 1], wheels=[0], joints=[1], descriptor=lambda: ()
    )
    monkeypatch.setattr(evaluator_mod, "decode_genome_body", lambda cfg, d: body)
    # CPPN genome: output = linear(1.27 sin(theta_dst - theta_src + pi / 4)) = rotating_cppn
    brain = {
        "nodes": [[0, 0.0, 1.0, "nn2_linear", "sum"], [1, math.pi / 4, 1.0, "nn2_sine", "sum"]],
        "connections": [
            [-2, 1, -1.0, True, 1],
            [-4, 1, 1.0, True, 2],
            [1, 0, 3 * 0.3 * math.sqrt(2), True, 3],
        ],
    }
    cfg = dles_config(controller={"network": "recurrent"})
    world = _RecordingWorld()
    # the evaluator builds its world when it is made (a body with actuators): patch the class
    monkeypatch.setattr(evaluator_mod.BodyEvaluator, "_ensure_world", lambda self: world)
    ev = evaluator_mod.BodyEvaluator(cfg, {})
    ev.evaluate(brain)
    ev.evaluate(brain)
    a, b = world.runs
    assert np.ptp(a, axis=0).max() > 0.5  # the genome oscillates, so equality is not trivial
    assert np.array_equal(a, b)


@pytest.mark.parametrize("network", NETWORKS)
def test_only_the_recurrent_network_remembers(network):
    sub = make_substrate([0.3, -1.2], [0.0, 2.0, -2.0])
    rng = np.random.default_rng(3)
    sensors = rng.uniform(0, 1, (25, 4))
    ctrl = HyperNeatController(sub, rotating_cppn, network=network)
    history = commands(ctrl, sensors=sensors)
    fresh = np.array(
        [HyperNeatController(sub, rotating_cppn, network=network).step(s) for s in sensors]
    )
    assert ctrl.memoryless == (network != "recurrent")
    assert np.allclose(history, fresh) == ctrl.memoryless


def test_the_original_network_is_one_flushed_hidden_pool_read_after_two_passes():
    sub = make_substrate([0.5], [0.0, 1.0], hidden=(10, 10))
    ctrl = HyperNeatController(sub, rotating_cppn, network="multineat")
    n_in, n_hid, n_out = 3, 20, 2  # bias + 2 inputs; both hidden layers form one pool
    assert ctrl.w_in.shape == (n_hid, n_in) and ctrl.w_out.shape == (n_out, n_hid)
    assert ctrl.w_hh.shape == (n_hid, n_hid) and np.all(np.diag(ctrl.w_hh) != 0)  # self-loops
    assert ctrl.w_oh.shape == (n_hid, n_out) and np.any(ctrl.w_oh != 0)
    x = np.array([1.0, 0.2, 1.0])
    expect = np.tanh(0.5 * ctrl.w_out @ np.tanh(0.5 * ctrl.w_in @ x))
    assert np.allclose(ctrl.step(x[1:]), expect)


def test_the_configured_network_is_the_one_built():
    body = SimpleNamespace(organs={0: SimpleNamespace(mount=(0.1, 0.0, 0.0))}, sensors=[],
                           actuators=[0])
    brain = {"nodes": [[0, 0.0, 1.0, "nn2_sine", "sum"]], "connections": [[-2, 0, 1.0, True, 1]]}
    for network in NETWORKS:
        ctrl = evaluator_mod.make_controller(
            dles_config(controller={"network": network}), body, brain
        )
        assert ctrl.network == network
    assert evaluator_mod.make_controller(dles_config(), body, brain).network == "multineat"
