"""The pybullet world: drive kinematics, collisions, IR sensing, determinism, robustness."""

import math

import numpy as np
import pybullet as p
import pytest

from thymio_adapt.config import ConfigError, config_from_dict
from thymio_adapt.robots.thymio import (
    BODY_OFFSET,
    BODY_RADIUS,
    SENSOR_NAMES,
    SENSOR_POSES,
    WHEEL_AXIS,
)
from thymio_adapt.world import (
    PyBulletWorld,
    WorldBackend,
    make_world,
    open_arena,
    seed000_arena,
)
from thymio_adapt.world.ir_model import ir_value
from thymio_adapt.world.pybullet_world import BODY_Z
from thymio_adapt.world.sections import PyBulletWorldConfig as WorldConfig

DT = 0.05
UNITS_PER_MPS = 2930.0  # 1 mm/s ≈ 2.93 Thymio units
CENTER = SENSOR_NAMES.index("center")
REAR = [SENSOR_NAMES.index("rear_left"), SENSOR_NAMES.index("rear_right")]
FRONT = [SENSOR_NAMES.index(n) for n in ("left", "center_left", "center", "center_right", "right")]
SHAPES = ["sphere", "cylinder"]


def world(poses, arena=None, **kw):
    kw.setdefault("ir_noise_sd", 0.0)
    poses = np.asarray(poses, dtype=float)
    return PyBulletWorld(
        len(poses),
        DT,
        np.random.default_rng(0),
        arena=arena or open_arena(),
        start_poses=poses,
        **kw,
    )


def drive(w, speeds, steps):
    w.set_wheel_speeds(np.asarray(speeds, dtype=float).reshape(w.n_robots, 2))
    traj = []
    for _ in range(steps):
        w.step()
        traj.append(w.poses())
    return np.array(traj)


def body_centres(poses):
    return poses[:, :2] + BODY_OFFSET * np.stack(
        (np.cos(poses[:, 2]), np.sin(poses[:, 2])), axis=1
    )


# ---------------------------------------------------------------- interface / geometry


def test_make_world_implements_backend():
    w = make_world(WorldConfig(), 3, DT, np.random.default_rng(1))
    try:
        assert isinstance(w, WorldBackend)
        assert w.n_robots == 3 and w.control_period == DT
        assert w.poses().shape == (3, 3)
        assert w.read_proximity().shape == (3, 7)
        assert w.time == 0.0
        w.step()
        w.step()
        assert w.time == pytest.approx(2 * DT)
    finally:
        w.close()


def test_sensors_sit_near_body_rim():
    r = np.hypot(SENSOR_POSES[:, 0] - BODY_OFFSET, SENSOR_POSES[:, 1])
    assert np.all(np.abs(r - BODY_RADIUS) < 0.005)


def test_close_disconnects_and_worlds_coexist():
    a = world([[0, 0, 0]])
    b = world([[0.5, 0.5, 1.0]])
    drive(a, [[300, 300]], 10)
    assert b.poses()[0] == pytest.approx([0.5, 0.5, 1.0])
    cid = a._cid
    a.close()
    assert p.getConnectionInfo(physicsClientId=cid)["isConnected"] == 0
    drive(b, [[300, 300]], 10)  # the other world still works
    assert b.poses()[0, 0] > 0.5
    b.close()
    a.close()  # idempotent


def test_start_poses_clear_and_reproducible():
    arena = seed000_arena()
    a = arena.sample_start_poses(20, np.random.default_rng(11), BODY_RADIUS, BODY_OFFSET, 0.03)
    b = arena.sample_start_poses(20, np.random.default_rng(11), BODY_RADIUS, BODY_OFFSET, 0.03)
    c = arena.sample_start_poses(20, np.random.default_rng(12), BODY_RADIUS, BODY_OFFSET, 0.03)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    centres = body_centres(a)
    for x, y in centres:
        assert arena.inside(x, y)
        assert arena.distance_to_walls(x, y) >= BODY_RADIUS + 0.03 - 1e-9
    d = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    d[np.diag_indices(20)] = np.inf
    assert d.min() >= 2 * (BODY_RADIUS + 0.03) - 1e-9


# ---------------------------------------------------------------- kinematics


