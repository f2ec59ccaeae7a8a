"""
The planar (2-D kinematic) world.

:class:`PlanarWorld`, the :class:`~thymio_adapt.world.base.WorldBackend` on top of :mod:`.kernel`,
driving seed 001's foraging mechanics (:class:`~.foraging_setup.ForagingSetup`) when asked.

Two ways to drive it
--------------------
* step by step, like the pybullet world: ``set_wheel_speeds`` → ``step`` → ``read_proximity`` /
  ``read_sensors`` / ``events`` (a compiled call per step, ≈ 2 µs of Python overhead);
* closed loop, compiled: :meth:`PlanarWorld.run_steps` runs a numba controller and a numba reward
  for many steps in one call -- the way to millions of robot-steps per second;
  :meth:`PlanarWorld.compiled_loop` offers it to the evaluation cycle (the batch runner's fast
  path, same bits as stepping).

Random numbers: ``rng`` draws the start poses and the first puck places; three generators spawned
from it feed the normal pool (wheel and IR noise), the uniform pool (puck respawns) and the
re-placement of robots. Pools keep their unused numbers when refilled, so a run is the same
whether it is stepped one step at a time or in compiled blocks.

May import numpy, the kernel's modules (:mod:`.kernel` and its parts), :mod:`.foraging_setup`,
:mod:`.model`, :mod:`.arenas` and :mod:`thymio_adapt.world.arena`.
"""

from __future__ import annotations

import math

import numpy as np

from thymio_adapt.world.arena import Arena
from thymio_adapt.world.planar import kernel as K
from thymio_adapt.world.planar import kernel_layout as KL
from thymio_adapt.world.planar.arenas import is_plain_box, planar_arena, wall_distance
from thymio_adapt.world.planar.foraging_setup import ForagingSetup
from thymio_adapt.world.planar.kernel_foraging import respawn_puck
from thymio_adapt.world.planar.kernel_physics import update_centres
from thymio_adapt.world.planar.model import PlanarRobot, as_planar_robot, planar_robot


