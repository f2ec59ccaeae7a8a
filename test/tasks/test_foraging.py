"""
Seed 001's foraging task on the planar world.

Sensors, carry one, deliver, respawn, the wall rule, the Task contract, the compiled evaluation,
config errors.
"""

import math

import numpy as np
import pytest
from pydantic import ValidationError

from thymio_adapt.robots import epuck
from thymio_adapt.tasks.foraging import (
    Foraging,
    ForagingTaskConfig,
    make_foraging_world,
    outputs_to_wheels,
)
from thymio_adapt.world.planar import controllers as C

R = epuck.BODY_RADIUS


def world(n=1, poses=None, seed=0, **task):
    cfg = ForagingTaskConfig(**task)
    w = make_foraging_world(cfg, n, np.random.default_rng(seed))
    if poses is not None:
        for i, p in enumerate(np.atleast_2d(poses)):
            w.set_pose(i, *p)
    return cfg, w


def park_pucks(w, *xy):
    """Put the first pucks at xy, the others far away in a corner (behind the robot's cone)."""
    pos = np.tile([-1.9, -1.9], (w.n_groups, w.foraging.n_pucks, 1)).astype(float)
    for k, p in enumerate(xy):
        pos[:, k] = p
    w.set_pucks(pos)
    w.refresh_sensors()


# ---------------------------------------------------------------- sensors
def test_eleven_inputs_for_the_epuck_and_ten_for_the_thymio():
    cfg, w = world()
    assert w.n_inputs == cfg.n_inputs == 11
    assert w.input_names[8:] == ("carrying", "puck", "nest")
    cfg, w = world(robot="thymio")
    assert w.n_inputs == cfg.n_inputs == 10
    assert w.model.name == "thymio"


@pytest.mark.parametrize(
    "angle_deg, dist, expected",
    [
        (0.0, 1.0, (2.5 - 1.0) / 2.5),  # straight ahead
        (20.0, 1.0, (2.5 - 1.0) / 2.5),  # inside the 45 deg cone (half 22.5)
        (25.0, 1.0, 0.0),  # outside the cone
        (0.0, 2.6, 0.0),  # beyond the range
    ],
)
def test_puck_sensor_cone_and_range(angle_deg, dist, expected):
    _, w = world(poses=[-1.0, 0.5, 0.0])
    a = math.radians(angle_deg)
    park_pucks(w, (-1.0 + dist * math.cos(a), 0.5 + dist * math.sin(a)))
    assert w.read_sensors()[0, 9] == pytest.approx(expected, abs=1e-12)


def test_puck_sensor_reads_the_nearest_puck_in_the_cone():
    _, w = world(poses=[-1.0, 0.5, 0.0])
    park_pucks(w, (0.5, 0.5), (0.2, 0.55), (-1.1, 0.5))  # 1.5 m, ~1.2 m ahead; 0.1 m behind
    d = math.hypot(1.2, 0.05)
    assert w.read_sensors()[0, 9] == pytest.approx((2.5 - d) / 2.5, abs=1e-12)


@pytest.mark.parametrize(
    "heading, expected",
    [(math.pi, (2.5 - 1.5) / 2.5), (0.0, 0.0), (math.pi + math.radians(21), (2.5 - 1.5) / 2.5)],
)
def test_nest_sensor(heading, expected):
    _, w = world(poses=[1.5, 0.0, heading])
    w.refresh_sensors()
    assert w.read_sensors()[0, 10] == pytest.approx(expected, abs=1e-12)


# ---------------------------------------------------------------- rules
def test_carry_one_puck_at_a_time():
    _, w = world(poses=[1.0, 1.0, 0.0])
    # two pucks within pick distance (centre within R + 0.05 of the robot's centre)
    park_pucks(w, (1.0 + R + 0.03, 1.0), (1.0, 1.0 + R + 0.04))
    w.set_wheel_speeds(np.zeros((1, 2)))
    w.step()
    ev = w.events()
    assert ev["pucks_picked"][0] == 1 and ev["carrying"][0]
    assert w.read_sensors()[0, 8] == 1.0
    assert np.count_nonzero(w.puck_carriers() >= 0) == 1
    assert w.puck_carriers()[0, 0] == 0  # the nearer one
    w.step()
    assert w.events()["pucks_picked"][0] == 0  # still one
    assert np.count_nonzero(w.puck_carriers() >= 0) == 1


def test_no_pick_beyond_pick_distance():
    _, w = world(poses=[1.0, 1.0, 0.0])
    park_pucks(w, (1.0 + R + 0.051, 1.0))
    w.step()
    assert not w.events()["carrying"][0]