@pytest.mark.parametrize("units", [100, 300, -250, 500])
def test_straight_speed(units):
    w = world([[0, 0, 0.7]])
    try:
        traj = drive(w, [[units, units]], 40)  # 2 s
        disp = traj[-1, 0, :2] - np.array([0.0, 0.0])
        speed = np.hypot(*disp) / (40 * DT)
        assert speed == pytest.approx(abs(units) / UNITS_PER_MPS, rel=0.05)
        # moving along the heading (backwards for negative speeds)
        direction = math.atan2(disp[1], disp[0])
        expected = 0.7 if units > 0 else 0.7 - math.pi
        assert math.cos(direction - expected) > 0.999
        assert traj[-1, 0, 2] == pytest.approx(0.7, abs=1e-3)
    finally:
        w.close()


@pytest.mark.parametrize("left,right", [(-200, 200), (100, 300), (400, 150), (-300, 500)])
def test_turning_speed_and_arc(left, right):
    w = world([[0, 0, 0]])
    try:
        steps = 30
        traj = drive(w, [[left, right]], steps)
        theta = np.unwrap(np.concatenate(([0.0], traj[:, 0, 2])))
        omega_meas = (theta[-1] - theta[0]) / (steps * DT)
        vl, vr = left / UNITS_PER_MPS, right / UNITS_PER_MPS
        omega = (vr - vl) / WHEEL_AXIS
        v = (vl + vr) / 2
        assert omega_meas == pytest.approx(omega, rel=0.05)
        # end pose on the ideal arc: the chord-velocity integration is exact in free space, so
        # allow only 0.5 % of the path (driving along the heading instead would be ~2 % off)
        T = steps * DT
        xe = v / omega * math.sin(omega * T)
        ye = v / omega * (1 - math.cos(omega * T))
        err = math.hypot(traj[-1, 0, 0] - xe, traj[-1, 0, 1] - ye)
        assert err <= 0.005 * abs(v) * T + 1e-4
    finally:
        w.close()


def test_speeds_clipped_to_500():
    w = world([[0, 0, 0]])
    try:
        traj = drive(w, [[2000, 2000]], 20)
        speed = traj[-1, 0, 0] / (20 * DT)
        assert speed == pytest.approx(500 / UNITS_PER_MPS, rel=0.05)
        assert w.wheel_speeds.tolist() == [[500.0, 500.0]]
    finally:
        w.close()


# ---------------------------------------------------------------- collisions


@pytest.mark.parametrize("units", [300, 500])
@pytest.mark.parametrize("substeps", [1, 2])
@pytest.mark.parametrize("heading", [0.0, 0.6])
@pytest.mark.parametrize("shape", SHAPES)
def test_robot_stops_at_outer_wall(units, substeps, heading, shape):
    # open arena: east wall's inner face at x = 1.0
    w = world([[0.6, 0.0, heading]], physics_substeps=substeps, body_shape=shape)
    try:
        traj = drive(w, [[units, units]], 120)  # 6 s: far enough to reach the wall
        reach = traj[:, 0, 0] + BODY_OFFSET * np.cos(traj[:, 0, 2]) + BODY_RADIUS
        assert reach.max() < 1.0 + 0.01  # penetration < 1 cm
        assert reach[-1] > 1.0 - 0.01  # it did arrive at the wall
        assert traj[-1, 0, 0] < 1.0
    finally:
        w.close()


@pytest.mark.parametrize("units", [300, 500])
@pytest.mark.parametrize("shape", SHAPES)
def test_no_tunnelling_through_thin_inner_wall(units, shape):
    # seed arena: free-standing 2 cm wall on y = -0.60 for x in [-0.4, 0.4]; approach from the
    # south
    arena = seed000_arena()
    w = world([[0.0, -0.9, math.pi / 2]], arena=arena, body_shape=shape)
    try:
        traj = drive(w, [[units, units]], 120)
        reach = traj[:, 0, 1] + BODY_OFFSET * np.sin(traj[:, 0, 2]) + BODY_RADIUS
        face = -0.60 - 0.01
        assert reach.max() < face + 0.01
        assert reach[-1] > face - 0.01
        assert np.all(traj[:, 0, 1] < -0.61)  # stays on the near side
    finally:
        w.close()