class PlanarWorld:
    """
    ``n_robots`` robots in a plan-view arena.

    Implements :class:`~thymio_adapt.world.base.WorldBackend`.

    ``robot``: a name (``"thymio"``, ``"epuck"``) or a :class:`~.model.PlanarRobot`; wheel speeds
    are in that robot's units (Thymio: ±500, 2930 per m/s; e-puck: m/s, ±0.2). ``ir_noise_sd`` /
    ``wheel_noise_sd`` override the robot's own noise. ``separate_arenas``: every robot in an arena
    of its own (same geometry; robots never see or touch each other). ``foraging``: pucks and a
    nest (seed 001), which adds the inputs carrying, puck, nest after the IR values.
    """

    def __init__(
        self,
        n_robots: int,
        control_period: float = 0.05,
        rng: np.random.Generator | None = None,
        *,
        arena: str | Arena = "seed000",
        robot: str | PlanarRobot = "thymio",
        sensor_period: float = 0.1,
        ir_noise_sd: float | None = None,
        wheel_noise_sd: float | None = None,
        collision: str = "slide",
        separate_arenas: bool = False,
        foraging: ForagingSetup | None = None,
        start_poses: np.ndarray | None = None,
        start_clearance: float = 0.03,
        pool_block: int = 1 << 16,
        command_delay: int = 0,
        integration: str = "arc",
    ) -> None:
        if int(n_robots) != n_robots or n_robots < 1:
            raise ValueError(f"n_robots must be a positive integer, got {n_robots!r}")
        if not (control_period > 0 and math.isfinite(control_period)):
            raise ValueError(f"control_period must be > 0, got {control_period!r}")
        if not (sensor_period > 0 and math.isfinite(sensor_period)):
            raise ValueError(f"sensor_period must be > 0, got {sensor_period!r}")
        if collision not in ("slide", "revert"):
            raise ValueError(f"collision must be 'slide' or 'revert', got {collision!r}")
        if command_delay not in range(KL.MAX_CMD_DELAY + 1) or isinstance(command_delay, bool):
            raise ValueError(
                f"command_delay must be an integer 0..{KL.MAX_CMD_DELAY}, got {command_delay!r}"
            )
        if integration not in ("arc", "euler"):
            raise ValueError(f"integration must be 'arc' or 'euler', got {integration!r}")
        for name, v in (("ir_noise_sd", ir_noise_sd), ("wheel_noise_sd", wheel_noise_sd)):
            if v is not None and not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be >= 0, got {v!r}")
        if isinstance(robot, str):
            robot = planar_robot(robot, ir_noise_sd=ir_noise_sd, wheel_noise_sd=wheel_noise_sd)
        else:
            robot = as_planar_robot(robot)
            changes = {}
            if ir_noise_sd is not None:
                changes["ir_noise_sd"] = float(ir_noise_sd)
            if wheel_noise_sd is not None:
                changes["wheel_noise_sd"] = float(wheel_noise_sd)
            robot = robot.with_(**changes) if changes else robot
        self.robot = robot
        self.model = robot.model
        self.n_robots = n = int(n_robots)
        self.control_period = float(control_period)
        self.sensor_period = float(sensor_period)
        self.collision = collision
        self.separate_arenas = bool(separate_arenas)
        self.arena = arena if isinstance(arena, Arena) else planar_arena(arena)
        self.foraging = foraging
        self.start_clearance = float(start_clearance)
        self.rng = rng if rng is not None else np.random.default_rng()
        self._nrng, self._urng, self._prng = self.rng.spawn(3)
        self._pool_block = int(pool_block)

        m = self.model
        k = m.n_sensors
        self.n_groups = n if self.separate_arenas else 1
        self._gstart = (
            np.arange(n + 1, dtype=np.int64)
            if self.separate_arenas
            else np.array([0, n], np.int64)
        )
        self._grp = np.arange(n, dtype=np.int64) if self.separate_arenas else np.zeros(n, np.int64)
        self._box = is_plain_box(self.arena)

        mp = np.zeros(KL.N_MP)
        mp[KL.MP_RADIUS] = m.body_radius
        mp[KL.MP_OFFSET] = m.body_offset
        mp[KL.MP_AXIS] = m.wheel_axis
        mp[KL.MP_UPM] = m.speed_units_per_mps
        mp[KL.MP_MAXU] = m.max_speed_units
        mp[KL.MP_IR_RANGE] = m.ir_max_range
        mp[KL.MP_WHEEL_NOISE] = robot.wheel_noise_sd
        mp[KL.MP_IR_NOISE] = robot.ir_noise_sd
        mp[KL.MP_IR_ROUND] = 1.0 if robot.ir_round else 0.0
        mp[KL.MP_IR_SCALE] = robot.ir_input_scale
        mp[KL.MP_REACH] = robot.reach()
        x0, x1, y0, y1 = self.arena.bounds
        wp = np.zeros(KL.N_WP)
        wp[KL.WP_DT] = self.control_period
        wp[KL.WP_SENSOR_PERIOD] = self.sensor_period
        wp[KL.WP_BOX] = 1.0 if self._box else 0.0
        wp[KL.WP_X0], wp[KL.WP_X1], wp[KL.WP_Y0], wp[KL.WP_Y1] = x0, x1, y0, y1
        wp[KL.WP_COLLISION] = KL.COLLISION_REVERT if collision == "revert" else KL.COLLISION_SLIDE
        wp[KL.WP_FORAGE] = 1.0 if foraging is not None else 0.0
        wp[KL.WP_CMD_DELAY] = float(command_delay)
        wp[KL.WP_EULER] = 1.0 if integration == "euler" else 0.0
        self.command_delay = int(command_delay)
        self.integration = integration
        fp = foraging.vector() if foraging is not None else np.zeros(KL.N_FP)
        n_p = foraging.n_pucks if foraging is not None else 0
        self.n_inputs = k + (len(KL.TASK_INPUTS) if foraging is not None else 0)
        self.input_names = tuple(m.sensor_names) + (KL.TASK_INPUTS if foraging is not None else ())

        walls = self.arena.wall_boxes()
        self._mp, self._wp, self._fp = mp, wp, fp
        sp = np.asarray(m.sensor_poses, dtype=np.float64)
        # sensor x, y, yaw, cos(yaw), sin(yaw)
        self._sens = np.ascontiguousarray(
            np.concatenate((sp, np.cos(sp[:, 2:3]), np.sin(sp[:, 2:3])), axis=1)
        )
        self._rays = robot.ray_offsets()
        self._walls = walls
        self._cx = np.ascontiguousarray(m.ir_distance, dtype=np.float64)
        self._cy = np.ascontiguousarray(m.ir_value, dtype=np.float64)
        self._poses = np.zeros((n, 3))
        self._prev = np.zeros((n, 3))
        # the applied (left, right) pair, then the closed loop's waiting ones (command_delay)
        self._cmd = np.zeros((n, 2 + 2 * KL.MAX_CMD_DELAY))
        self._held = np.zeros((n, 2))  # set_wheel_speeds' pair when commands wait
        self._pucks = np.zeros((self.n_groups, max(n_p, 1), 2))[:, :n_p]
        self._pucks = np.ascontiguousarray(self._pucks)
        self._carrier = np.full((self.n_groups, n_p), -1, dtype=np.int64)
        self._carried = np.full(n, -1, dtype=np.int64)
        self._ev = np.zeros((n, KL.N_EV))
        self._prox = np.zeros((n, k))
        self._dist = np.full((n, k), np.inf)
        self._inputs = np.zeros((n, self.n_inputs))
        self._centres = np.zeros((n, 4))  # disc centre x, y, cos, sin of the heading
        self._near = np.zeros(max(walls.shape[0], 1), dtype=np.int64)
        self._istate = np.zeros(KL.N_IS, dtype=np.int64)
        self._npool = np.zeros(0)
        self._upool = np.zeros(0)
        self._max_units = float(m.max_speed_units)
        self._arrays = KL.KernelArrays(
            poses=self._poses,
            prev=self._prev,
            cmd=self._cmd,
            mp=mp,
            wp=wp,
            fp=fp,
            sens=self._sens,
            rays=self._rays,
            walls=walls,
            curve_x=self._cx,
            curve_y=self._cy,
            gstart=self._gstart,
            grp=self._grp,
            pucks=self._pucks,
            carrier=self._carrier,
            carried=self._carried,
            ev=self._ev,
            prox=self._prox,
            dist=self._dist,
            inputs=self._inputs,
            centres=self._centres,
            near=self._near,
            istate=self._istate,
            npool=self._npool,
            upool=self._upool,
        )
        self._refill()

        if start_poses is None:
            start_poses = self.sample_start_poses()
        self._place(np.asarray(start_poses, dtype=np.float64))
        if foraging is not None:
            self.scatter_pucks()
        self._sense()
        self._istate[KL.IS_NEXT_REFRESH] = 1

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def from_config(
        cls, cfg, n_robots: int, control_period: float, rng: np.random.Generator, **kwargs
    ) -> "PlanarWorld":
        """
        Build from a :class:`~.config.PlanarWorldConfig`.

        ``kwargs`` (robot, foraging, arena, …) override it -- a task that needs its own robot and
        mechanics passes them here.
        """
        args = {
            "arena": cfg.arena,
            "robot": cfg.robot,
            "sensor_period": cfg.sensor_period,
            "ir_noise_sd": cfg.ir_noise_sd,
            "wheel_noise_sd": cfg.wheel_noise_sd,
            "collision": cfg.collision,
            "separate_arenas": cfg.separate_arenas,
            "start_clearance": cfg.start_clearance,
        }
        args.update(kwargs)
        return cls(n_robots, control_period, rng, **args)

    def _args(self):
        """
        Return the kernel's arrays as the plain tuple its entry points take.

        ``tuple(self._arrays)`` (cached in ``_cached_args``; rebuilt when a pool is refilled).
        """
        self._cached_args = tuple(self._arrays)
        return self._cached_args

    def _refill(self) -> None:
        """
        Top up the pool(s) running low, keeping the numbers not yet used.

        Each pool has its own generator, so when and how often it is refilled never changes a run.
        """
        n, k = self.n_robots, self.model.n_sensors
        need_n = n * (2 * (self.robot.wheel_noise_sd > 0) + k * (self.robot.ir_noise_sd > 0))
        need_u = 2 * n * (self.foraging is not None)
        npos, upos = int(self._istate[KL.IS_NPOS]), int(self._istate[KL.IS_UPOS])
        if self._npool.shape[0] - npos < max(need_n, 1):
            block = max(self._pool_block, 256 * need_n)
            self._npool = np.concatenate((self._npool[npos:], self._nrng.standard_normal(block)))
            self._istate[KL.IS_NPOS] = 0
        if self._upool.shape[0] - upos < max(need_u, 2 * n):
            block = max(self._pool_block, 256 * need_u)
            self._upool = np.concatenate((self._upool[upos:], self._urng.random(block)))
            self._istate[KL.IS_UPOS] = 0
        self._arrays = self._arrays._replace(npool=self._npool, upool=self._upool)
        self._cached_args = tuple(self._arrays)

    def _place(self, poses: np.ndarray) -> None:
        if poses.shape != (self.n_robots, 3) or not np.all(np.isfinite(poses)):
            raise ValueError(
                f"start poses must be finite with shape ({self.n_robots}, 3), got {poses.shape}"
            )
        self._poses[:] = poses
        self._poses[:, 2] = np.arctan2(np.sin(poses[:, 2]), np.cos(poses[:, 2]))
        self._prev[:] = self._poses

    def sample_start_poses(self) -> np.ndarray:
        """
        Random poses clear of the walls (and of the other robots of the same arena).

        From ``rng``.
        """
        m = self.model
        if self.separate_arenas:
            return np.concatenate(
                [
                    self.arena.sample_start_poses(
                        1, self.rng, m.body_radius, m.body_offset, self.start_clearance
                    )
                    for _ in range(self.n_robots)
                ]
            )
        return self.arena.sample_start_poses(
            self.n_robots, self.rng, m.body_radius, m.body_offset, self.start_clearance
        )

    def _ensure_pools(self) -> None:
        """Refill the noise pools when they cannot serve one more world step."""
        if not K.pools_ok(
            self.n_robots,
            self.model.n_sensors,
            self._mp,
            self._wp,
            self._npool,
            self._upool,
            self._istate,
        ):
            self._refill()

    def _sense(self) -> None:
        self._ensure_pools()
        update_centres(self._poses, self._mp, self._centres)
        K.refresh_sensors(self._cached_args)

    # ------------------------------------------------------------------ WorldBackend
    @property
    def time(self) -> float:
        """Return the simulated seconds since construction / :meth:`reset`."""
        return int(self._istate[KL.IS_STEPS]) * self.control_period

    @property
    def steps(self) -> int:
        return int(self._istate[KL.IS_STEPS])

    def set_wheel_speeds(self, speeds: np.ndarray) -> None:
        """
        (n_robots, 2) left/right targets in robot units, clipped to ± max, held until changed.

        With a ``command_delay`` d the robots move with the speeds held d steps before (as in the
        closed loop, where a controller decides every step). Raises ValueError on a wrong shape or
        any NaN / infinite value (nothing changes then).
        """
        a = (
            speeds
            if type(speeds) is np.ndarray and speeds.dtype == np.float64
            else np.asarray(speeds, dtype=np.float64)
        )
        if a.shape != (self.n_robots, 2):
            raise ValueError(f"wheel speeds must have shape ({self.n_robots}, 2), got {a.shape}")
        out = self._cmd if self.command_delay == 0 else self._held
        if not K.clip_speeds(a, self._max_units, out):
            raise ValueError("wheel speeds must be finite numbers (got NaN or infinity)")

    @property
    def wheel_speeds(self) -> np.ndarray:
        """Return the held (clipped) wheel speeds [robot units]."""
        return self._cmd[:, :2].copy()

    def _queue_held(self) -> None:
        """With a command delay: the waiting speeds move up, the held ones join last."""
        d = self.command_delay
        self._cmd[:, : 2 * d] = self._cmd[:, 2: 2 * d + 2]
        self._cmd[:, 2 * d: 2 * d + 2] = self._held

    def step(self) -> None:
        """Advance by one control period (sensors refresh when a sensor period has elapsed)."""
        if self.command_delay:
            self._queue_held()
        if not K.step_n(1, *self._cached_args):
            self.step_many(1, _queued=True)

    def step_many(self, n_steps: int, _queued: bool = False) -> None:
        """Run ``n_steps`` steps with the held wheel speeds (one compiled call unless delayed)."""
        if self.command_delay:
            for s in range(n_steps):
                if not (_queued and s == 0):
                    self._queue_held()
                done = 0
                while not done:
                    done = K.step_n(1, *self._args())
                    if not done:
                        self._refill()
            return
        done = 0
        while done < n_steps:
            done += K.step_n(n_steps - done, *self._args())
            if done < n_steps:
                self._refill()

    def read_proximity(self) -> np.ndarray:
        """(n_robots, n_ir) raw IR values of the last sensor refresh (robot units)."""
        return self._prox.copy()

    def read_sensors(self) -> np.ndarray:
        """
        (n_robots, n_inputs) network inputs.

        IR values / ``ir_input_scale``, then, when foraging, carrying (0/1), puck and nest
        ((range − d)/range inside the cone, else 0).
        """
        return self._inputs.copy()

    def poses(self) -> np.ndarray:
        """(n_robots, 3) x [m], y [m], heading [rad] in (−π, π] of each wheel-axis midpoint."""
        return self._poses.copy()

    def events(self) -> dict[str, np.ndarray]:
        """
        Return what happened in the last step, per robot.

        ``pucks_delivered``, ``pucks_picked`` (counts of that step), their totals since
        construction / :meth:`reset`, and ``carrying``.
        """
        ev = self._ev
        return {
            "pucks_delivered": ev[:, KL.EV_DELIVERED].copy(),
            "pucks_picked": ev[:, KL.EV_PICKED].copy(),
            "pucks_delivered_total": ev[:, KL.EV_DELIVERED_TOTAL].copy(),
            "pucks_picked_total": ev[:, KL.EV_PICKED_TOTAL].copy(),
            "carrying": self._carried >= 0,
        }

    def close(self) -> None:
        """Nothing to release (kept for the interface)."""

    def __enter__(self) -> "PlanarWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ compiled closed loop
    def run_steps(
        self,
        controller,
        params: np.ndarray,
        state: np.ndarray,
        n_steps: int,
        reward=None,
        reward_params: np.ndarray | None = None,
        measure_from: int = 0,
    ) -> np.ndarray:
        """
        Run ``n_steps`` closed-loop steps in compiled code.

        Returns (n_robots,) summed rewards of the steps from ``measure_from`` on (zeros when
        ``reward`` is None).

        ``controller(i, prox, inputs, params, state, out2)`` and
        ``reward(i, cmd, prox_seen, inputs_seen, ev, reward_params) -> float`` are numba
        ``@njit`` functions reading row ``i`` of their 2-D arrays (see :mod:`.controllers`);
        ``params`` (n_robots, P) and
        ``state`` (n_robots, S) are float64 arrays, one row per robot (``state`` is the
        controller's own memory, e.g. recurrent node values; it is not reset here). The commands
        of the last step stay held.
        """
        from thymio_adapt.world.planar.controllers import no_reward

        n = self.n_robots
        params = np.ascontiguousarray(params, dtype=np.float64)
        state = np.ascontiguousarray(state, dtype=np.float64)
        if params.ndim != 2 or params.shape[0] != n or state.ndim != 2 or state.shape[0] != n:
            raise ValueError(
                f"params and state must be 2-D with {n} rows, got {params.shape}, {state.shape}"
            )
        if reward is None:
            reward = no_reward
        rp = (
            np.zeros(1)
            if reward_params is None
            else np.ascontiguousarray(reward_params, dtype=np.float64)
        )
        return self._bound_loop(controller, reward)(params, state, rp, n_steps, measure_from)

    def _bound_loop(self, ctrl, reward):
        """
        Return ``run(cparams, cstate, rparams, n_steps, measure_from) -> rewards``.

        The pair's cached loop (:func:`.jit_cache.loop_for`), else :func:`.kernel.run_loop`,
        called until ``n_steps`` are done (once at least, so ``n_steps=0`` only compiles or loads
        it), refilling the noise pools when one runs low; the scratch arrays are made once here.
        """
        n = self.n_robots
        seen_p = np.zeros_like(self._prox)
        seen_i = np.zeros_like(self._inputs)
        out2 = np.zeros(2)
        loop = K.loop_for(ctrl, reward)
        if loop is None:

            def loop(
                cparams, cstate, rparams, n_steps, measure_from, rewards, seen_p, seen_i, out2,
                args
            ):
                return K.run_loop(
                    ctrl,
                    cparams,
                    cstate,
                    reward,
                    rparams,
                    n_steps,
                    measure_from,
                    rewards,
                    seen_p,
                    seen_i,
                    True,  # any reward may read the sensor values seen
                    out2,
                    args,
                )

        def run(cparams, cstate, rparams, n_steps: int, measure_from: int) -> np.ndarray:
            rewards = np.zeros(n)
            done = 0
            while True:   # at least one call: run(0, ...) compiles (or loads) the loop
                done += loop(
                    cparams,
                    cstate,
                    rparams,
                    n_steps - done,
                    measure_from - done,
                    rewards,
                    seen_p,
                    seen_i,
                    out2,
                    self._cached_args,
                )
                if done >= n_steps:
                    if d:  # the last decision is held, as set_wheel_speeds would hold it
                        self._held[:] = self._cmd[:, 2 * d: 2 * d + 2]
                    return rewards
                self._refill()

        d = self.command_delay
        return run

    def closed_loop(self, controller, reward=None, reward_params: np.ndarray | None = None):
        """
        :meth:`run_steps` bound once to ``controller`` and ``reward``.

        ``run(params, state, n_steps, measure_from=0) -> rewards``, the same steps and sums, for a
        caller that runs many evaluations (seed 001: 20 000 per run). The pair's cached loop and
        the scratch arrays are looked up and made here, not per call, and C-contiguous float64
        ``params`` / ``state`` with one row per robot go straight to the compiled loop (anything
        else through :meth:`run_steps`, which converts or names the problem).
        """
        from thymio_adapt.world.planar.controllers import no_reward

        if reward is None:
            reward = no_reward
        rp = np.zeros(1) if reward_params is None else np.array(reward_params, dtype=np.float64)
        n = self.n_robots
        loop = self._bound_loop(controller, reward)
        f64 = np.dtype(np.float64)

        def ready(a):
            return (
                type(a) is np.ndarray
                and a.dtype == f64
                and a.ndim == 2
                and a.shape[0] == n
                and a.flags.c_contiguous
            )

        def run(params, state, n_steps: int, measure_from: int = 0) -> np.ndarray:
            if not (ready(params) and ready(state)):
                return self.run_steps(controller, params, state, n_steps, reward, rp, measure_from)
            return loop(params, state, rp, n_steps, measure_from)

        return run

    def compiled_loop(self, controller, reward):
        """
        Return the fast path of :class:`~thymio_adapt.world.base.CompiledLoop`.

        ``run(n_steps, measure)`` runs ``n_steps`` closed-loop steps in one compiled call
        (the pair's cached loop, :func:`.jit_cache.loop_for`, else :func:`.kernel.run_loop`) and
        returns the (n_robots,) summed rewards (zeros unless ``measure``); ``run(0, ...)`` only
        compiles (or loads the cached loop). Same bits as the step loop
        (``read_proximity`` → controller → ``set_wheel_speeds`` → ``step``, rewards from the
        commands and the readings seen) as long as no command exceeds the robot's maximum
        (``set_wheel_speeds`` would clip it first, the kernel clips after the wheel noise):
        otherwise, or with another number of sensors or arrays the kernel cannot take, None.
        The controller's ``params`` / ``state`` are read live (``load`` writes into them).
        """
        n = self.n_robots

        def usable(a, ndim):
            return (
                isinstance(a, np.ndarray)
                and a.dtype == np.float64
                and a.ndim == ndim
                and a.flags.c_contiguous
                and (ndim == 1 or a.shape[0] == n)
            )

        if not (
            controller.max_output <= self._max_units
            and controller.n_sensors == self.model.n_sensors
            and usable(controller.params, 2)
            and usable(controller.state, 2)
            and usable(reward.params, 1)
        ):
            return None
        ctrl, cparams, cstate = controller.step, controller.params, controller.state
        rstep, rparams = reward.step, reward.params
        loop = self._bound_loop(ctrl, rstep)

        def run(n_steps: int, measure: bool) -> np.ndarray:
            return loop(cparams, cstate, rparams, n_steps, 0 if measure else n_steps)

        return run

    # ------------------------------------------------------------------ extras
    def set_pose(self, i: int, x: float, y: float, theta: float) -> None:
        """
        Teleport robot ``i``.

        Sensors keep their values until the next refresh (:meth:`refresh_sensors` reads the new
        scene at once).
        """
        if not 0 <= i < self.n_robots:
            raise IndexError(f"robot index {i} out of range 0..{self.n_robots - 1}")
        if not all(math.isfinite(v) for v in (x, y, theta)):
            raise ValueError("pose must be finite")
        self._poses[i] = x, y, math.atan2(math.sin(theta), math.cos(theta))
        self._prev[i] = self._poses[i]
        p = self._carried[i]
        if p >= 0:
            off = self.model.body_offset
            self._pucks[self._grp[i], p] = x + off * math.cos(theta), y + off * math.sin(theta)

    def refresh_sensors(self) -> np.ndarray:
        """Measure now (noise from the pool) and return the new IR readings."""
        self._sense()
        return self._prox.copy()

    def last_distances(self) -> np.ndarray:
        """
        (n_robots, n_ir) noise-free nearest-ray distances [m] of the last refresh.

        Inf = none.
        """
        return self._dist.copy()

    def reset(self, start_poses: np.ndarray | None = None) -> None:
        """
        Stop all robots, place them at ``start_poses`` (default: fresh random ones), time 0.

        Event totals 0, pucks scattered anew and dropped by their carriers.
        """
        self._cmd[:] = 0.0
        self._held[:] = 0.0
        self._place(
            np.asarray(
                self.sample_start_poses() if start_poses is None else start_poses, dtype=np.float64
            )
        )
        self._istate[KL.IS_STEPS] = 0
        self._ev[:] = 0.0
        if self.foraging is not None:
            self.scatter_pucks()
        self._sense()
        self._istate[KL.IS_NEXT_REFRESH] = 1

    # -- foraging ---------------------------------------------------------------------------
    def puck_positions(self) -> np.ndarray:
        """(n_arenas, n_pucks, 2) puck centres (a carried puck sits on its robot's centre)."""
        return self._pucks.copy()

    def puck_carriers(self) -> np.ndarray:
        """(n_arenas, n_pucks) index of the robot carrying each puck, −1 when free."""
        return self._carrier.copy()

    def set_pucks(self, positions: np.ndarray) -> None:
        """
        Place the free pucks (n_arenas, n_pucks, 2) and drop carried ones there.

        Tests, replays.
        """
        pos = np.asarray(positions, dtype=np.float64)
        if pos.shape != self._pucks.shape or not np.all(np.isfinite(pos)):
            raise ValueError(
                f"puck positions must be finite with shape {self._pucks.shape}, got {pos.shape}"
            )
        self._pucks[:] = pos
        self._carrier[:] = -1
        self._carried[:] = -1

    def scatter_pucks(self) -> None:
        """
        Every puck free at a random place.

        Radius U(r_min, r_max) around the nest, angle U(0, 2π).
        """
        self._carrier[:] = -1
        self._carried[:] = -1
        for g in range(self.n_groups):
            for p in range(self._pucks.shape[1]):
                self._ensure_pools()
                respawn_puck(self._pucks, g, p, self._fp, self._upool, self._istate)

    def against_walls(self, margin: float) -> np.ndarray:
        """(n_robots,) bool: body centre closer than ``margin`` to a wall surface."""
        c = self._centres_now()
        return wall_distance(self.arena, c[:, 0], c[:, 1]) < margin

    def reposition_against_walls(self, margin: float, max_tries: int = 10_000) -> np.ndarray:
        """
        Seed 001's on-line rule.

        Every robot whose centre is within ``margin`` of a wall goes to a random free place -- x, y
        uniform over the floor shrunk by 2·margin on each side, heading turned by U(−2π, 2π)
        (RoundForageEnvironment.placeRobots / generateRandomPosition with ``wallThickness`` =
        margin) -- clear of walls and of the robots of its arena. A carried puck stays carried.
        Returns the mask of robots moved; sensors are refreshed when any moved.
        """
        if not margin >= 0:
            raise ValueError(f"margin must be >= 0, got {margin!r}")
        moved = self.against_walls(margin)
        if not moved.any():
            return moved
        x0, x1, y0, y1 = self.arena.bounds
        lo = np.array([x0 + 2 * margin, y0 + 2 * margin])
        hi = np.array([x1 - 2 * margin, y1 - 2 * margin])
        if np.any(hi < lo):
            raise ValueError(f"margin {margin} leaves no free floor in arena {self.arena.name!r}")
        r = self.model.body_radius
        off = self.model.body_offset
        need = max(margin, r + self.start_clearance) if not self._box else margin
        for i in np.flatnonzero(moved):
            for _ in range(max_tries):
                cx, cy = self._prng.uniform(lo, hi)
                turn = self._prng.uniform(-1.0, 1.0) * 2 * math.pi
                if (
                    not self._box
                    and wall_distance(self.arena, np.array([cx]), np.array([cy]))[0] < need
                ):
                    continue
                g = self._grp[i]
                others = [j for j in range(self._gstart[g], self._gstart[g + 1]) if j != i]
                if others:
                    c = self._centres_now()[others]
                    if np.min(np.hypot(c[:, 0] - cx, c[:, 1] - cy)) < 2 * r + self.start_clearance:
                        continue
                th = self._poses[i, 2] + turn
                self.set_pose(int(i), cx - off * math.cos(th), cy - off * math.sin(th), th)
                break
            else:
                raise RuntimeError(
                    f"could not find a free place for robot {i} in arena {self.arena.name!r}"
                )
        self._sense()
        return moved

    def _centres_now(self) -> np.ndarray:
        off = self.model.body_offset
        p = self._poses
        return np.stack((p[:, 0] + off * np.cos(p[:, 2]), p[:, 1] + off * np.sin(p[:, 2])), axis=1)
