"""
Thymio II horizontal proximity sensor: distance → raw ``prox.horizontal`` value, plus noise.

Which public model, and why
---------------------------
Two public simulators model the Thymio's horizontal IR sensors:

* **Webots** (``Thymio2`` proto): a lookup table, linearly interpolated, mapping the distance to
  the obstacle to a raw value: 0/1/2/3/4/5/6/7/8/9 cm → 4235/4279/4139/3515/2965/2570/2248/1941/
  1597/1195, and 0 beyond 9.33 cm.
* **Enki**: the closed form v = m·(c − x0²)/(x² − 2·x0·x + c), m = 4505, c = 73, x0 = 0.03 (x in
  cm), which never reaches 0 (it still gives ≈ 340 at 14 cm) and needs an artificial range cut.

We use the **Webots table**. It was fitted to the real robot, whose sensors see roughly 10 cm, and
it ends at a finite range of its own (9.33 cm) -- no extra cut-off parameter to invent. The ROS 2
driver's "valid range" of 2.15–14 cm describes distance readings, not raw values, and is not used.
Webots interpolates linearly between table rows, so between 9 cm (1195) and 9.33 cm the value
falls linearly to 0 (the table's last row is (9.33 cm, 0)); beyond it the sensor reads 0. The small
dip below 1 cm (4235 at contact vs 4279 at 1 cm) is the real sensor's saturation, kept as is.

Noise: Gaussian with standard deviation ``world.ir_noise_sd`` raw units, drawn from the
world's seeded generator, and the result clipped to ≥ 0. An out-of-range reading (exactly 0) gets
no noise, as on the robot, where no reflected light means a flat 0. Values are rounded to integers
like the firmware's.

The table itself is robot data (:mod:`thymio_adapt.robots.thymio`); this module holds the numba
kernels that apply a table. May import numpy, numba and :mod:`thymio_adapt.robots`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from thymio_adapt.robots.thymio import (  # noqa: F401
    MAX_RANGE,
    MAX_VALUE,
    TABLE_DISTANCE,
    TABLE_VALUE,
)


@njit(cache=True)
def _interp(d: float, xs: np.ndarray, ys: np.ndarray) -> float:
    if d <= xs[0]:
        return ys[0]
    n = xs.shape[0]
    if d >= xs[n - 1]:
        return 0.0
    # table is tiny (11 rows): linear scan beats bisection
    k = 1
    while xs[k] < d:
        k += 1
    x0 = xs[k - 1]
    x1 = xs[k]
    return ys[k - 1] + (ys[k] - ys[k - 1]) * (d - x0) / (x1 - x0)


@njit(cache=True)
def distances_to_values(
    distances: np.ndarray,
    noise: np.ndarray,
    noise_sd: float,
    xs: np.ndarray,
    ys: np.ndarray,
    out: np.ndarray,
) -> None:
    """
    ``out[i, j] = round(max(0, table(d) + sd·noise))`` for in-range d, else 0 (all 2-D, in place).

    ``noise`` holds standard-normal draws of the same shape (ignored where the reading is 0).
    A distance of +inf (nothing hit) reads 0.
    """
    n, m = distances.shape
    for i in range(n):
        for j in range(m):
            v = _interp(distances[i, j], xs, ys)
            if v > 0.0:
                v += noise_sd * noise[i, j]
                if v < 0.0:
                    v = 0.0
                v = np.rint(v)
            out[i, j] = v


def ir_value(
    distance, noise_sd: float = 0.0, rng: np.random.Generator | None = None
) -> np.ndarray:
    """
    Raw value(s) for obstacle distance(s) in metres (array-like; inf = nothing in range).

    Without ``rng`` (or with ``noise_sd == 0``) the result is the noise-free interpolated table,
    not rounded, so it can be compared with the table directly.
    """
    d = np.asarray(distance, dtype=np.float64)
    if np.any(np.isnan(d)):
        raise ValueError("distance contains NaN")
    if rng is None or noise_sd == 0.0:
        v = np.interp(d, TABLE_DISTANCE, TABLE_VALUE, right=0.0)
        return np.where(d >= MAX_RANGE, 0.0, v)
    if noise_sd < 0.0:
        raise ValueError(f"noise_sd must be >= 0, got {noise_sd}")
    d2 = np.ascontiguousarray(d.reshape(1, -1))
    out = np.empty_like(d2)
    distances_to_values(
        d2, rng.standard_normal(d2.shape), float(noise_sd), TABLE_DISTANCE, TABLE_VALUE, out
    )
    return out.reshape(d.shape)