@pytest.mark.parametrize("shape", SHAPES)
def test_head_on_robots_collide(shape):
    w = world([[-0.3, 0.0, 0.0], [0.3, 0.0, math.pi]], body_shape=shape)
    try:
        traj = drive(w, [[300, 300], [300, 300]], 100)
        c = np.stack([body_centres(t) for t in traj])
        gap = np.hypot(*(c[:, 0] - c[:, 1]).T)
        assert gap.min() > 2 * BODY_RADIUS - 0.005
        assert np.all(c[:, 0, 0] < c[:, 1, 0])  # never passed through each other
        assert gap[-1] < 2 * BODY_RADIUS + 0.01  # they did meet (and stay pressed together)
    finally:
        w.close()


def test_robot_pushes_another():
    w = world([[-0.3, 0.0, 0.0], [0.0, 0.0, 0.0]])
    try:
        traj = drive(w, [[400, 400], [0, 0]], 80)
        c = np.stack([body_centres(t) for t in traj])
        gap = np.hypot(*(c[:, 0] - c[:, 1]).T)
        assert gap.min() > 2 * BODY_RADIUS - 0.005
        assert traj[-1, 1, 0] > 0.05  # the idle robot was pushed forward
    finally:
        w.close()


@pytest.mark.parametrize("shape", SHAPES)
def test_long_swarm_run_stays_finite_upright_and_inside(shape):
    arena = seed000_arena()
    w = PyBulletWorld(6, DT, np.random.default_rng(5), ir_noise_sd=10.0, body_shape=shape)
    rng = np.random.default_rng(6)
    try:
        min_gap = np.inf
        min_wall = np.inf
        for k in range(2400):  # 2 simulated minutes
            if k % 20 == 0:
                sp = rng.uniform(-500, 500, (6, 2))
                sp[:2] = [[500, -500], [-500, 500]]  # two robots spin on the spot at full speed
                if k % 200 == 0:
                    sp[2:] = 500  # the rest drive straight into whatever is ahead
            w.set_wheel_speeds(sp)
            w.step()
            if k % 5 == 0:
                poses = w.poses()
                assert np.all(np.isfinite(poses))
                c = body_centres(poses)
                d = np.hypot(*(c[:, None] - c[None]).transpose(2, 0, 1))
                d[np.diag_indices(6)] = np.inf
                min_gap = min(min_gap, d.min())
                min_wall = min(min_wall, min(arena.distance_to_walls(x, y) for x, y in c))
                assert all(arena.inside(x, y) for x, y in poses[:, :2])
        for b in w._bodies:
            (x, y, z), q = p.getBasePositionAndOrientation(b, physicsClientId=w._cid)
            roll, pitch, _ = p.getEulerFromQuaternion(q)
            assert abs(z - BODY_Z) < 1e-3
            assert abs(roll) < 1e-2 and abs(pitch) < 1e-2
        assert min_gap > 2 * BODY_RADIUS - 0.01
        assert min_wall > BODY_RADIUS - 0.01
        assert np.all(np.isfinite(w.read_proximity()))
        assert w.read_proximity().max() > 0  # they did meet walls / each other
    finally:
        w.close()


# ---------------------------------------------------------------- input validation


def test_bad_wheel_speeds_rejected():
    w = world([[0, 0, 0], [0.5, 0, 0]])
    try:
        w.set_wheel_speeds([[100, 100], [50, 50]])
        for bad in ([100, 100], np.zeros((2, 3)), np.zeros((3, 2)), np.zeros((2, 2, 1))):
            with pytest.raises(ValueError):
                w.set_wheel_speeds(bad)
        for bad in ([[np.nan, 0], [0, 0]], [[0, 0], [0, np.inf]]):
            with pytest.raises(ValueError):
                w.set_wheel_speeds(np.array(bad))
        with pytest.raises(ValueError):
            w.set_wheel_speeds([["a", "b"], ["c", "d"]])
        assert w.wheel_speeds.tolist() == [[100, 100], [50, 50]]  # unchanged by the rejects
        traj = drive(w, w.wheel_speeds, 10)
        assert np.all(np.isfinite(traj))
    finally:
        w.close()


