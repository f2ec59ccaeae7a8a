"""
The planar world.

Sensors against hand-computed geometry, exact kinematics, walls, determinism, the compiled closed
loop, and cross-validation against the pybullet world on seed 000.
"""

import math

import numpy as np
import pytest

from thymio_adapt.robots import thymio
from thymio_adapt.tasks import obstacle_avoidance_loop as OAL
from thymio_adapt.tasks.obstacle_avoidance import obstacle_avoidance_params
from thymio_adapt.world.base import WorldBackend
from thymio_adapt.world.planar import PlanarWorld, PlanarWorldConfig, make_planar_world
from thymio_adapt.world.planar import controllers as C
from thymio_adapt.world.planar.arenas import forage_arena, is_plain_box, wall_distance
from thymio_adapt.world.arena import open_arena, seed000_arena


def thymio_world(n=1, arena="open", **kw):
    kw.setdefault("ir_noise_sd", 0.0)
    kw.setdefault(
        "start_poses", np.tile([0.0, 0.0, 0.0], (n, 1)) + np.arange(n)[:, None] * [0.5, 0, 0]
    )
    return PlanarWorld(n, 0.05, np.random.default_rng(0), arena=arena, **kw)


def table(d):
    return (
        float(np.interp(d, thymio.TABLE_DISTANCE, thymio.TABLE_VALUE, right=0.0))
        if d < thymio.MAX_RANGE
        else 0.0
    )


# ---------------------------------------------------------------- interface and arenas
def test_planar_world_is_a_world_backend():
    w = thymio_world()
    assert isinstance(w, WorldBackend)
    assert w.read_proximity().shape == (1, 7)
    assert w.read_sensors().shape == (1, 7)
    assert w.poses().shape == (1, 3)
    assert set(w.events()) >= {"pucks_delivered", "pucks_picked"}


def test_box_detection():
    assert is_plain_box(open_arena())
    assert is_plain_box(forage_arena())
    assert not is_plain_box(seed000_arena())  # inner walls


# ---------------------------------------------------------------- IR sensors, Thymio
@pytest.mark.parametrize("gap", [0.005, 0.02, 0.045, 0.09, 0.12])
def test_thymio_centre_sensor_reads_table_value_of_wall_distance(gap):
    # east wall's inner face at x = +1.0; centre sensor at x_robot + 0.08 looking along +x
    x = 1.0 - 0.08 - gap
    w = thymio_world(start_poses=np.array([[x, 0.0, 0.0]]))
    prox = w.read_proximity()[0]
    assert prox[2] == pytest.approx(table(gap), abs=0.5 + 1e-9)
    assert w.last_distances()[0, 2] == (
        pytest.approx(gap, abs=1e-12) if gap < thymio.MAX_RANGE else math.inf
    )
    assert prox[5] == prox[6] == 0.0  # rear sensors see nothing


def test_thymio_sensor_at_an_angle_sees_the_slant_distance():
    # turn the robot by phi: the centre sensor's ray meets the wall at gap / cos(phi)
    phi = math.radians(30)
    sx, sy = 0.08 * math.cos(phi), 0.08 * math.sin(phi)
    gap = 0.05
    x = 1.0 - gap - sx
    w = thymio_world(start_poses=np.array([[x, -sy, phi]]))
    assert w.last_distances()[0, 2] == pytest.approx(gap / math.cos(phi), abs=1e-12)
    assert w.read_proximity()[0, 2] == pytest.approx(table(gap / math.cos(phi)), abs=0.5 + 1e-9)


def test_thymio_sees_another_robot_disc_but_not_in_separate_arenas():
    # robot 1 faces robot 0's disc: centre sensor at x=0.08, other disc centre at 0.3+0.022, r=0.06
    poses = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]])
    w = thymio_world(2, start_poses=poses)
    gap = 0.2 + 0.022 - 0.06 - 0.08
    assert w.last_distances()[0, 2] == pytest.approx(gap, abs=1e-12)
    assert w.read_proximity()[0, 2] == pytest.approx(table(gap), abs=0.5 + 1e-9)
    w2 = thymio_world(2, start_poses=poses, separate_arenas=True)
    assert np.all(w2.read_proximity() == 0.0)


def test_ir_noise_only_on_nonzero_readings_and_rounded():
    x = 1.0 - 0.08 - 0.03
    w = thymio_world(start_poses=np.array([[x, 0.0, 0.0]]), ir_noise_sd=50.0)
    vals = np.array([w.refresh_sensors()[0] for _ in range(200)])
    assert np.all(vals[:, 5:] == 0.0)
    assert np.all(vals == np.round(vals))
    assert vals[:, 2].std() == pytest.approx(50.0, rel=0.25)
    assert vals[:, 2].mean() == pytest.approx(table(0.03), abs=15.0)


