"""
MuJoCo world for one modular body at a time (seed 002), with the interface of ``sim.DlesWorld``.

The model is written as MJCF from the same body description the URDF comes from
(``urdf.build_model``: links, parts, joints, inertials): each wheel and leg link is a MuJoCo body
on a hinge, sensor and caster links are fused into the link that carries them (they are fixed
joints in the URDF), the base floats on a free joint. Arena boxes and the floor come from
``arena.make_layout``; placement, the tracked point and the sensor rays from ``body_geometry``.

Motors (OURS, chosen to behave as pybullet's motors do, ``sim.act``):
- a wheel is a velocity servo whose torque saturates at ``wheel_torque`` once the speed error
  exceeds ``VELOCITY_SATURATION`` (pybullet's VELOCITY_CONTROL is a velocity constraint of
  bounded force);
- a leg joint is an integrated-velocity servo: its set-point moves towards the target angle at
  ``POSITION_GAIN`` x the error, never faster than ``joint_max_speed`` (pybullet POSITION_CONTROL:
  target velocity = positionGain 0.1 x error / 12.5 ms step, clamped to maxVelocity), and a
  critically damped servo (``SERVO_SATURATION_ERROR``) makes the joint follow it with at most
  ``joint_torque``.
After every physics step each motor's joint speed is clamped to its limit (``wheel_max_speed``,
``joint_max_speed``), as pybullet's ``maxJointVelocity`` does: a torque-limited servo alone let an
unloading leg reach 11.8 rad/s against 6.
A leg's target angle follows ``motors.joint_control`` by the rule ``sim`` uses
(``joint_control.leg_targets``: the original's oscillator, or the command as angle), so both
backends send the same target sequence for the same commands.

Friction: Bullet multiplies the two surfaces' coefficients, MuJoCo takes the larger; robot geoms
get priority and the product ``ground_friction`` x own friction, so contacts match pybullet's.
Links of one body collide with each other (``self_collision``, as ``sim``): MuJoCo never collides
a body with its parent, and bodies touching at rest are excluded (``_touching_at_rest``).

Every evaluation resets its ``MjData`` to the spawn pose (``mj_resetData``: positions, velocities,
actuator set-points, warm start) and the oscillator to target 0 at time 0, then calls
``controller.reset()`` if the controller has one: an evaluation is a function of the controller
alone, whatever ran before in the world.
``evaluate_many`` runs several controllers of one body side by side, one ``MjData`` each.
An evaluation whose model blew up (MuJoCo's bad-QACC warning) scores 0 with reason ``unstable``;
a body overlapping an arena box at spawn scores 0 unsimulated (``overlaps_arena``, as ``sim``).
Written as MJCF rather than imported from the URDF: mujoco's URDF import keeps the primitives
and the leg's range but fuses the base into the world (no free joint: 0.16 of the one-leg cart's
1.06 kg left movable) and has no motors, sites or per-geom friction.
May import numpy, mujoco, ``robots`` and this package.
"""

from __future__ import annotations

import mujoco
import numpy as np

from thymio_adapt.robots.modular import Body
from thymio_adapt.robots.modular.urdf import LinkSpec, build_model, link_inertial
from thymio_adapt.world.modular import body_geometry as bg
from thymio_adapt.world.modular.arena import ArenaLayout, make_layout
from thymio_adapt.world.modular.joint_control import leg_targets
from thymio_adapt.world.modular.sim import (
    REASON_OK,
    REASON_OVERLAPS_ARENA,
    REST_CONTACT_MARGIN,
    SPAWN_OVERLAP_TOLERANCE,
    EvalResult,
)
from thymio_adapt.world.modular.target import TargetReaching

