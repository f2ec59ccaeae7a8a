"""The IR response curve and its noise (thymio_adapt.world.ir_model)."""

import numpy as np
import pytest

from thymio_adapt.world import ir_model
from thymio_adapt.world.ir_model import MAX_RANGE, distances_to_values, ir_value

# Webots Thymio2 table (published numbers, independent of our implementation)
WEBOTS_CM = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
WEBOTS_VALUE = [4235, 4279, 4139, 3515, 2965, 2570, 2248, 1941, 1597, 1195]


def test_table_points_reproduced():
    d = np.array(WEBOTS_CM) / 100.0
    assert ir_value(d) == pytest.approx(np.array(WEBOTS_VALUE, dtype=float))


def test_linear_between_table_points():
    # halfway between 3 cm (3515) and 4 cm (2965)
    assert float(ir_value(0.035)) == pytest.approx((3515 + 2965) / 2)


def test_monotone_decreasing_beyond_one_cm_and_zero_out_of_range():
    d = np.linspace(0.01, 0.12, 500)
    v = ir_value(d)
    assert np.all(np.diff(v) <= 1e-9)
    assert v[0] > 4000
    assert np.all(v[d >= 0.0934] == 0.0)
    assert np.all(v[d < 0.093] > 0.0)
    assert float(ir_value(np.inf)) == 0.0
    assert MAX_RANGE == pytest.approx(0.0933)


def test_nan_distance_rejected():
    with pytest.raises(ValueError):
        ir_value([0.05, np.nan])


def test_noise_sd_and_no_noise_on_zero():
    rng = np.random.default_rng(3)
    d = np.full(20000, 0.05)  # 2570 nominal
    v = ir_value(d, noise_sd=25.0, rng=rng)
    assert v.mean() == pytest.approx(2570, abs=1.5)
    assert v.std() == pytest.approx(25.0, rel=0.05)
    assert np.all(v == np.rint(v))  # integer raw values
    far = ir_value(np.full(1000, 0.2), noise_sd=25.0, rng=rng)
    assert np.all(far == 0.0)


def test_noise_clipped_at_zero():
    rng = np.random.default_rng(4)
    d = np.full(5000, 0.0932)  # nominal value a few dozen units
    nominal = float(ir_value(0.0932))
    assert 0 < nominal < 100
    v = ir_value(d, noise_sd=200.0, rng=rng)
    assert np.all(v >= 0.0)
    assert np.any(v == 0.0) and np.any(v > nominal)


def test_noise_deterministic_per_seed():
    d = np.linspace(0.0, 0.1, 50)
    a = ir_value(d, 10.0, np.random.default_rng(7))
    b = ir_value(d, 10.0, np.random.default_rng(7))
    c = ir_value(d, 10.0, np.random.default_rng(8))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_kernel_in_place_2d():
    d = np.array([[0.0, 0.02, np.inf], [0.09, 0.05, 1.0]])
    out = np.full(d.shape, -1.0)
    distances_to_values(
        d, np.zeros(d.shape), 0.0, ir_model.TABLE_DISTANCE, ir_model.TABLE_VALUE, out
    )
    assert out.tolist() == [[4235.0, 4139.0, 0.0], [1195.0, 2570.0, 0.0]]