def test_bad_construction_rejected():
    with pytest.raises(ValueError):
        PyBulletWorld(0, DT, np.random.default_rng(0))
    with pytest.raises(ValueError):
        PyBulletWorld(2, DT, np.random.default_rng(0), start_poses=np.zeros((3, 3)))
    # the world's own fields are validated once, by its config section, not by the world again
    with pytest.raises(ConfigError, match="world.sensing"):
        config_from_dict({"world": {"sensing": "sonar"}})
    with pytest.raises(ConfigError, match="world.body_shape"):
        config_from_dict({"world": {"body_shape": "cube"}})


# ---------------------------------------------------------------- IR sensing


@pytest.mark.parametrize("sensing", ["analytic", "raytest"])
def test_ir_rises_approaching_wall(sensing):
    w = world([[0, 0, 0]], sensing=sensing)
    try:
        # centre sensor to the east wall (x = 1.0); from 1 cm out (the table saturates below 1 cm)
        gaps = np.arange(0.01, 0.16, 0.005)
        readings = []
        for g in gaps:
            w.set_pose(0, 1.0 - 0.08 - g, 0.0, 0.0)
            readings.append(w.refresh_sensors()[0])
        readings = np.array(readings)
        centre = readings[:, CENTER]
        assert np.all(np.diff(centre) <= 0)  # rises as the distance shrinks
        assert centre[0] > 4000
        assert centre[gaps < 0.09].min() > 1000
        assert np.all(readings[gaps > 0.1] == 0)
        assert np.all(readings[:, REAR] == 0)
    finally:
        w.close()


@pytest.mark.parametrize("sensing", ["analytic", "raytest"])
def test_rear_sensors_see_wall_behind(sensing):
    w = world([[0, 0, 0]], sensing=sensing)
    try:
        # heading +x, west wall (x = -1.0) 2 cm behind the rear sensors (x = -0.03 in the body)
        w.set_pose(0, -1.0 + 0.03 + 0.02, 0.0, 0.0)
        r = w.refresh_sensors()[0]
        assert np.all(r[REAR] > 3500)
        assert np.all(r[FRONT] == 0)
        w.set_pose(0, 0.0, 0.0, 0.0)
        assert np.all(w.refresh_sensors()[0] == 0)  # far from everything
    finally:
        w.close()


@pytest.mark.parametrize("sensing", ["analytic", "raytest"])
def test_sensors_see_other_robots(sensing):
    # robot 1's body directly ahead of robot 0, its rim 3 cm from robot 0's centre sensor (x =
    # 0.08);
    # robot 1 faces +y so none of its sensors points back at robot 0
    cx = 0.08 + 0.03 + BODY_RADIUS
    w = world([[0, 0, 0], [cx, -BODY_OFFSET, math.pi / 2]], sensing=sensing)
    try:
        r = w.refresh_sensors()
        assert r[0, CENTER] == pytest.approx(3515, abs=60)  # 3 cm on the table
        assert np.all(r[1] == 0)  # robot 0 is behind robot 1's rear, out of range at that angle
    finally:
        w.close()


def _static_scene():
    """Six robots near walls, corners, an inner wall's end and each other (no grazing rays)."""
    poses = np.array(
        [
            [0.90, 0.0, 0.0],  # facing the east wall, 1.8 cm from it
            [-0.90, 1.15, 2.4],  # nose into the north-west corner
            [0.46, -0.68, 1.3],  # just below the free-standing wall's east end
            [0.0, 0.0, 0.0],  # a pair facing each other, 2.7 cm apart
            [0.19, 0.02, math.pi],
            [0.3, 0.22, -0.5],  # back to the dividing wall
        ]
    )
    arena = seed000_arena()
    c = body_centres(poses)
    assert min(arena.distance_to_walls(x, y) for x, y in c) > BODY_RADIUS + 0.005
    d = np.hypot(*(c[:, None] - c[None]).transpose(2, 0, 1)) + np.eye(6)
    assert d.min() > 2 * BODY_RADIUS + 0.005
    return poses


@pytest.mark.parametrize("shape", SHAPES)
def test_analytic_and_raytest_agree_on_static_scene(shape):
    poses = _static_scene()
    dist = {}
    for mode in ("analytic", "raytest"):
        w = world(poses, arena=seed000_arena(), sensing=mode, body_shape=shape)
        try:
            w.refresh_sensors()
            dist[mode] = w.last_distances()
        finally:
            w.close()
    a, b = dist["analytic"], dist["raytest"]
    seen = np.isfinite(a)
    assert seen.sum() >= 12  # the scene is not trivially empty
    assert np.array_equal(seen, np.isfinite(b))
    # walls agree to float precision; pybullet's ray tests on robot bodies are ~1 mm off the exact
    # disc
    assert np.abs(a[seen] - b[seen]).max() < 0.0025