# ---------------------------------------------------------------- IR sensors, e-puck
def test_epuck_sensor_is_mean_of_seven_rays_over_a_30_degree_cone():
    # sensor 0 on the rim (x = r) looking along +x, wall at gap: ray at angle a sees gap / cos(a)
    from thymio_adapt.robots import epuck

    gap = 0.1
    x = 2.0 - epuck.BODY_RADIUS - gap
    w = PlanarWorld(
        1,
        0.1,
        np.random.default_rng(0),
        arena="forage",
        robot="epuck",
        start_poses=np.array([[x, 0.0, 0.0]]),
    )
    offsets = np.radians(np.linspace(-15, 15, 7))
    expected = np.mean(np.clip((0.3 - gap / np.cos(offsets)) / 0.3, 0.0, None))
    s = w.read_sensors()[0]
    assert s[0] == pytest.approx(expected, abs=1e-12)
    assert w.read_proximity()[0, 0] == pytest.approx(expected, abs=1e-12)
    # sensor 4 looks backwards (180 deg): the west wall is 4 m away
    assert s[4] == 0.0
    # sensors 1 and 7 (+-45 deg) see the wall farther and less
    assert s[1] == pytest.approx(s[7], abs=1e-12)
    assert 0.0 < s[1] < s[0]


# ---------------------------------------------------------------- kinematics
def _free_world(speeds, period=0.05):
    w = PlanarWorld(
        1,
        period,
        np.random.default_rng(0),
        arena=open_arena(20.0, 20.0),
        ir_noise_sd=0.0,
        start_poses=np.array([[0.0, 0.0, 0.3]]),
    )
    w.set_wheel_speeds(np.array([speeds], dtype=float))
    return w


def test_straight_line_is_exact():
    w = _free_world([300.0, 300.0])
    w.step_many(100)
    d = 300.0 / thymio.SPEED_UNITS_PER_MPS * 100 * 0.05
    np.testing.assert_allclose(
        w.poses()[0], [d * math.cos(0.3), d * math.sin(0.3), 0.3], atol=1e-12
    )


def test_spin_in_place_is_exact():
    w = _free_world([-200.0, 200.0])
    w.step_many(7)
    omega = 2 * 200.0 / thymio.SPEED_UNITS_PER_MPS / thymio.WHEEL_AXIS
    th = math.atan2(math.sin(0.3 + omega * 0.35), math.cos(0.3 + omega * 0.35))
    np.testing.assert_allclose(w.poses()[0], [0.0, 0.0, th], atol=1e-12)


def test_arc_is_exact():
    vl, vr = 100.0, 300.0
    w = _free_world([vl, vr])
    n = 37
    w.step_many(n)
    v = 0.5 * (vl + vr) / thymio.SPEED_UNITS_PER_MPS
    om = (vr - vl) / thymio.SPEED_UNITS_PER_MPS / thymio.WHEEL_AXIS
    t = n * 0.05
    rad = v / om
    th0 = 0.3
    x = rad * (math.sin(th0 + om * t) - math.sin(th0))
    y = -rad * (math.cos(th0 + om * t) - math.cos(th0))
    th = math.atan2(math.sin(th0 + om * t), math.cos(th0 + om * t))
    np.testing.assert_allclose(w.poses()[0], [x, y, th], atol=1e-12)


