"""
A swarm of Thymio II robots in a pybullet arena (DIRECT mode, no gravity, kinematic bases).

How the physics is driven
-------------------------
Each robot is one dynamic body (maximal coordinates) whose collision shape is a disc in plan view:
a sphere (default) or a cylinder, see ``BODY_SHAPES``. Gravity is off and there is no floor: the
robots float at a fixed height and only touch walls and each other. Once per control period the
world sets every base velocity (``resetBaseVelocity``) from the held wheel speeds and then runs
``physics_substeps`` physics steps of ``control_period / physics_substeps`` seconds; the contact
solver alone stops robots at walls and lets them push each other.

Differential drive: v = (v_l + v_r)/2, ω = (v_r − v_l)/axis. The exact pose after T seconds on
that arc is reached by a *straight* move along the arc's chord -- direction θ + ωT/2, speed
v·sinc(ωT/2) -- while the body turns at ω; so that is the linear velocity we set (using plain θ
would make the path lag the heading by up to ωT/2, 12° at full spin). Linear and angular damping
are 0, so in free space the end pose is exact.

Staying upright: contacts are horizontal (bodies and walls overlap in height, all centred on the
same plane), every robot gets a large isotropic inertia so off-centre contacts barely rotate it,
and after each control step any drift of z, roll or pitch beyond 1e-4 is reset. ``mass=`` is
always passed to ``changeDynamics`` -- without it a maximal-coordinates body is given mass 0 and
the world turns NaN; poses are checked for finiteness every step (FloatingPointError).

Sensors ------- Horizontal IR sensors at the robot model's sensor poses (the Thymio's seven,
``robots.thymio.SENSOR_NAMES`` order), the distance → value curve of :mod:`.ir_model`. Readings
refresh every ``sensor_period`` of simulated time (the real ``prox.horizontal`` refreshes at 10 Hz
while the controller steps every 0.05 s): ``read_proximity`` returns the values of the last
refresh. Two ways to measure distances:

* ``"analytic"`` (default): :func:`.raycast.cast_sensors`, numba ray vs wall-box / robot-disc on
  the poses pybullet returns (a few µs for 6 robots).
* ``"raytest"``: pybullet ``rayTestBatch``. Each ray starts ``RAY_INSET`` (1 cm) behind its sensor,
  inside the robot's own convex body -- a ray never reports the body it starts in, which excludes
  the robot itself -- and that inset is subtracted from the hit distance.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from thymio_adapt.robots.model import RobotModel
from thymio_adapt.robots.thymio import THYMIO
from thymio_adapt.world import ir_model, raycast
from thymio_adapt.world.arena import Arena, make_arena
from thymio_adapt.world.pybullet_quiet import import_pybullet

p = import_pybullet()

# The robot (geometry, sensors, speed units, IR curve) is data: a RobotModel, default the Thymio II
# (thymio_adapt.robots.thymio). What follows are choices of this simulation.

#: Collision shapes of the body disc. ``"sphere"`` (default): a sphere of ``the robot's body radius
#: centred on the body plane z = ``BODY_Z``. Robots never leave that plane and every wall is
#: vertical and spans it (walls 0…5 cm, plane at 2.5 cm), so every contact -- sphere–box or
#: sphere–sphere -- lies on the sphere's equator: penetration depth and horizontal normal are
#: exactly those of a cylinder of the same radius, and a horizontal sensor ray at z = ``BODY_Z``
#: meets the same circle. Bullet's sphere contacts and ray tests are closed-form, while cylinder
#: ones run GJK/EPA: with six robots pressed against walls the sphere world steps ≈ 1.4× faster and
#: its ray tests are exact. ``"cylinder"`` is kept for comparison.
BODY_SHAPES = ("sphere", "cylinder")
#: Height of the body's centre (and its centre of mass, and of the sensor rays) above the floor.
BODY_Z = 0.025
SENSOR_Z = BODY_Z
#: Large isotropic inertia [kg m²] (real ≈ 5e-4) so spinning and contacts don't topple or twist.
INERTIA = 1.0
#: Rays of the "raytest" mode start this far behind the sensor, inside the own body.
RAY_INSET = 0.01
#: pybullet takes at most this many rays per rayTestBatch call.
MAX_RAYS_PER_BATCH = 16384

_UPRIGHT_TOL = 1e-4
_EPS_T = 1e-9


#: the range a robot's wheel or sensor gain is clipped to
GAIN_RANGE = (0.5, 1.5)


def robot_gains(
    rng: np.random.Generator, n: int, k: int, wheel_sd: float, ir_sd: float
) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(n, 2)`` wheel and ``(n, k)`` sensor gains, 1 + N(0, sd) each, clipped to GAIN_RANGE.

    Drawn from a child of ``rng`` (``rng.spawn``) only when an sd is above 0, so start poses and
    sensor noise are the same draws as with identical robots; both sets are always drawn, so the
    wheel gains do not depend on whether the sensors differ too.
    """
    if wheel_sd == 0.0 and ir_sd == 0.0:
        return np.ones((n, 2)), np.ones((n, k))
    child = rng.spawn(1)[0]
    wheel, ir = child.standard_normal((n, 2)), child.standard_normal((n, k))
    return (
        np.clip(1.0 + wheel_sd * wheel, *GAIN_RANGE),
        np.clip(1.0 + ir_sd * ir, *GAIN_RANGE),
    )