def test_deliver_counts_and_respawns_at_once():
    cfg, w = world(poses=[0.7, 0.0, math.pi], wheel_noise_sd=0.0)
    park_pucks(w, (0.7 - R - 0.02, 0.0))
    w.step()
    assert w.events()["carrying"][0]
    w.set_wheel_speeds(np.array([[0.2, 0.2]]))
    delivered_at = None
    for k in range(30):
        w.step()
        p = w.poses()[0]
        if w.events()["pucks_delivered"][0]:
            delivered_at = k
            break
        assert math.hypot(p[0], p[1]) >= cfg.nest_radius  # not delivered before entering the nest
    assert delivered_at is not None
    assert math.hypot(*w.poses()[0, :2]) < cfg.nest_radius
    ev = w.events()
    assert ev["pucks_delivered_total"][0] == 1 and not ev["carrying"][0]
    rad = math.hypot(*w.puck_positions()[0, 0])
    assert cfg.respawn_min <= rad <= cfg.respawn_max
    assert w.puck_carriers()[0, 0] == -1


def test_respawn_places_follow_the_original_distribution():
    cfg, w = world(pucks=1)
    radii = []
    for _ in range(400):
        w.scatter_pucks()
        radii.append(math.hypot(*w.puck_positions()[0, 0]))
    radii = np.array(radii)
    assert radii.min() >= 0.55 and radii.max() <= 1.95
    assert (cfg.respawn_min, cfg.respawn_max) == pytest.approx((0.55, 1.95))
    assert np.mean(radii) == pytest.approx(1.25, abs=0.06)  # uniform in radius


def test_wall_repositioning_rule():
    cfg, w = world(3, poses=[[1.95, 0.0, 0.0], [1.85, 0.0, 0.0], [0.0, -1.93, 1.0]])
    park_pucks(w, (1.95 + R + 0.02, 0.0))
    w.step()  # robot 0 picks the puck
    assert w.events()["carrying"][0]
    task = Foraging(cfg, 3)
    before = w.poses()
    task.begin(w)
    moved = task.repositioned
    assert moved.tolist() == [True, False, True]
    after = w.poses()
    assert np.array_equal(after[1], before[1])
    assert np.all(np.abs(after[moved, :2]) <= 2.0 - 2 * cfg.wall_margin + 1e-12)
    assert w.events()["carrying"][0]  # a carried puck stays carried
    np.testing.assert_allclose(w.puck_positions()[0, 0], after[0, :2])