def test_speeds_are_clipped_and_validated():
    w = _free_world([5000.0, 5000.0])
    assert np.all(w.wheel_speeds == 500.0)
    with pytest.raises(ValueError, match="finite"):
        w.set_wheel_speeds(np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        w.set_wheel_speeds(np.zeros((2, 2)))


# ---------------------------------------------------------------- walls and robots
@pytest.mark.parametrize("collision", ["slide", "revert"])
def test_no_passing_through_walls_at_max_speed(collision):
    # seed-000 arena: robots driven at full speed in random directions for 40 s never overlap walls
    rng = np.random.default_rng(3)
    w = PlanarWorld(
        6, 0.05, np.random.default_rng(3), arena="seed000", ir_noise_sd=0.0, collision=collision
    )
    arena = seed000_arena()
    r = thymio.BODY_RADIUS
    for k in range(800):
        if k % 40 == 0:
            sp = rng.choice([-500.0, 500.0], (6, 2))
            sp[:, 1] = np.where(rng.random(6) < 0.7, sp[:, 0], sp[:, 1])
        w.set_wheel_speeds(sp)
        w.step()
        p = w.poses()
        cx = p[:, 0] + thymio.BODY_OFFSET * np.cos(p[:, 2])
        cy = p[:, 1] + thymio.BODY_OFFSET * np.sin(p[:, 2])
        assert np.all(wall_distance(arena, cx, cy) >= r - 1e-9), f"step {k}"
        x0, x1, y0, y1 = arena.bounds
        assert np.all((cx > x0) & (cx < x1) & (cy > y0) & (cy < y1))


def test_robots_cannot_pass_each_other():
    poses = np.array([[-0.5, 0.0, 0.0], [0.5, 0.0, math.pi]])
    w = thymio_world(2, start_poses=poses)
    w.set_wheel_speeds(np.full((2, 2), 500.0))
    for _ in range(200):
        w.step()
        p = w.poses()
        c = p[:, :2] + thymio.BODY_OFFSET * np.stack((np.cos(p[:, 2]), np.sin(p[:, 2])), 1)
        assert np.hypot(*(c[0] - c[1])) >= 2 * thymio.BODY_RADIUS - 1e-9
    assert w.poses()[0, 0] < w.poses()[1, 0]


def test_revert_keeps_previous_position_at_a_wall():
    # JBotEvolver: a robot that would touch the wall stays where it was (heading still turns)
    x = 2.0 - 0.035 - 0.01
    w = PlanarWorld(
        1,
        0.1,
        np.random.default_rng(0),
        arena="forage",
        robot="epuck",
        collision="revert",
        wheel_noise_sd=0.0,
        start_poses=np.array([[x, 0.0, 0.0]]),
    )
    w.set_wheel_speeds(np.array([[0.2, 0.2]]))
    w.step()
    np.testing.assert_allclose(w.poses()[0], [x, 0.0, 0.0], atol=1e-15)


# ---------------------------------------------------------------- determinism and the compiled
# loop
def _random_drive(world, steps, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        world.set_wheel_speeds(rng.uniform(-500, 500, (world.n_robots, 2)))
        world.step()
        out.append(np.concatenate((world.poses().ravel(), world.read_proximity().ravel())))
    return np.array(out)


def test_same_seed_same_trajectory_different_seed_different():
    a = _random_drive(PlanarWorld(6, 0.05, np.random.default_rng(7)), 300, 1)
    b = _random_drive(PlanarWorld(6, 0.05, np.random.default_rng(7)), 300, 1)
    c = _random_drive(PlanarWorld(6, 0.05, np.random.default_rng(8)), 300, 1)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_pools_make_chunking_irrelevant():
    # one step at a time vs one compiled block: the same numbers (tiny pools force many refills)
    kw = {"arena": "forage", "robot": "epuck", "pool_block": 64}
    w1 = PlanarWorld(3, 0.1, np.random.default_rng(5), **kw)
    w2 = PlanarWorld(3, 0.1, np.random.default_rng(5), **kw)
    for w in (w1, w2):
        w.set_wheel_speeds(np.array([[0.2, 0.15], [0.1, -0.1], [0.2, 0.2]]))
    for _ in range(250):
        w1.step()
    w2.step_many(250)
    assert np.array_equal(w1.poses(), w2.poses())
    assert np.array_equal(w1.read_sensors(), w2.read_sensors())


@pytest.mark.parametrize("rotation_divisor", ["max_speed", "twice_max_speed"])
def test_compiled_perceptron_equals_python_controllers_and_run_steps_equals_python_loop(
    rotation_divisor,
):
    from thymio_adapt.config import ExperimentConfig
    from thymio_adapt.controllers.perceptron import Controllers
    from thymio_adapt.tasks.obstacle_avoidance import ObstacleAvoidance

    cfg = ExperimentConfig(task={"rotation_divisor": rotation_divisor})
    rng = np.random.default_rng(2)
    n = 6
    weights = rng.uniform(-4, 4, (n, 16))
    genomes = rng.random((n, 7)) < 0.7
    ctrl = Controllers(cfg.controller, n, 7)
    for i in range(n):
        ctrl.load(i, weights[i], genomes[i])
    cc = cfg.controller
    params = C.perceptron_params(weights, genomes, cc.max_speed, cc.sensor_offset, cc.sensor_scale)
    task = ObstacleAvoidance(cfg, n)

    w1 = PlanarWorld(n, 0.05, np.random.default_rng(9))
    w2 = PlanarWorld(n, 0.05, np.random.default_rng(9))
    fit = np.zeros(n)
    out = np.zeros(2)
    for t in range(120):
        raw = w1.read_proximity()
        motors = ctrl(raw)
        for i in range(n):  # the compiled controller gives the same commands
            C.perceptron(i, raw, w1.read_sensors(), params, np.zeros((n, 1)), out)
            np.testing.assert_allclose(out, motors[i], rtol=1e-12, atol=1e-9)
        if t >= 20:
            fit += task.step_reward(motors, raw)
        w1.set_wheel_speeds(motors)
        w1.step()
    rp = obstacle_avoidance_params(
        cc.max_speed, cfg.task.sensor_max, cfg.task.rotation_divisor
    )
    fit2 = w2.run_steps(
        C.perceptron,
        params,
        np.zeros((n, 1)),
        120,
        reward=OAL.obstacle_avoidance_reward,
        reward_params=rp,
        measure_from=20,
    )
    np.testing.assert_allclose(w2.poses(), w1.poses(), atol=1e-9)
    np.testing.assert_allclose(fit2, fit, rtol=1e-9, atol=1e-6)


# ---------------------------------------------------------------- config
def test_config_and_factory():
    from thymio_adapt.config import ConfigError  # noqa: F401  (the project's error type exists)
    from pydantic import ValidationError

    cfg = PlanarWorldConfig()
    w = make_planar_world(cfg, 6, 0.05, np.random.default_rng(0))
    assert w.n_robots == 6 and w.arena.name == "seed000" and w.model.name == "thymio"
    w = make_planar_world(cfg, 2, 0.05, np.random.default_rng(0), robot=thymio.THYMIO)
    assert w.model is thymio.THYMIO
    with pytest.raises(ValidationError, match="sensor_period"):
        PlanarWorldConfig(sensor_period=0.0)
    with pytest.raises(ValidationError, match="collision"):
        PlanarWorldConfig(collision="bounce")


# ---------------------------------------------------------------- cross-validation vs pybullet
def test_ir_readings_match_pybullet_for_the_same_poses():
    from thymio_adapt.running.planar_crossval import IR_TOLERANCE, ir_agreement

    res = ir_agreement(n_poses=120, seed=4)
    assert res["nonzero_readings"] > 20
    assert res["max_abs_diff"] <= IR_TOLERANCE


def test_fitness_distributions_match_pybullet_on_seed000():
    """
    Same random controllers from the same starts.

    Two-sample tests cannot tell the worlds apart.
    """
    from thymio_adapt.running.planar_crossval import compare, fitness_samples

    a, b = fitness_samples(n_controllers=36, seed=1)
    res = compare(a, b)
    assert res["ks_p"] > 0.05 and res["mannwhitney_p"] > 0.05, res
    assert res["pearson_r_paired"] > 0.8, res


def test_numba_cache_goes_to_a_user_folder_when_the_package_is_read_only(monkeypatch, tmp_path):
    import os

    from numba.core import config as nb_config

    from thymio_adapt import numba_cache as _numba_cache

    old = nb_config.CACHE_DIR
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    try:
        _numba_cache.ensure_cache_dir()
        target = tmp_path / "thymio_adapt" / "numba"
        assert os.environ["NUMBA_CACHE_DIR"] == str(target) == nb_config.CACHE_DIR
        assert target.is_dir()
    finally:
        nb_config.CACHE_DIR = old


@pytest.mark.parametrize("robot", ["thymio", "epuck"])
def test_box_fast_path_equals_general_wall_rays(robot):
    # the analytic exit-distance path of a plain box must give what ray-vs-wall-box gives
    from thymio_adapt.world.planar import kernel as K

    rng = np.random.default_rng(0)
    arena = forage_arena(1.0, 0.05)
    fast = PlanarWorld(1, 0.1, np.random.default_rng(0), arena=arena, robot=robot, ir_noise_sd=0.0)
    slow = PlanarWorld(1, 0.1, np.random.default_rng(0), arena=arena, robot=robot, ir_noise_sd=0.0)
    slow._wp[K.WP_BOX] = 0.0
    seen = 0
    for _ in range(300):
        x, y = rng.uniform(-0.45, 0.45, 2)
        th = rng.uniform(-math.pi, math.pi)
        for w in (fast, slow):
            w.set_pose(0, x, y, th)
        a, b = fast.refresh_sensors(), slow.refresh_sensors()
        np.testing.assert_allclose(a, b, atol=1e-9)
        seen += np.count_nonzero(a)
    assert seen > 100