def test_analytic_and_raytest_agree_on_running_swarm():
    w = PyBulletWorld(6, DT, np.random.default_rng(2), ir_noise_sd=0.0)
    rng = np.random.default_rng(3)
    buf = np.empty((6, 7))
    try:
        n = big = 0
        for k in range(1200):
            if k % 30 == 0:
                sp = rng.uniform(-500, 500, (6, 2))
            w.set_wheel_speeds(sp)
            w.step()
            if k % 2 == 1:  # right after an analytic refresh (sensor period = 2 control steps)
                w._raytest(buf)
                diff = np.abs(ir_value(w.last_distances()) - ir_value(buf))
                n += diff.size
                big += int((diff > 50).sum())
        assert big / n < 0.01
    finally:
        w.close()


def test_sensor_refresh_period():
    # driving toward the wall with noise on: values change only at each 0.1 s refresh
    w = world([[0.84, 0.0, 0.0]], ir_noise_sd=10.0, sensor_period=0.1)
    try:
        w.set_wheel_speeds([[200, 200]])
        seq = [w.read_proximity()[0, CENTER]]
        for _ in range(12):
            w.step()
            seq.append(w.read_proximity()[0, CENTER])
        seq = np.array(seq)
        assert seq[-1] > 0
        changed = seq[1:] != seq[:-1]
        # steps 1, 3, 5 ... (t = 0.05, 0.15, ...) keep the previous values
        assert not changed[0::2].any()
        assert changed[1::2][seq[2::2] > 0].all()
    finally:
        w.close()


# ---------------------------------------------------------------- determinism


def _run(seed, steps=150):
    w = PyBulletWorld(6, DT, np.random.default_rng(seed), ir_noise_sd=10.0)
    rng = np.random.default_rng(99)  # same commands for every world
    poses, prox = [w.poses()], [w.read_proximity()]
    try:
        for k in range(steps):
            if k % 25 == 0:
                sp = rng.uniform(-500, 500, (6, 2))
            w.set_wheel_speeds(sp)
            w.step()
            poses.append(w.poses())
            prox.append(w.read_proximity())
    finally:
        w.close()
    return np.array(poses), np.array(prox)


def test_deterministic_with_same_seed_and_different_with_another():
    p1, r1 = _run(21)
    p2, r2 = _run(21)
    p3, r3 = _run(22)
    assert np.array_equal(p1, p2)
    assert np.array_equal(r1, r2)
    assert r1.max() > 0  # readings were exercised, not all zero
    assert not np.allclose(p1[0], p3[0])
    assert not np.array_equal(r1, r3)


def test_noise_seeded_on_fixed_poses():
    poses = _static_scene()

    def readings(seed):
        w = PyBulletWorld(
            6,
            DT,
            np.random.default_rng(seed),
            arena=seed000_arena(),
            ir_noise_sd=10.0,
            start_poses=poses,
        )
        try:
            return np.array([w.refresh_sensors() for _ in range(5)])
        finally:
            w.close()

    a, b, c = readings(1), readings(1), readings(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    seen = a[0] > 0
    assert np.abs(a[:, seen] - c[:, seen]).max() < 100  # noise of sd 10 around the same values


def test_reset_resamples_from_rng():
    w = PyBulletWorld(4, DT, np.random.default_rng(8))
    try:
        first = w.poses()
        drive(w, np.full((4, 2), 300.0), 20)
        w.reset()
        assert w.time == 0.0
        assert not np.allclose(w.poses(), first)
        assert np.all(w.wheel_speeds == 0)
    finally:
        w.close()


def test_a_world_is_built_without_pybullet_s_banner():
    import subprocess
    import sys

    code = (
        "import numpy as np; from thymio_adapt.world import PyBulletWorld; "
        "w = PyBulletWorld(2, 0.05, np.random.default_rng(0)); print('built'); w.close()"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout == "built\n"
    assert "pybullet build time" not in out.stderr