def test_pucks_of_separate_arenas_are_separate():
    _, w = world(2, poses=[[1.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    pos = np.tile([-1.9, -1.9], (2, 5, 1)).astype(float)
    pos[0, 0] = (1.0 + R + 0.02, 1.0)  # only arena 0 has a puck next to its robot
    w.set_pucks(pos)
    w.step()
    assert w.events()["carrying"].tolist() == [True, False]


# ---------------------------------------------------------------- task contract and compiled loop
def _python_evaluation(w, task, params):
    out = np.zeros(2)
    task.begin(w)
    fit = np.zeros(w.n_robots)
    for _ in range(task.steps):
        inp = w.read_sensors()
        motors = np.zeros((w.n_robots, 2))
        for i in range(w.n_robots):
            C.sigmoid_perceptron(
                i, w.read_proximity(), inp, params, np.zeros((w.n_robots, 1)), out
            )
            motors[i] = out
        w.set_wheel_speeds(motors)
        w.step()
        fit += task.step_reward(motors, inp, w)
    return fit + task.end(w), task.delivered(w)


@pytest.mark.slow
def test_compiled_evaluation_equals_the_python_loop():
    rng = np.random.default_rng(3)
    n = 8
    params = np.concatenate([rng.normal(0, 3, (n, 24)), np.full((n, 1), epuck.MAX_SPEED)], axis=1)
    cfg, w1 = world(n, seed=11, steps=300)
    _, w2 = world(n, seed=11, steps=300)
    t1, t2 = Foraging(cfg, n), Foraging(cfg, n)
    f1, d1 = _python_evaluation(w1, t1, params)
    f2 = t2.evaluate(w2, C.sigmoid_perceptron, params, np.zeros((n, 1)))
    np.testing.assert_array_equal(f1, f2)
    np.testing.assert_array_equal(d1, f1)
    np.testing.assert_array_equal(w1.poses(), w2.poses())


def test_a_homing_controller_delivers_pucks():
    # a hand-made forager: turn until the puck (or, when carrying, the nest) is ahead, then drive
    from numba import njit

    @njit
    def forager(i, prox, inputs, params, state, out):
        target = inputs[i, 10] if inputs[i, 8] > 0.5 else inputs[i, 9]
        if inputs[i, 0] > 0.3 or inputs[i, 1] > 0.3 or inputs[i, 7] > 0.3:
            out[0], out[1] = -0.1, 0.1
        elif target > 0.0:
            out[0], out[1] = 0.2, 0.2
        else:
            out[0], out[1] = -0.1, 0.1

    cfg, w = world(4, seed=2, command_delay=0)  # the task's delivery, without the latency
    fit = Foraging(cfg, 4).evaluate(w, forager, np.zeros((4, 1)), np.zeros((4, 1)))
    assert np.all(fit >= 2), fit
    assert fit.max() <= 30


def test_outputs_to_wheels():
    np.testing.assert_allclose(
        outputs_to_wheels(np.array([[0.0, 1.0], [0.5, 0.75]]), 0.2), [[-0.2, 0.2], [0.0, 0.1]]
    )


def test_same_seed_same_foraging_run():
    rng = np.random.default_rng(0)
    params = np.concatenate([rng.normal(0, 3, (4, 24)), np.full((4, 1), 0.2)], axis=1)
    res = []
    for _ in range(2):
        cfg, w = world(4, seed=5, steps=500)
        task = Foraging(cfg, 4)
        f = [task.evaluate(w, C.sigmoid_perceptron, params, np.zeros((4, 1))) for _ in range(3)]
        res.append((np.array(f), w.poses(), w.puck_positions()))
    for a, b in zip(*res):
        assert np.array_equal(a, b)


# ---------------------------------------------------------------- configuration
def test_config_defaults_name_their_sources_and_bad_values_fail():
    for name, info in ForagingTaskConfig.model_fields.items():
        if name != "name":
            assert info.description, name
    with pytest.raises(ValidationError, match="pucks"):
        ForagingTaskConfig(pucks=0)
    with pytest.raises(ValidationError, match="robot"):
        ForagingTaskConfig(robot="khepera")
    with pytest.raises(ValidationError, match="respawn"):
        ForagingTaskConfig(arena_width=2.0)
    with pytest.raises(ValueError, match="body_radius"):
        make_foraging_world(
            ForagingTaskConfig(robot="thymio", body_radius=0.05), 1, np.random.default_rng(0)
        )


def test_jbot_body_radius_switch():
    cfg, w = world(body_radius=0.05)
    assert w.model.body_radius == 0.05 and w.model.wheel_axis == pytest.approx(0.1)
    np.testing.assert_allclose(
        np.hypot(w.model.sensor_poses[:, 0], w.model.sensor_poses[:, 1]), 0.05
    )


# -- the world settings the task decides ------------------------------------------------------
def load_experiment(name):
    from thymio_adapt.config import load_config
    from thymio_adapt.running.study import find_config

    return load_config(find_config(name))


def _foraging(**world):
    cfg = load_experiment("seed001_foraging")
    data = cfg.to_dict()
    data["world"].update(world)
    return data


@pytest.mark.parametrize(
    "field, value, owner",
    [
        ("ir_noise_sd", 5.0, "task.ir_noise_sd"),
        ("wheel_noise_sd", 0.2, "task.wheel_noise_sd"),
        ("arena", "open", "'forage' arena"),
        ("collision", "revert", None),  # the task's own choice: agrees, taken
        ("separate_arenas", True, None),
        ("robot", "epuck", None),
        ("sensor_period", 0.2, None),  # not the task's: the world's own
    ],
)
def test_a_world_setting_the_task_would_ignore_is_refused_naming_the_task_field(
    field, value, owner
):
    from thymio_adapt.config import ConfigError, config_from_dict

    if owner is None:
        assert getattr(config_from_dict(_foraging(**{field: value})).world, field) == value
        return
    with pytest.raises(ConfigError, match=rf"world\.{field} = .* would be ignored.*{owner}"):
        config_from_dict(_foraging(**{field: value}))


def test_the_thymio_takes_the_worlds_ir_noise_and_a_dumped_config_reloads():
    from thymio_adapt.config import config_from_dict

    cfg = load_experiment("seed001_foraging_thymio")
    data = cfg.to_dict()
    data["world"]["ir_noise_sd"] = 5.0  # the Thymio's IR noise comes from the world section
    assert config_from_dict(data).world.ir_noise_sd == 5.0
    for name in ("seed001_foraging", "seed001_foraging_thymio"):  # every field set, as in a bag
        dumped = load_experiment(name).to_dict()
        assert config_from_dict(dumped).to_dict() == dumped