VELOCITY_SATURATION = 0.1  # OURS: speed error [rad/s] at which a motor gives its full torque
POSITION_GAIN = 8.0  # OURS [1/s]: pybullet positionGain 0.1 per 12.5 ms step (the default)
# OURS: a leg servo gives its full torque this far [rad] behind its set-point, critically damped.
# Measured on a one-leg cart at dt 12.5 ms: 0.0025 rad (a stiffer servo) chattered between +-torque
# every step and reached 9.5 rad/s; 0.1 rad peaks at 6.1 rad/s and matches dt 2 ms.
SERVO_SATURATION_ERROR = 0.1
# OURS: reflected rotor inertia of the geared motors [kg m^2] (a 100:1 gearbox on a 1e-7 rotor).
# Measured: without it a wheel (4e-5 kg m^2) chatters at dt >= 5 ms (straight speed 0.29-0.40
# m/s); with it the cart's speed is 0.343-0.349 m/s from dt 12.5 ms down to 0.5 ms.
ARMATURE = 1e-3
REASON_UNSTABLE = "unstable"

ROBOT_BIT, WORLD_BIT = 2, 1  # contype/conaffinity bits: the robot touches the world


def _f(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _geom(pt, rel: np.ndarray, friction: float, contype: int, conaffinity: int) -> str:
    common = (
        f'pos="{_f(rel)}" friction="{friction:.9g} 0.005 0.0001" priority="1" '
        f'contype="{contype}" conaffinity="{conaffinity}" mass="0"'
    )
    if pt.shape == "box":
        return f'<geom type="box" size="{_f(pt.size / 2)}" {common}/>'
    if pt.shape == "sphere":
        return f'<geom type="sphere" size="{pt.size[0]:.9g}" {common}/>'
    return (
        f'<geom type="cylinder" size="{pt.size[0]:.9g} {pt.size[1] / 2:.9g}" '
        f'zaxis="{_f(pt.axis)}" {common}/>'
    )


def _inertial(link: LinkSpec) -> str:
    mass, com, inertia = link_inertial(link)
    mass = max(mass, 1e-4)
    i = inertia + np.eye(3) * 1e-9  # as the URDF export
    return (
        f'<inertial pos="{_f(com)}" mass="{mass:.9g}" '
        f'fullinertia="{_f([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])}"/>'
    )


def body_to_mjcf(
    body: Body,
    layout: ArenaLayout,
    cfg,
    start_pos,
    start_yaw: float,
    self_collision: bool,
    exclude: tuple[tuple[str, str], ...] = (),
) -> str:
    """
    MJCF text of the arena with ``body`` spawned at ``start_pos`` turned by ``start_yaw``.

    ``exclude``: pairs of MuJoCo body names that never collide.
    """
    ph, mo = cfg.physics, cfg.motors
    links, joints = build_model(body)
    by_name = {ln.name: ln for ln in links}
    kind = {j.child: j for j in joints}
    # fixed links (sensors, casters) fuse into their parent: one MuJoCo body per moving link
    fused: dict[str, list[LinkSpec]] = {ln.name: [] for ln in links}
    carrier: dict[str, str] = {links[0].name: links[0].name}
    for j in joints:
        if j.kind == "fixed":
            carrier[j.child] = carrier[j.parent]
            fused[carrier[j.child]].append(by_name[j.child])
        else:
            carrier[j.child] = j.child
    children: dict[str, list[str]] = {}
    for j in joints:
        if j.kind != "fixed":
            children.setdefault(carrier[j.parent], []).append(j.child)
    robot_aff = WORLD_BIT | (ROBOT_BIT if self_collision else 0)
    base_com = bg.base_com(body)

    def emit(name: str, indent: str) -> list[str]:
        ln = by_name[name]
        own = ln.origin
        merged = LinkSpec(name, own, list(ln.parts) + [p for f in fused[name] for p in f.parts])
        out = [_inertial(merged)]
        if name == links[0].name:
            out.append('<freejoint name="root"/>')
            out.append(f'<site name="track" pos="{_f(base_com - own)}" size="0.005"/>')
        else:
            j = kind[name]
            if j.kind == "continuous":
                out.append(
                    f'<joint name="{j.name}" type="hinge" axis="{_f(j.axis)}" '
                    f'armature="{ARMATURE:.9g}"/>'
                )
            else:
                r = body.params.joint_range
                out.append(
                    f'<joint name="{j.name}" type="hinge" axis="{_f(j.axis)}" limited="true" '
                    f'range="{-r:.9g} {r:.9g}" armature="{ARMATURE:.9g}"/>'
                )
        for src in [ln] + fused[name]:
            fr = ph.caster_friction if src.name.startswith("caster_") else ph.wheel_friction
            for pt in src.parts:
                out.append(
                    _geom(pt, pt.centre - own, fr * ph.ground_friction, ROBOT_BIT, robot_aff)
                )
            if src.name.startswith("sensor_"):
                out.append(f'<site name="{src.name}" pos="{_f(src.origin - own)}" size="0.005"/>')
        for child in children.get(name, []):
            rel = by_name[child].origin - own
            out.append(f'<body name="{child}" pos="{_f(rel)}">')
            out += emit(child, indent + "  ")
            out.append("</body>")
        return [indent + s for s in out]

    half = start_yaw / 2
    world_geoms = [
        f'<geom name="floor" type="plane" size="0 0 1" friction="{ph.ground_friction:.9g} 0.005 '
        f'0.0001" contype="{WORLD_BIT}" conaffinity="{ROBOT_BIT}"/>'
    ]
    for k, b in enumerate(layout.boxes):
        world_geoms.append(
            f'<geom name="{b.kind}_{k}" type="box" pos="{_f(b.centre)}" size="{_f(b.half)}" '
            f'friction="{ph.ground_friction:.9g} 0.005 0.0001" contype="{WORLD_BIT}" '
            f'conaffinity="{ROBOT_BIT}"/>'
        )
    actuators = []
    for j in joints:
        if j.kind == "continuous":
            actuators.append(
                f'<velocity name="{j.name}" joint="{j.name}" '
                f'kv="{mo.wheel_torque / VELOCITY_SATURATION:.9g}" forcelimited="true" '
                f'forcerange="{-mo.wheel_torque:.9g} {mo.wheel_torque:.9g}"/>'
            )
    for j in joints:
        if j.kind == "revolute":
            kp = mo.joint_torque / SERVO_SATURATION_ERROR
            r = body.params.joint_range
            actuators.append(
                f'<intvelocity name="{j.name}" joint="{j.name}" kp="{kp:.9g}" '
                f'dampratio="1" actrange="{-r:.9g} {r:.9g}" ctrllimited="true" '
                f'ctrlrange="{-mo.joint_max_speed:.9g} {mo.joint_max_speed:.9g}" '
                f'forcelimited="true" forcerange="{-mo.joint_torque:.9g} {mo.joint_torque:.9g}"/>'
            )
    dt = ph.control_period / ph.substeps
    lines = [
        '<mujoco model="are_robot">',
        f'  <option timestep="{dt:.9g}" integrator="implicitfast" '
        f'iterations="{ph.solver_iterations}" gravity="0 0 -9.81"/>',
        '  <compiler angle="radian"/>',
        "  <worldbody>",
        *("    " + g for g in world_geoms),
        f'    <body name="{links[0].name}" pos="{_f(start_pos)}" '
        f'quat="{np.cos(half):.9g} 0 0 {np.sin(half):.9g}">',
        *emit(links[0].name, "      "),
        "    </body>",
        "  </worldbody>",
        "  <actuator>",
        *("    " + a for a in actuators),
        "  </actuator>",
        "  <contact>",
        *(f'    <exclude body1="{a}" body2="{b}"/>' for a, b in exclude),
        "  </contact>",
        "</mujoco>",
    ]
    return "\n".join(lines) + "\n"


class MujocoWorld:
    """
    One MuJoCo model of an arena and a body.

    ``load_body`` then ``evaluate`` (or ``evaluate_many``) any number of controllers.
    """

    def __init__(self, arena: str, cfg, gui: bool = False, self_collision: bool = True):
        """``cfg`` is a ``DlesConfig`` (physics, sensors, motors, arenas, d_max are read)."""
        if gui:
            raise ValueError("the MuJoCo backend has no GUI here; use backend pybullet to watch")
        self.cfg = cfg
        self.layout: ArenaLayout = make_layout(arena, cfg.arenas)
        self.task = TargetReaching(self.layout.target, cfg.d_max, cfg.physics.target_radius)
        self.beacon = bg.beacon_point(self.layout, cfg.sensors)
        self.self_collision = self_collision
        ph = cfg.physics
        self.dt = ph.control_period / ph.substeps
        self._gain = min(POSITION_GAIN, 1.0 / ph.control_period)  # set-point never overshoots
        self.model = None
        self.data = None
        self._spare: list = []  # extra MjData of the model for evaluate_many
        self._legs: dict = {}  # id(MjData) -> [leg targets, control time] of its evaluation

    def close(self):
        self.model = self.data = None
        self._spare = []
        self._legs = {}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def load_body(
        self, body: Body, start_yaw: float = 0.0, start_xy: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        self.body = body
        start = bg.spawn_position(body, self.layout, start_xy)
        args = (body, self.layout, self.cfg, start, start_yaw, self.self_collision)
        self.mjcf = body_to_mjcf(*args)
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        self.self_collision_filtered = self._touching_at_rest() if self.self_collision else []
        if self.self_collision_filtered:
            self.mjcf = body_to_mjcf(*args, exclude=tuple(self.self_collision_filtered))
            self.model = mujoco.MjModel.from_xml_string(self.mjcf)
            self.data = mujoco.MjData(self.model)
        self._spare = []
        self._legs = {}
        m = self.model
        self.n_wheels = len(body.wheels)
        self.n_legs = len(body.joints)
        self.track_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "track")
        self.sensor_sites = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"sensor_{i}") for i in body.sensors
        ]
        self.sensor_normals = np.array(
            [body.organs[i].normal for i in body.sensors], float
        ).reshape(-1, 3)
        self._half_fov = np.radians(self.cfg.sensors.beacon_fov) / 2
        self._gid = np.zeros(1, np.int32)
        self.sensor_offset = bg.sensor_ray_offset(body)
        self.leg_qpos = np.array(
            [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"leg_{i}_joint")]
             for i in body.joints],
            int,
        )
        self.leg_dof = np.array(
            [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"leg_{i}_joint")]
             for i in body.joints],
            int,
        )
        wheel_dof = [
            m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"wheel_{i}_joint")]
            for i in body.wheels
        ]
        mo = self.cfg.motors
        self.hinge_max_speed = np.zeros(m.nv - 6)  # speed limit per dof after the free joint's
        self.hinge_max_speed[np.array(wheel_dof, int) - 6] = mo.wheel_max_speed
        self.hinge_max_speed[self.leg_dof - 6] = mo.joint_max_speed
        if m.nv != 6 + len(wheel_dof) + len(self.leg_dof):
            raise RuntimeError("every hinge of the model must be a wheel or a leg")
        self._reset(self.data)
        self.spawn_overlap = self._spawn_overlap()
        self.reason = REASON_OVERLAPS_ARENA if self.spawn_overlap > 0 else REASON_OK

    def _robot_geoms(self) -> list[int]:
        m = self.model
        return [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]

    def _touching_at_rest(self) -> list[tuple[str, str]]:
        """
        Return the robot's body pairs whose shapes touch at rest (as ``sim`` filters them).

        MuJoCo already skips a child and its parent; other links touching in the rest pose are in
        contact by construction, so they are excluded. Every other pair collides.
        """
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        geoms = self._robot_geoms()
        pairs = set()
        for k, a in enumerate(geoms):
            for b in geoms[k + 1:]:
                ba, bb = int(m.geom_bodyid[a]), int(m.geom_bodyid[b])
                if ba == bb or m.body_parentid[ba] == bb or m.body_parentid[bb] == ba:
                    continue
                key = (min(ba, bb), max(ba, bb))
                if key in pairs:
                    continue
                if mujoco.mj_geomDistance(m, d, a, b, REST_CONTACT_MARGIN, None) \
                        < REST_CONTACT_MARGIN:
                    pairs.add(key)
        return [(m.body(a).name, m.body(b).name) for a, b in sorted(pairs)]

    def _spawn_overlap(self) -> float:
        """Deepest penetration [m] of the body into an arena box at the spawn pose (0: none)."""
        m, d = self.model, self.data
        boxes = [g for g in range(m.ngeom) if m.geom_bodyid[g] == 0 and m.geom(g).name != "floor"]
        deepest = 0.0
        for a in self._robot_geoms():
            for b in boxes:
                deepest = max(deepest, -mujoco.mj_geomDistance(m, d, a, b, 0.0, None))
        return deepest if deepest > SPAWN_OVERLAP_TOLERANCE else 0.0

    def _reset(self, d) -> None:
        mujoco.mj_resetData(self.model, d)
        mujoco.mj_forward(self.model, d)
        self._legs[id(d)] = [np.zeros(self.n_legs), 0.0]  # as sim._spawn

    # --- sensing and acting -------------------------------------------------------------------
    def sense(self, d=None) -> np.ndarray:
        """
        [distance, beacon] per sensor (as ``sim.DlesWorld.sense``).

        Distance = 1 - hit fraction of a ``range`` ray along the sensor's normal (0: nothing),
        beacon = 1 if the beacon is within the field of view and a ray to it hits nothing.
        """
        d = self.data if d is None else d
        n = len(self.sensor_sites)
        out = np.zeros(2 * n)
        if n == 0:
            return out
        m = self.model
        sites = self.sensor_sites
        rot = d.site_xmat[sites].reshape(n, 3, 3)
        dirs = np.einsum("kij,kj->ki", rot, self.sensor_normals)
        origins = d.site_xpos[sites] + dirs * self.sensor_offset
        ray = dirs * self.cfg.sensors.range
        seen = bg.in_field_of_view(origins, dirs, self.beacon, self._half_fov)
        gid = self._gid
        for k in range(n):
            x = mujoco.mj_ray(m, d, origins[k], ray[k], None, 1, -1, gid)
            out[2 * k] = 0.0 if not 0.0 <= x <= 1.0 else 1.0 - x
            if seen[k]:
                x = mujoco.mj_ray(m, d, origins[k], self.beacon - origins[k], None, 1, -1, gid)
                out[2 * k + 1] = 0.0 if 0.0 <= x <= 1.0 else 1.0
        return out

    def act(self, command: np.ndarray, d=None) -> None:
        """
        Drive wheels at command x max speed and legs towards ``leg_targets``; one control step.

        The leg targets and the control time advance once per call, as in ``sim.DlesWorld.act``.
        """
        d = self.data if d is None else d
        mo, nw, nl = self.cfg.motors, self.n_wheels, self.n_legs
        command = np.clip(np.asarray(command, float), -1.0, 1.0)
        d.ctrl[:nw] = command[:nw] * mo.wheel_max_speed
        period = self.cfg.physics.control_period
        state = self._legs[id(d)]
        state[0] = leg_targets(mo, command[nw:nw + nl], state[0], state[1], period)
        state[1] += period
        if nl:
            err = state[0] - d.act
            d.ctrl[nw:] = np.clip(self._gain * err, -mo.joint_max_speed, mo.joint_max_speed)

    def leg_targets(self, d=None) -> np.ndarray:
        """Return the leg targets [rad] the last ``act`` on ``d`` set."""
        d = self.data if d is None else d
        return self._legs[id(d)][0].copy()

    def position(self, d=None) -> np.ndarray:
        d = self.data if d is None else d
        return d.site_xpos[self.track_site].copy()

    def leg_speeds(self, d=None) -> np.ndarray:
        d = self.data if d is None else d
        return d.qvel[self.leg_dof].copy()

    # --- evaluations --------------------------------------------------------------------------
    def evaluate(
        self, controller, max_time: float | None = None, trajectory: list | None = None,
        monitor=None,
    ) -> EvalResult:
        """
        Run ``controller`` (``step(sensors) -> commands``) from the start pose.

        Until the target is reached or ``max_time`` (default: the configured 30 s) is over.
        ``monitor(world, data)``, if given, is called after every control step.
        """
        traj = [trajectory] if trajectory is not None else None
        return self.evaluate_many([controller], max_time, traj, monitor)[0]

    def evaluate_many(
        self, controllers, max_time: float | None = None, trajectories: list | None = None,
        monitor=None,
    ) -> list[EvalResult]:
        """
        Evaluate several controllers of this body side by side, one ``MjData`` each.

        Each result equals what ``evaluate`` gives that controller alone (every data starts from
        the reset state; the data do not interact).
        """
        m = self.model
        while len(self._spare) < len(controllers) - 1:
            self._spare.append(mujoco.MjData(m))
        datas = [self.data] + self._spare[: len(controllers) - 1]
        for d in datas:
            self._reset(d)
        if self.reason != REASON_OK:
            x, y = (float(v) for v in self.position()[:2])
            return [EvalResult(0.0, (x, y), 0.0, False, self.reason) for _ in controllers]
        for c in controllers:
            if callable(getattr(c, "reset", None)):
                c.reset()
        ph = self.cfg.physics
        steps = int(
            round((max_time if max_time is not None else ph.evaluation_time) / ph.control_period)
        )
        active = list(range(len(controllers)))
        t = np.zeros(len(controllers))
        reached = [False] * len(controllers)
        unstable = [False] * len(controllers)
        bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
        vmax = self.hinge_max_speed
        for _ in range(steps):
            if not active:
                break
            for k in active:
                d = datas[k]
                self.act(np.asarray(controllers[k].step(self.sense(d)), float), d)
                hinge_qvel = d.qvel[6:]  # every dof after the base's is a motor's (a view)
                for _ in range(ph.substeps):
                    mujoco.mj_step(m, d)
                    np.clip(hinge_qvel, -vmax, vmax, out=hinge_qvel)
                mujoco.mj_kinematics(m, d)  # poses of the new state for sensing and position
                t[k] += ph.control_period
                pos = d.site_xpos[self.track_site]
                if trajectories is not None:
                    trajectories[k].append((t[k], float(pos[0]), float(pos[1]), float(pos[2])))
                if monitor is not None:
                    monitor(self, d)
                if d.warning[bad].number > 0:
                    unstable[k] = True
                elif self.task.reached(pos):
                    reached[k] = True
            active = [k for k in active if not (reached[k] or unstable[k])]
        out = []
        for k, d in enumerate(datas):
            x, y = (float(v) for v in d.site_xpos[self.track_site][:2])
            if unstable[k]:
                out.append(EvalResult(0.0, (x, y), float(t[k]), False, REASON_UNSTABLE))
            else:
                out.append(EvalResult(self.task.fitness((x, y)), (x, y), float(t[k]), reached[k]))
        return out


def make_sim(cfg, arena: str | None = None, gui: bool = False):
    """Build the world of ``cfg.physics.backend`` ("pybullet" | "mujoco") for ``arena``."""
    arena = cfg.arena if arena is None else arena
    backend = cfg.physics.backend
    if backend == "mujoco":
        return MujocoWorld(arena, cfg, gui=gui)
    if backend == "pybullet":
        from thymio_adapt.world.modular.sim import DlesWorld

        return DlesWorld(arena, cfg, gui=gui)
    raise ValueError(f"unknown physics backend {backend!r}; allowed: pybullet, mujoco")
