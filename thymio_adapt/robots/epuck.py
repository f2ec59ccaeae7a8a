"""
The e-puck of seed 001 as data, with the numbers of the seed's own simulator set-up.

Seed 001 ran JBotEvolver (``ci-group/ECAL_SocialLearning``); where the paper gives no number the
original code decides. Each constant names its source: "paper" (seed 001 sec. 3.1), a file of the
original code (paths relative to that repository), or "our choice".

Where paper and code disagree
-----------------------------
* Body size: the paper says 7 cm (the real e-puck). ``EvolutionAutomator/forage.conf`` sets no
  radius, so the code ran JBotEvolver's default robot, radius 0.05 m
  (``JBotSim/src/simulation/robot/Robot.java``). We follow the paper (:data:`BODY_RADIUS` 0.035 m);
  :data:`JBOT_DEFAULT_RADIUS` keeps the code's value for anyone who wants it.
* Wheel axis: JBotEvolver's ``DifferentialDriveRobot`` puts the wheels one body diameter apart
  (``distancewheels`` defaults to the shape's diameter), so with the paper's body, 0.07 m (the real
  e-puck has 53 mm).
* IR range: the paper says "about 10 % of the arena width"; the code has 0.3 m in a 4 m arena
  (7.5 %). We take the code's 0.3 m.

The JBotEvolver IR model (``JBotSim/src/simulation/robot/sensors/WallRaySensor.java``): 8 sensors
at 0°, 45°, …, 315° on the body rim (``ConeTypeSensor.setupPositions``: evenly spaced when no
angles are given), each an opening cone of 30° sampled by 7 rays (``numberofrays`` default 7,
forced odd); a ray hitting a wall at distance d < range reads (range − d)/range, the sensor reads
the mean over its rays. The readings carry no noise (the noise term is commented out in
``ConeTypeSensor``); the wheels do: each wheel speed is multiplied by (1 + 0.05·N(0, 1)) every step
before clipping (``TwoWheelActuator.NOISESTDEV``).

May import numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from thymio_adapt.robots.model import RobotModel

#: Body radius [m]: paper, "small (7 cm) differential drive wheeled mobile robot".
BODY_RADIUS = 0.035
#: The radius the original code actually simulated (JBotSim/src/simulation/robot/Robot.java
#: default).
JBOT_DEFAULT_RADIUS = 0.05
#: Body disc centre ahead of the wheel axis [m]: JBotEvolver robots are discs centred on the axis.
BODY_OFFSET = 0.0
#: Distance between the wheels [m]: DifferentialDriveRobot.java, ``distancewheels`` = body
#: diameter.
WHEEL_AXIS = 2 * BODY_RADIUS
#: Wheel radius [m]: e-puck datasheet (41 mm wheels); documentation only, speeds are ground speeds.
WHEEL_RADIUS = 0.0205
#: Speed unit: m/s of ground speed per wheel (JBotEvolver's ``setWheelSpeed`` takes m/s).
SPEED_UNITS_PER_MPS = 1.0
#: Max wheel speed [m/s]: EvolutionAutomator/forage.conf, TwoWheelActuator ``maxspeed=0.2``.
MAX_SPEED = 0.2
#: Multiplicative wheel-speed noise SD: JBotSim/.../actuators/TwoWheelActuator.java NOISESTDEV =
#: 0.05.
WHEEL_NOISE_SD = 0.05
#: Body height [m] and mass [kg]: e-puck datasheet (documentation only in a planar world).
BODY_HEIGHT = 0.05
MASS = 0.15

#: Number of IR sensors: paper ("8 infrared proximity sensors"); forage.conf ``numbersensors=8``.
N_IR = 8
#: IR range [m]: forage.conf, WallRaySensor ``range=0.3``.
IR_RANGE = 0.3
#: Opening of each IR sensor's cone [rad]: forage.conf, WallRaySensor ``angle=30``.
IR_CONE = math.radians(30.0)
#: Rays per IR sensor: WallRaySensor.java ``numberOfRays = 7`` (not set in forage.conf).
IR_RAYS = 7
#: Additive IR noise SD: none in the original code (ConeTypeSensor.java: noise commented out).
IR_NOISE_SD = 0.0

SENSOR_NAMES: tuple[str, ...] = tuple(f"ir{i}" for i in range(N_IR))
#: Sensor i at angle i·45° (counter-clockwise from the front) on the rim:
#: ConeTypeSensor.setupPositions and WallRaySensor.updateCones (sensor position = centre +
#: radius·(cos, sin) of its angle).
_ANGLES = np.arange(N_IR) * (2 * math.pi / N_IR)
_ANGLES = np.where(_ANGLES > math.pi, _ANGLES - 2 * math.pi, _ANGLES)
SENSOR_POSES = np.stack(
    (BODY_OFFSET + BODY_RADIUS * np.cos(_ANGLES), BODY_RADIUS * np.sin(_ANGLES), _ANGLES), axis=1
)
SENSOR_POSES.setflags(write=False)

#: Reading vs distance along one ray: (range − d)/range
#: (WallRaySensor.calculateContributionToSensor).
IR_DISTANCE = np.array([0.0, IR_RANGE])
IR_VALUE = np.array([1.0, 0.0])
IR_DISTANCE.setflags(write=False)
IR_VALUE.setflags(write=False)

EPUCK = RobotModel(
    name="epuck",
    sensor_names=SENSOR_NAMES,
    sensor_poses=SENSOR_POSES,
    wheel_axis=WHEEL_AXIS,
    wheel_radius=WHEEL_RADIUS,
    speed_units_per_mps=SPEED_UNITS_PER_MPS,
    max_speed_units=MAX_SPEED,
    body_offset=BODY_OFFSET,
    body_radius=BODY_RADIUS,
    body_height=BODY_HEIGHT,
    mass=MASS,
    ir_distance=IR_DISTANCE,
    ir_value=IR_VALUE,
)

from thymio_adapt.robots import register_robot  # noqa: E402

register_robot(EPUCK)
