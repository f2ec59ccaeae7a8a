"""
The Thymio II robot model as data: geometry, wheel axis, sensor poses, speed units, IR curve.

The one place these numbers live; worlds, controllers, the HAL and the social filter take them
from :data:`THYMIO` (a :class:`~thymio_adapt.robots.model.RobotModel`). Sources:

- wheel axis 93.5 mm, wheel radius 22 mm, sensor poses: the public Thymio II URDF
  (``base_link`` = midpoint of the wheel axis, x forward, y left);
- speed units: 1 mm/s ≈ 2.93 units (the common ROS 2 Thymio driver), ±500 at most (firmware);
- IR response: the Webots ``Thymio2`` table (see :mod:`thymio_adapt.world.ir_model` for why);
- body disc (offset 22 mm, radius 60 mm): our least-squares fit through the seven sensors, see
  :data:`BODY_OFFSET`; mass 270 g (Thymio II datasheet).

May import numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from thymio_adapt.robots.model import RobotModel

#: Thymio ``prox.horizontal`` order; genome bit i switches sensor i.
SENSOR_NAMES: tuple[str, ...] = (
    "left",
    "center_left",
    "center",
    "center_right",
    "right",
    "rear_left",
    "rear_right",
)

#: (x, y, yaw) of each horizontal proximity sensor in base_link, :data:`SENSOR_NAMES` order.
SENSOR_POSES = np.array(
    [
        [0.0630, 0.0493, 0.6632],  # left
        [0.0756, 0.0261, 0.3316],  # center_left
        [0.0800, 0.0000, 0.0000],  # center
        [0.0756, -0.0261, -0.3316],  # center_right
        [0.0630, -0.0493, -0.6632],  # right
        [-0.0300, 0.0305, math.pi],  # rear_left
        [-0.0300, -0.0305, math.pi],  # rear_right
    ],
    dtype=np.float64,
)
SENSOR_POSES.setflags(write=False)

WHEEL_AXIS = 0.0935  # m, distance between the wheels
WHEEL_RADIUS = 0.022  # m (documentation only: speeds are commanded as ground speeds)
#: Thymio speed units per m/s: 1 mm/s ≈ 2.93 units, so 300 units ≈ 0.1024 m/s.
SPEED_UNITS_PER_MPS = 2930.0
MAX_SPEED_UNITS = 500.0

#: Body disc centre, ahead of the wheel axis [m], and radius [m].
#:
#: The real Thymio is a rounded box 11 cm wide whose front arc carries five sensors and whose flat
#: back carries two; its plan view spans x ∈ [−0.03, 0.08] (rear sensors to centre sensor). We
#: model it as one disc (a cylinder in 3-D) whose rim passes through the sensors: the least-squares
#: circle centred on the x axis through the seven sensor positions has its centre at x = 0.022 m
#: and mean radius 0.0607 m (sensor-to-rim deviations −2 … +4 mm: centre sensor 2 mm inside, the
#: left/right ones 3.7 mm outside). We round the radius to 0.060 m -- 12 cm across, 1 cm wider than
#: the real robot and slightly longer (−0.038 … 0.082 m), a compromise that keeps every sensor
#: within 4 mm of the rim, so a sensor touching a wall reads (nearly) the table's contact value.
BODY_OFFSET = 0.022
BODY_RADIUS = 0.060
#: Height of the body (a cylinder body spans z ∈ [0.005, 0.045] in the pybullet world).
BODY_HEIGHT = 0.040
MASS = 0.27  # kg (Thymio II ≈ 270 g)

#: IR table distances [m] (Webots Thymio2: 0…9 cm, then 0 at 9.33 cm).
TABLE_DISTANCE = np.array(
    [0.00, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.0933], dtype=np.float64
)
#: Raw ``prox.horizontal`` values at :data:`TABLE_DISTANCE`.
TABLE_VALUE = np.array(
    [4235.0, 4279.0, 4139.0, 3515.0, 2965.0, 2570.0, 2248.0, 1941.0, 1597.0, 1195.0, 0.0],
    dtype=np.float64,
)
#: Beyond this distance [m] a sensor reads 0.
MAX_RANGE = float(TABLE_DISTANCE[-1])
#: Largest noise-free value in the table.
MAX_VALUE = float(TABLE_VALUE.max())

THYMIO = RobotModel(
    name="thymio",
    sensor_names=SENSOR_NAMES,
    sensor_poses=SENSOR_POSES,
    wheel_axis=WHEEL_AXIS,
    wheel_radius=WHEEL_RADIUS,
    speed_units_per_mps=SPEED_UNITS_PER_MPS,
    max_speed_units=MAX_SPEED_UNITS,
    body_offset=BODY_OFFSET,
    body_radius=BODY_RADIUS,
    body_height=BODY_HEIGHT,
    mass=MASS,
    ir_distance=TABLE_DISTANCE,
    ir_value=TABLE_VALUE,
)

from thymio_adapt.robots import register_robot  # noqa: E402

register_robot(THYMIO)
