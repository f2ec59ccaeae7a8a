"""
pybullet world for one modular body at a time (seed 002).

The body is loaded from its URDF (so what is simulated is what is exported): skeleton voxels and
head as one compound collision shape on the base link, wheels on velocity-controlled continuous
joints, leg joints position-controlled, casters low-friction spheres, sensors casting a distance
ray along their normal and seeing the beacon when it is inside their field of view and a ray to
it hits nothing.

Every evaluation starts from a rebuilt world (``resetSimulation``, engine settings, arena, body
reloaded from its URDF text): the same controller gets bit-identical fitness whatever ran before
in the world, the same as in a new process. ``restoreState`` alone does not give that: it puts
back poses and velocities, but some solver state survives it (measured, not isolated: on bodies
with chained leg joints controller A scored differently fresh and after B; neither
``deterministicOverlappingPairs`` nor re-adding the body's collision objects fixed it). The
rebuild costs about 15 ms per evaluation for a 16-joint body, about 1 % of a 30 s evaluation.

Leg joints follow ``motors.joint_control``: ``oscillatory`` (the original's, see ``act``) turns
the network's command into the frequency of an oscillating target angle; ``position`` makes it
the target angle itself.

Physics as configured: links of one body collide with each other (pybullet self-collision; a
child never with its parent, whose joint housing it touches by construction, nor two links that
already touch at rest, see ``_filter_self_collision``); every joint's speed is clamped to its
motor's limit (``maxJointVelocity``) and driven with at most its motor's torque. A body whose
shapes overlap an arena box at its spawn pose is not simulated: it scores 0 with reason
``overlaps_arena`` (the original rejects bodies that do not fit the arena's start area).

May import numpy, pybullet, ``robots`` and this package.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from thymio_adapt.robots.modular import Body, body_to_urdf

from thymio_adapt.world.pybullet_quiet import import_pybullet
from thymio_adapt.world.modular.arena import ArenaLayout, make_layout
from thymio_adapt.world.modular.body_geometry import SPAWN_CLEARANCE, lowest_point
from thymio_adapt.world.modular.joint_control import leg_targets
from thymio_adapt.world.modular.target import TargetReaching

pb = import_pybullet()


#: penetration [m] beyond which a body is taken to overlap an arena box at spawn
SPAWN_OVERLAP_TOLERANCE = 0.001
#: distance [m] below which two links of a body count as touching at rest (never filtered when
#: they are farther apart, so they collide when they meet)
REST_CONTACT_MARGIN = 0.0005
REASON_OK = "ok"
REASON_OVERLAPS_ARENA = "overlaps_arena"


@dataclass(frozen=True)
class EvalResult:
    fitness: float
    final_xy: tuple[float, float]
    sim_time: float
    reached: bool
    reason: str = REASON_OK


class DlesWorld:
    """
    One pybullet client with an arena.

    ``load_body`` then ``evaluate`` any number of controllers.
    """

    def __init__(self, arena: str, cfg, gui: bool = False):
        """``cfg`` is a ``DlesConfig`` (physics, sensors, motors, arenas, d_max are read)."""
        self.cfg = cfg
        self.layout: ArenaLayout = make_layout(arena, cfg.arenas)
        self.task = TargetReaching(self.layout.target, cfg.d_max, cfg.physics.target_radius)
        self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
        ph = cfg.physics
        self.dt = ph.control_period / ph.substeps
        self._configure_engine()
        self._build_arena()
        self.robot = None
        self._state = None
        self._urdf = None
        self._joint_target = np.zeros(0)
        self._control_time = 0.0
        tx, ty = self.layout.target
        self.beacon = np.array(
            [tx, ty, self.layout.floor_height(tx, ty) + cfg.sensors.beacon_height]
        )

    def close(self):
        if self.client is not None:
            pb.disconnect(self.client)
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- scene ----------------------------------------------------------------------------------
    def _configure_engine(self):
        c = self.client
        pb.setTimeStep(self.dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(
            numSolverIterations=self.cfg.physics.solver_iterations, physicsClientId=c
        )
        pb.setGravity(0, 0, -9.81, physicsClientId=c)

    def _rebuild(self):
        """Reset the client to a new world holding the arena and the loaded body at its start."""
        pb.resetSimulation(physicsClientId=self.client)  # also drops every saved state
        self.robot = None
        self._configure_engine()
        self._build_arena()
        self._spawn()

    def _build_arena(self):
        c = self.client
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.ground = pb.createMultiBody(0, plane, physicsClientId=c)
        boxes = self.layout.boxes
        shapes = [
            pb.createCollisionShape(pb.GEOM_BOX, halfExtents=b.half, physicsClientId=c)
            for b in boxes
        ]
        visuals = [
            pb.createVisualShape(
                pb.GEOM_BOX,
                halfExtents=b.half,
                rgbaColor=(0.6, 0.6, 0.6, 1) if b.kind != "step" else (0.8, 0.7, 0.5, 1),
                physicsClientId=c,
            )
            for b in boxes
        ]
        self.statics = [self.ground]
        for b, s, v in zip(boxes, shapes, visuals):
            self.statics.append(
                pb.createMultiBody(0, s, v, basePosition=b.centre, physicsClientId=c)
            )
        for uid in self.statics:
            pb.changeDynamics(
                uid, -1, lateralFriction=self.cfg.physics.ground_friction, physicsClientId=c
            )

    def load_body(
        self, body: Body, start_yaw: float = 0.0, start_xy: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        self.body = body
        self._urdf = body_to_urdf(body, motors=self.cfg.motors)
        self._start = (start_yaw, start_xy)
        self._lowest = lowest_point(body)
        self._spawn()

    def _spawn(self) -> None:
        """Load the body's URDF at its start pose, set its dynamics, save the state."""
        c, body = self.client, self.body
        start_yaw, start_xy = self._start
        if self.robot is not None:
            pb.removeBody(self.robot, physicsClientId=c)
            self.robot = None
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="dles_body_")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(self._urdf)
            lowest = self._lowest
            floor = self.layout.floor_height(*start_xy)
            self.robot = pb.loadURDF(
                path,
                basePosition=(start_xy[0], start_xy[1], floor - lowest + SPAWN_CLEARANCE),
                baseOrientation=pb.getQuaternionFromEuler((0, 0, start_yaw)),
                flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_USE_SELF_COLLISION,
                physicsClientId=c,
            )
        finally:
            os.unlink(path)
        names = {}
        for j in range(pb.getNumJoints(self.robot, physicsClientId=c)):
            info = pb.getJointInfo(self.robot, j, physicsClientId=c)
            names[info[12].decode()] = j  # child link name -> link/joint index
        self.link_index = names
        self.wheel_joints = [names[f"wheel_{i}"] for i in body.wheels]
        self.leg_joints = [names[f"leg_{i}"] for i in body.joints]
        self.sensor_links = [names[f"sensor_{i}"] for i in body.sensors]
        self.sensor_normals = [np.asarray(body.organs[i].normal, float) for i in body.sensors]
        self.sensor_offset = body.params.sensor_depth / 2 + 0.005
        ph = self.cfg.physics
        pb.changeDynamics(self.robot, -1, lateralFriction=ph.wheel_friction, physicsClientId=c)
        for name, j in names.items():
            if name.startswith("caster_"):
                pb.changeDynamics(
                    self.robot,
                    j,
                    lateralFriction=ph.caster_friction,
                    rollingFriction=0.0,
                    spinningFriction=0.0,
                    physicsClientId=c,
                )
            else:
                pb.changeDynamics(
                    self.robot, j, lateralFriction=ph.wheel_friction, physicsClientId=c
                )
        mo = self.cfg.motors
        for j in self.wheel_joints:
            pb.changeDynamics(
                self.robot, j, maxJointVelocity=mo.wheel_max_speed, physicsClientId=c
            )
        for j in self.leg_joints:
            pb.changeDynamics(
                self.robot, j, maxJointVelocity=mo.joint_max_speed, physicsClientId=c
            )
        self.self_collision_filtered = self._filter_self_collision()
        self.spawn_overlap = self._spawn_overlap()
        self.reason = REASON_OVERLAPS_ARENA if self.spawn_overlap > 0 else REASON_OK
        # release the default joint motors; ours are set every control step
        for j in self.wheel_joints + self.leg_joints:
            pb.setJointMotorControl2(
                self.robot, j, pb.VELOCITY_CONTROL, force=0, physicsClientId=c
            )
        self._state = pb.saveState(physicsClientId=c)
        self._joint_target = np.zeros(len(self.leg_joints))
        self._control_time = 0.0

    def _filter_self_collision(self) -> list[tuple[int, int]]:
        """
        Stop collisions between links of the body that touch at rest; return those pairs.

        pybullet already skips a child and its parent. Two other links touching in the rest pose
        (a sensor mounted on a joint's housing, a caster next to a wheel) are in contact by
        construction, not by motion; colliding them would push the body apart from the start.
        Every other pair collides.
        """
        c = self.client
        links = list(range(-1, pb.getNumJoints(self.robot, physicsClientId=c)))
        pb.performCollisionDetection(physicsClientId=c)
        off = []
        for k, a in enumerate(links):
            for b in links[k + 1:]:
                if pb.getClosestPoints(
                    self.robot,
                    self.robot,
                    REST_CONTACT_MARGIN,
                    linkIndexA=a,
                    linkIndexB=b,
                    physicsClientId=c,
                ):
                    pb.setCollisionFilterPair(
                        self.robot, self.robot, a, b, 0, physicsClientId=c
                    )
                    off.append((a, b))
        return off

    def _spawn_overlap(self) -> float:
        """Deepest penetration [m] of the body into an arena box at the spawn pose (0: none)."""
        c = self.client
        deepest = 0.0
        for uid in self.statics[1:]:  # the ground plane is below the body by construction
            for pt in pb.getClosestPoints(self.robot, uid, 0.0, physicsClientId=c):
                deepest = max(deepest, -float(pt[8]))
        return deepest if deepest > SPAWN_OVERLAP_TOLERANCE else 0.0

    # --- sensing and acting
    # -------------------------------------------------------------------------
    def sense(self) -> np.ndarray:
        """
        [distance, beacon] per sensor.

        Distance = 1 - hit fraction of a ``range`` ray (0: nothing), beacon = 1 if the beacon is
        within the field of view and not occluded.
        """
        n = len(self.sensor_links)
        if n == 0:
            return np.zeros(0)
        c = self.client
        states = pb.getLinkStates(
            self.robot, self.sensor_links, computeForwardKinematics=1, physicsClientId=c
        )
        rng = self.cfg.sensors.range
        half_fov = math.radians(self.cfg.sensors.beacon_fov) / 2
        starts, ends, beacon_rows = [], [], []
        dirs = []
        for k, st in enumerate(states):
            pos = np.asarray(st[4])
            rot = np.asarray(pb.getMatrixFromQuaternion(st[5])).reshape(3, 3)
            d = rot @ self.sensor_normals[k]
            o = pos + d * self.sensor_offset
            starts.append(o)
            ends.append(o + d * rng)
            dirs.append((o, d))
        for k, (o, d) in enumerate(dirs):
            v = self.beacon - o
            dist = float(np.linalg.norm(v))
            if dist > 1e-6 and math.acos(max(-1.0, min(1.0, float(v @ d) / dist))) <= half_fov:
                beacon_rows.append(k)
                starts.append(o)
                ends.append(self.beacon)
        hits = pb.rayTestBatch(starts, ends, physicsClientId=c)
        out = np.zeros(2 * n)
        for k in range(n):
            h = hits[k]
            out[2 * k] = 0.0 if h[0] < 0 else 1.0 - h[2]
        for m, k in enumerate(beacon_rows):
            out[2 * k + 1] = 1.0 if hits[n + m][0] < 0 else 0.0
        return out

    def act(self, command: np.ndarray) -> None:
        """
        Drive wheels at command x max speed and legs by ``motors.joint_control``; one step.

        ``oscillatory`` (AREF morphneuro parameters.csv:105 jointControllerType 2, Morphology.cpp:
        41-48, coppelia_communication.cpp:208-217, misc/utilities.cpp:57-69): each control step
        the target angle moves from the previous target (not the measured angle) by
        A f dt cos(f t), clipped to +-A (and to +-joint_range), with A = 80 deg, f = 1.5 (command
        + 1) rad/s and t the time of this step from 0. The original adds A f 0.1 cos(f t) at its
        0.1 s step (parameters.csv:44); the increment is scaled by control_period / 0.1 s so the
        target still follows about A sin(f t) at our period: a constant command is a sine of
        frequency f, -1 holds the joint still. ``position`` (AREF DIRECT,
        coppelia_communication.cpp:193-196): target = command x joint_range.
        """
        c, mo = self.client, self.cfg.motors
        command = np.clip(command, -1.0, 1.0)
        nw = len(self.wheel_joints)
        if nw:
            pb.setJointMotorControlArray(
                self.robot,
                self.wheel_joints,
                pb.VELOCITY_CONTROL,
                targetVelocities=list(command[:nw] * mo.wheel_max_speed),
                forces=[mo.wheel_torque] * nw,
                physicsClientId=c,
            )
        legs = command[nw:nw + len(self.leg_joints)]
        targets = self._joint_target = leg_targets(
            mo, legs, self._joint_target, self._control_time, self.cfg.physics.control_period
        )
        self._control_time += self.cfg.physics.control_period
        for k, j in enumerate(self.leg_joints):
            pb.setJointMotorControl2(
                self.robot,
                j,
                pb.POSITION_CONTROL,
                targetPosition=float(targets[k]),
                force=mo.joint_torque,
                maxVelocity=mo.joint_max_speed,
                physicsClientId=c,
            )

    def position(self) -> np.ndarray:
        return np.asarray(
            pb.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)[0]
        )

    # --- one evaluation
    # ----------------------------------------------------------------------------
    def evaluate(
        self, controller, max_time: float | None = None, trajectory: list | None = None
    ) -> EvalResult:
        """
        Run ``controller`` from the start pose until the target or the time limit.

        Run ``controller`` (``step(sensors) -> commands``) from the start pose until the target is
        reached or ``max_time`` (default: the configured 30 s) is over.
        """
        c = self.client
        if self.reason != REASON_OK:
            pb.restoreState(self._state, physicsClientId=c)
            pos = self.position()
            return EvalResult(0.0, (float(pos[0]), float(pos[1])), 0.0, False, self.reason)
        self._rebuild()
        if callable(getattr(controller, "reset", None)):
            controller.reset()
        ph = self.cfg.physics
        steps = int(
            round((max_time if max_time is not None else ph.evaluation_time) / ph.control_period)
        )
        t = 0.0
        reached = False
        for _ in range(steps):
            self.act(np.asarray(controller.step(self.sense()), float))
            for _ in range(ph.substeps):
                pb.stepSimulation(physicsClientId=c)
            t += ph.control_period
            pos = self.position()
            if trajectory is not None:
                trajectory.append((t, float(pos[0]), float(pos[1]), float(pos[2])))
            if self.task.reached(pos):
                reached = True
                break
        pos = self.position()
        return EvalResult(self.task.fitness(pos[:2]), (float(pos[0]), float(pos[1])), t, reached)


class ConstantController:
    """Fixed commands (tests and benchmarks)."""

    def __init__(self, command):
        self.command = np.asarray(command, float)

    def step(self, sensors):
        return self.command