@njit(cache=True)
def wheel_kinematics(speeds, period, max_units, units_per_mps, axis, out):
    """
    Validate and convert left/right speed units into wheel kinematics.

    Validate and convert (n, 2) left/right speed units into ``out`` (n, 4) rows ``v [m/s], ω
    [rad/s], chord speed, half turn ωT/2`` after clipping to ±``max_units`` (``units_per_mps``
    units per m/s, wheels ``axis`` m apart).

    Returns False, without touching ``out``, when any speed is NaN or infinite.
    """
    n = speeds.shape[0]
    for i in range(n):
        for k in range(2):
            if not math.isfinite(speeds[i, k]):
                return False
    for i in range(n):
        left = min(max(speeds[i, 0], -max_units), max_units) / units_per_mps
        right = min(max(speeds[i, 1], -max_units), max_units) / units_per_mps
        v = 0.5 * (left + right)
        w = (right - left) / axis
        h = 0.5 * w * period
        out[i, 0] = v
        out[i, 1] = w
        out[i, 2] = v * (math.sin(h) / h if h != 0.0 else 1.0)
        out[i, 3] = h
    return True


def _yaw_quat(theta: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta))


class PyBulletWorld:
    """
    ``n_robots`` robots of one robot model in an arena.

    ``n_robots`` robots of one :class:`~thymio_adapt.robots.RobotModel` (default the Thymio II) in
    an arena; implements :class:`thymio_adapt.world.base.WorldBackend`.

    Arguments after ``rng`` mirror :class:`~thymio_adapt.world.sections.PyBulletWorldConfig`, which
    validates them (the world does not check them again); ``arena`` may be a name or an
    :class:`~.arena.Arena`. ``start_poses`` (n, 3) overrides the random start poses (which are
    otherwise drawn from ``rng``). ``rng`` also draws all sensor noise.
    """

    def __init__(
        self,
        n_robots: int,
        control_period: float = 0.05,
        rng: np.random.Generator | None = None,
        *,
        robot: RobotModel = THYMIO,
        arena: str | Arena = "seed000",
        physics_substeps: int = 2,
        sensor_period: float = 0.1,
        sensing: str = "analytic",
        ir_noise_sd: float = 10.0,
        wheel_gain_sd: float = 0.0,
        ir_gain_sd: float = 0.0,
        body_shape: str = "sphere",
        start_poses: np.ndarray | None = None,
        start_clearance: float = 0.03,
    ) -> None:
        if int(n_robots) != n_robots or n_robots < 1:
            raise ValueError(f"n_robots must be a positive integer, got {n_robots!r}")
        self.robot = robot
        self.body_radius = float(robot.body_radius)
        self.body_offset = float(robot.body_offset)
        self.n_sensors = robot.n_sensors
        self._sensor_poses = np.array(robot.sensor_poses, dtype=np.float64)  # writable, contiguous
        self._ir_distance = np.array(robot.ir_distance, dtype=np.float64)
        self._ir_value = np.array(robot.ir_value, dtype=np.float64)
        self._ir_range = float(robot.ir_max_range)
        self._max_units = float(robot.max_speed_units)
        self._units_per_mps = float(robot.speed_units_per_mps)
        self._axis = float(robot.wheel_axis)
        self.body_shape = body_shape
        self.n_robots = int(n_robots)
        self.control_period = float(control_period)
        self.physics_substeps = int(physics_substeps)
        self.physics_dt = self.control_period / self.physics_substeps
        self.sensor_period = float(sensor_period)
        self.sensing = sensing
        self.ir_noise_sd = float(ir_noise_sd)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.arena = arena if isinstance(arena, Arena) else make_arena(arena)
        self.start_clearance = float(start_clearance)
        self._walls = self.arena.wall_boxes()
        self._check_ray_insets()

        n, k = self.n_robots, self.n_sensors
        self._kin = np.zeros((n, 4))
        self._speeds = np.zeros((n, 2))
        self._chord = [0.0] * n
        self._half = [0.0] * n
        self._omega = [0.0] * n
        self._theta = [0.0] * n
        self._poses = np.zeros((n, 3))
        self._dist = np.full((n, k), np.inf)
        self._prox = np.zeros((n, k))
        self._noise = np.zeros((n, k))
        #: how each robot differs: its wheels' and its sensors' gains (ones: identical robots)
        self.wheel_gains, self.ir_gains = robot_gains(
            self.rng, n, k, float(wheel_gain_sd), float(ir_gain_sd)
        )
        self._same_wheels = bool(np.all(self.wheel_gains == 1.0))
        self._same_sensors = bool(np.all(self.ir_gains == 1.0))
        self._steps = 0
        self._next_refresh = 0
        #: how many times a robot's z / roll / pitch drift had to be reset (diagnostics)
        self.upright_resets = 0
        self._bodies: list[int] = []

        self._cid = p.connect(p.DIRECT)
        if self._cid < 0:
            raise RuntimeError("pybullet: cannot connect a DIRECT client")
        try:
            self._build()
            if start_poses is None:
                start_poses = self.sample_start_poses()
            self._place(np.asarray(start_poses, dtype=np.float64))
            self._warm_up()
            self._refresh()
        except BaseException:
            self.close()
            raise

    @classmethod
    def from_config(
        cls,
        world,
        n_robots: int,
        control_period: float,
        rng: np.random.Generator,
        robot: RobotModel = THYMIO,
        **kwargs,
    ) -> "PyBulletWorld":
        """Build from a validated :class:`~thymio_adapt.world.sections.PyBulletWorldConfig`."""
        return cls(
            n_robots,
            control_period,
            rng,
            robot=robot,
            arena=world.arena,
            physics_substeps=world.physics_substeps,
            sensor_period=world.sensor_period,
            sensing=world.sensing,
            ir_noise_sd=world.ir_noise_sd,
            wheel_gain_sd=world.wheel_gain_sd,
            ir_gain_sd=world.ir_gain_sd,
            body_shape=world.body_shape,
            **kwargs,
        )

    # ------------------------------------------------------------------ construction
    def _check_ray_insets(self) -> None:
        sp = self._sensor_poses
        start = sp[:, :2] - RAY_INSET * np.stack((np.cos(sp[:, 2]), np.sin(sp[:, 2])), axis=1)
        r = np.hypot(start[:, 0] - self.body_offset, start[:, 1])
        assert np.all(r < self.body_radius - 0.002), "ray starts must lie inside the own body"

    def _build(self) -> None:
        cid = self._cid
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0.0, 0.0, 0.0, physicsClientId=cid)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.physics_dt,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        for w in self.arena.walls:
            cx, cy, hl, ht, yaw = w.box()
            shape = p.createCollisionShape(
                p.GEOM_BOX, halfExtents=[hl, ht, 0.5 * w.height], physicsClientId=cid
            )
            p.createMultiBody(
                baseMass=0.0,
                baseCollisionShapeIndex=shape,
                basePosition=[cx, cy, 0.5 * w.height],
                baseOrientation=_yaw_quat(yaw),
                useMaximalCoordinates=True,
                physicsClientId=cid,
            )
        if self.body_shape == "sphere":
            shape = p.createCollisionShape(
                p.GEOM_SPHERE,
                radius=self.body_radius,
                collisionFramePosition=[self.body_offset, 0.0, 0.0],
                physicsClientId=cid,
            )
        else:
            shape = p.createCollisionShape(
                p.GEOM_CYLINDER,
                radius=self.body_radius,
                height=self.robot.body_height,
                collisionFramePosition=[self.body_offset, 0.0, 0.0],
                physicsClientId=cid,
            )
        for i in range(self.n_robots):
            b = p.createMultiBody(
                baseMass=self.robot.mass,
                baseCollisionShapeIndex=shape,
                basePosition=[0.0, 0.0, BODY_Z + 1.0 + i],  # out of the way until placed
                useMaximalCoordinates=True,
                physicsClientId=cid,
            )
            p.changeDynamics(
                b,
                -1,
                # always: a maximal-coordinates body would otherwise get mass 0
                mass=self.robot.mass,
                localInertiaDiagonal=[INERTIA, INERTIA, INERTIA],
                linearDamping=0.0,
                angularDamping=0.0,
                restitution=0.0,
                physicsClientId=cid,
            )
            self._bodies.append(b)

    def _place(self, poses: np.ndarray) -> None:
        if poses.shape != (self.n_robots, 3) or not np.all(np.isfinite(poses)):
            raise ValueError(
                f"start poses must be finite with shape ({self.n_robots}, 3), got {poses.shape}"
            )
        for i, (x, y, th) in enumerate(poses):
            self.set_pose(i, x, y, th)

    def _warm_up(self) -> None:
        # compile (or load from numba's cache) with exactly the runtime argument types
        kin = np.zeros_like(self._kin)
        wheel_kinematics(
            self._speeds,
            self.control_period,
            self._max_units,
            self._units_per_mps,
            self._axis,
            kin,
        )
        d = np.empty_like(self._dist)
        raycast.cast_sensors(
            self._poses,
            self._sensor_poses,
            self._walls,
            self.body_offset,
            self.body_radius,
            self._ir_range,
            d,
        )
        ir_model.distances_to_values(
            d, self._noise, 0.0, self._ir_distance, self._ir_value, np.empty_like(self._prox)
        )

    def sample_start_poses(self) -> np.ndarray:
        """Random non-overlapping poses clear of the walls, drawn from the world's rng."""
        return self.arena.sample_start_poses(
            self.n_robots, self.rng, self.body_radius, self.body_offset, self.start_clearance
        )

    # ------------------------------------------------------------------ WorldBackend
    @property
    def time(self) -> float:
        """Return the simulated seconds since construction / :meth:`reset`."""
        return self._steps * self.control_period

    def set_wheel_speeds(self, speeds: np.ndarray) -> None:
        """
        (n_robots, 2) left/right targets in the robot's speed units, clipped to ± its maximum.

        Held until changed.

        Raises ValueError on a wrong shape or any NaN / infinite value (nothing is changed then).
        """
        a = np.ascontiguousarray(speeds, dtype=np.float64)
        if a.shape != (self.n_robots, 2):
            raise ValueError(f"wheel speeds must have shape ({self.n_robots}, 2), got {a.shape}")
        turned = a if self._same_wheels else a * self.wheel_gains
        if not wheel_kinematics(
            turned,
            self.control_period,
            self._max_units,
            self._units_per_mps,
            self._axis,
            self._kin,
        ):  # checks before writing
            raise ValueError("wheel speeds must be finite numbers (got NaN or infinity)")
        np.clip(a, -self._max_units, self._max_units, out=self._speeds)
        kin = self._kin.T.tolist()
        self._omega = kin[1]
        self._chord = kin[2]
        self._half = kin[3]

    @property
    def wheel_speeds(self) -> np.ndarray:
        """Return the held (clipped) wheel speeds [speed units]."""
        return self._speeds.copy()

    def step(self) -> None:
        """Advance by one control period; refresh the sensors if a sensor period was crossed."""
        cid = self._cid
        bodies = self._bodies
        theta = self._theta
        chord = self._chord
        half = self._half
        omega = self._omega
        reset_velocity = p.resetBaseVelocity
        for i in range(self.n_robots):
            a = theta[i] + half[i]
            s = chord[i]
            reset_velocity(
                bodies[i], (s * math.cos(a), s * math.sin(a), 0.0), (0.0, 0.0, omega[i]), cid
            )
        for _ in range(self.physics_substeps):
            p.stepSimulation(cid)
        self._steps += 1
        self._read_poses()
        if self._steps * self.control_period + _EPS_T >= self._next_refresh * self.sensor_period:
            self._refresh()

    def read_proximity(self) -> np.ndarray:
        """(n_robots, n_sensors) raw values of the last sensor refresh (a copy)."""
        return self._prox.copy()

    def poses(self) -> np.ndarray:
        """(n_robots, 3) x [m], y [m], heading [rad] (in (−π, π]) of each wheel-axis midpoint."""
        return self._poses.copy()

    def events(self) -> dict[str, np.ndarray]:
        """Events of the last step: this world has none."""
        return {}

    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        cid = getattr(self, "_cid", -1)
        if cid >= 0:
            try:
                p.disconnect(physicsClientId=cid)
            except p.error:
                pass
            self._cid = -1

    # ------------------------------------------------------------------ extras
    def set_pose(self, i: int, x: float, y: float, theta: float) -> None:
        """
        Teleport robot ``i`` (velocity zeroed).

        Sensors keep their values until the next refresh (call :meth:`refresh_sensors` to read the
        new scene at once).
        """
        if not 0 <= i < self.n_robots:
            raise IndexError(f"robot index {i} out of range 0..{self.n_robots - 1}")
        if not all(math.isfinite(v) for v in (x, y, theta)):
            raise ValueError("pose must be finite")
        theta = math.atan2(math.sin(theta), math.cos(theta))
        b = self._bodies[i]
        p.resetBasePositionAndOrientation(
            b, (x, y, BODY_Z), _yaw_quat(theta), physicsClientId=self._cid
        )
        p.resetBaseVelocity(b, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=self._cid)
        self._poses[i] = x, y, theta
        self._theta[i] = theta

    def refresh_sensors(self) -> np.ndarray:
        """Measure now (noise drawn from the rng) and return the new readings."""
        self._refresh(schedule=False)
        return self._prox.copy()

    def last_distances(self) -> np.ndarray:
        """
        Return the noise-free obstacle distances [m] of the last refresh.

        (n_robots, n_sensors); inf = none in range.
        """
        return self._dist.copy()

    def reset(self, start_poses: np.ndarray | None = None) -> None:
        """Stop all robots, place them at ``start_poses`` (default: fresh random ones), time 0."""
        self.set_wheel_speeds(np.zeros((self.n_robots, 2)))
        if start_poses is None:
            for i in range(self.n_robots):  # park them out of the way so any start is legal
                self.set_pose(i, 100.0 + i, 100.0, 0.0)
            start_poses = self.sample_start_poses()
        self._place(np.asarray(start_poses, dtype=np.float64))
        self._steps = 0
        self._next_refresh = 0
        self._refresh()

    def __enter__(self) -> "PyBulletWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # best effort; close() is the contract
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ internals
    def _read_poses(self) -> None:
        cid = self._cid
        get = p.getBasePositionAndOrientation
        theta = self._theta
        flat = []
        for i, b in enumerate(self._bodies):
            (x, y, z), (qx, qy, qz, qw) = get(b, cid)
            th = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            if abs(z - BODY_Z) > _UPRIGHT_TOL or abs(qx) > _UPRIGHT_TOL or abs(qy) > _UPRIGHT_TOL:
                s = x + y + z + th
                if s - s != 0.0:
                    raise FloatingPointError(
                        f"robot {i} pose is not finite: {(x, y, z)} {(qx, qy, qz, qw)}"
                    )
                p.resetBasePositionAndOrientation(b, (x, y, BODY_Z), _yaw_quat(th), cid)
                self.upright_resets += 1
            theta[i] = th
            flat.append((x, y, th))
        poses = np.array(flat)
        if not np.isfinite(poses.sum()):
            raise FloatingPointError(f"robot poses are not finite: {poses}")
        self._poses = poses

    def _refresh(self, schedule: bool = True) -> None:
        if self.sensing == "analytic":
            raycast.cast_sensors(
                self._poses,
                self._sensor_poses,
                self._walls,
                self.body_offset,
                self.body_radius,
                self._ir_range,
                self._dist,
            )
        else:
            self._raytest(self._dist)
        if self.ir_noise_sd > 0.0:
            self.rng.standard_normal(out=self._noise)
        ir_model.distances_to_values(
            self._dist,
            self._noise,
            self.ir_noise_sd,
            self._ir_distance,
            self._ir_value,
            self._prox,
        )
        if not self._same_sensors:
            np.rint(self._prox * self.ir_gains, out=self._prox)
        if schedule:
            self._next_refresh = int(math.floor(self.time / self.sensor_period + _EPS_T)) + 1

    def _raytest(self, out: np.ndarray) -> None:
        origins, dirs = raycast.sensor_rays(self._poses, self._sensor_poses)
        length = self._ir_range + RAY_INSET
        n_rays = origins.shape[0] * origins.shape[1]
        start = np.empty((n_rays, 3))
        end = np.empty((n_rays, 3))
        start[:, :2] = (origins - RAY_INSET * dirs).reshape(-1, 2)
        end[:, :2] = (origins + self._ir_range * dirs).reshape(-1, 2)
        start[:, 2] = SENSOR_Z
        end[:, 2] = SENSOR_Z
        flat = out.reshape(-1)
        for k0 in range(0, n_rays, MAX_RAYS_PER_BATCH):
            k1 = min(k0 + MAX_RAYS_PER_BATCH, n_rays)
            hits = p.rayTestBatch(
                start[k0:k1].tolist(), end[k0:k1].tolist(), physicsClientId=self._cid
            )
            for k, hit in enumerate(hits, start=k0):
                if hit[0] < 0:
                    flat[k] = math.inf
                    continue
                if hit[0] == self._bodies[k // self.n_sensors]:
                    # rare (~1e-5 of rays): pybullet reported the body the ray starts in, at
                    # fraction 0. Cast again from just outside the own body disc.
                    flat[k] = self._recast_outside_self(
                        k // self.n_sensors, start[k], end[k], length
                    )
                    continue
                d = hit[2] * length - RAY_INSET
                flat[k] = d if d > 0.0 else 0.0

    def _recast_outside_self(
        self, i: int, start: np.ndarray, end: np.ndarray, length: float
    ) -> float:
        x, y, th = self._poses[i]
        d = (end[:2] - start[:2]) / length
        px = start[0] - (x + self.body_offset * math.cos(th))
        py = start[1] - (y + self.body_offset * math.sin(th))
        b = px * d[0] + py * d[1]
        c = px * px + py * py - self.body_radius * self.body_radius
        t0 = (-b + math.sqrt(max(b * b - c, 0.0))) + 1e-4  # exit from the own disc, plus a hair
        if t0 >= length:
            return math.inf
        s2 = [start[0] + t0 * d[0], start[1] + t0 * d[1], SENSOR_Z]
        hit = p.rayTest(s2, end.tolist(), physicsClientId=self._cid)[0]
        if hit[0] < 0 or hit[0] == self._bodies[i]:
            return math.inf
        dist = t0 + hit[2] * (length - t0) - RAY_INSET
        return dist if dist > 0.0 else 0.0
