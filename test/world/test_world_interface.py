"""
Every world backend through the WorldBackend interface only.

Backends: conftest.WORLD_BACKENDS.
"""

from collections.abc import Mapping

import numpy as np
import pytest

from thymio_adapt.world import WorldBackend

DT = 0.05


def test_implements_the_interface_with_robot_shaped_arrays(world_backend):
    w = world_backend(3, seed=1)
    assert isinstance(w, WorldBackend)
    assert w.n_robots == 3 and w.control_period == DT and w.time == 0.0
    assert w.poses().shape == (3, 3)
    assert w.read_proximity().shape == (3, 7)
    assert isinstance(w.events(), Mapping)
    w.step()
    w.step()
    assert w.time == pytest.approx(2 * DT)
    assert all(np.shape(v) == (3,) for v in w.events().values())


def test_driving_forward_moves_along_the_heading_and_spinning_does_not(world_backend):
    w = world_backend(2, start_poses=[[0.0, -0.9, 0.0], [0.6, -0.9, np.pi / 2]])
    before = w.poses()
    w.set_wheel_speeds([[300.0, 300.0], [200.0, -200.0]])
    for _ in range(20):
        w.step()
    after = w.poses()
    assert after[0, 0] - before[0, 0] == pytest.approx(300 / 2930 * 20 * DT, rel=0.02)
    assert abs(after[0, 1] - before[0, 1]) < 1e-3
    assert (
        np.hypot(*(after[1, :2] - before[1, :2])) < 1e-3 and abs(after[1, 2] - before[1, 2]) > 0.5
    )


def test_bad_wheel_speeds_are_refused(world_backend):
    w = world_backend(2)
    for bad in (np.zeros((3, 2)), [[np.nan, 0.0], [0.0, 0.0]]):
        with pytest.raises(ValueError):
            w.set_wheel_speeds(bad)


def test_sensors_see_a_wall_ahead(world_backend):
    w = world_backend(
        1, start_poses=[[0.0, 1.25 - 0.30, np.pi / 2]], ir_noise_sd=0.0
    )  # facing the north wall
    w.set_wheel_speeds([[200.0, 200.0]])
    readings = []
    for _ in range(60):
        w.step()
        readings.append(w.read_proximity()[0, 2])
    assert readings[0] == 0.0 and max(readings) > 3000


def test_same_seed_same_world_other_seed_differs(world_backend):
    def run(seed):
        w = world_backend(4, seed=seed)
        rng = np.random.default_rng(3)
        out = [w.poses()]
        for k in range(60):
            if k % 20 == 0:
                w.set_wheel_speeds(rng.uniform(-400, 400, (4, 2)))
            w.step()
            out.append(np.c_[w.poses(), w.read_proximity()])
        return out[0], np.array(out[1:])

    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])
