"""
Seed 001's foraging task: collect pucks, bring them to the nest in the centre of the arena.

The mechanics run inside the planar world's numba kernel (:mod:`thymio_adapt.world.planar.kernel`:
pick-up, delivery, respawn, puck and nest sensors); this module holds the task's configuration,
sets the world up for it (:meth:`ForagingTaskConfig.world_kwargs`, the seam the planar world's
factory calls) and scores evaluations (:class:`Foraging`).

Rules (paper sec. 3.1-3.2; original code ``ci-group/ECAL_SocialLearning``)
- each robot in a square arena of its own, nest in the centre, ``pucks`` pucks placed at random at
  the start of a run; a robot carries one puck at a time; a puck brought into the nest is counted
  and moved at once to a new random place (RoundForageEnvironment.update);
- fitness of one evaluation = pucks delivered in ``steps`` control steps
  (ForagingEvaluationFunction: 1000 × pucks, the carrying term is never added; the paper reports
  pucks);
- on-line: nothing is reset between evaluations, except that a robot whose centre is within
  ``wall_margin`` of a wall is put at a random place at the start of an evaluation
  (RoundForageEnvironment.placeRobots);
- inputs: the IR sensors, then carrying (0/1), puck and nest ((range − d)/range for the nearest
  puck / the nest inside the cone, else 0) -- forage.conf's input order; e-puck: 11 inputs,
  Thymio: 10. Outputs: 2 wheel speeds; a network with outputs o in [0, 1] drives
  (o − 0.5)·2·max_speed (TwoWheelActuator.setLeftWheelSpeed), :func:`outputs_to_wheels`.

Where we differ from JBotEvolver (all small, all ours): a command acts in the step it is given
(JBotEvolver moves with the previous step's speeds, then applies the new ones); the drive is
the exact arc (JBotEvolver: an Euler step); a free puck a robot runs into is pushed wholly out of
its way (JBotEvolver: robot and puck move half each); the body is the paper's 7 cm.

Seed 001 steps its world every 0.1 s (JBotSim Simulator.java ``timeDelta``): run this task with
``timing.control_period = 0.1`` and the world's ``sensor_period = 0.1``.

The reward of a step is :func:`thymio_adapt.world.planar.kernel.delivered_reward` (the kernel's
uncounted twin of the controllers' one); :meth:`Foraging.begin` asks the world to re-place robots
only when one may be near a wall (:meth:`Foraging._clear_of_walls`).

May import numpy, pydantic, :mod:`thymio_adapt.config` and :mod:`thymio_adapt.world.planar`
(a task is defined on a world's mechanics; the world never imports a task).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from thymio_adapt.config.base import Section
from thymio_adapt.config.registry import register
from thymio_adapt.tasks import TaskBase


class ForagingTaskConfig(Section):
    """Foraging (seed 001). Every default names its source in the original code or the paper."""

    name: Literal["foraging"] = "foraging"
    robot: Literal["epuck", "thymio"] = Field(
        "epuck",
        description="epuck: the seed's robot, 8 IR -> 11 inputs; thymio: 7 IR -> 10 inputs",
    )
    pucks: int = Field(
        5, ge=1, le=1000, description="pucks per arena (paper; forage.conf numberofpreys=5)"
    )
    steps: int = Field(
        1000,
        ge=1,
        le=1_000_000,
        description="control steps per evaluation (paper; forage.conf steps=1000)",
    )
    max_fitness: float = Field(
        12.0,
        gt=0.0,
        le=1e6,
        description="reference maximum: the seed's maximum observed fitness (paper sec. 2)",
    )
    arena_width: float = Field(
        4.0,
        gt=0.2,
        le=100.0,
        description="side of the square floor [m] (JBotSim Environment.java default 4)",
    )
    wall_thickness: float = Field(
        0.1,
        gt=0.0,
        le=1.0,
        description="outer wall thickness [m] (RoundForageEnvironment.java wallThickness)",
    )
    nest_radius: float = Field(
        0.5,
        gt=0.0,
        le=50.0,
        description="nest radius [m] (RoundForageEnvironment.java nestlimit default 0.5)",
    )
    forage_limit: float = Field(
        2.0,
        gt=0.0,
        le=50.0,
        description="puck respawn radius = U*(forage_limit - nest - wall) + 1.1*nest [m] "
        "(RoundForageEnvironment.java foragelimit 2.0, newRandomPosition)",
    )
    pick_distance: float = Field(
        0.05,
        ge=0.0,
        le=1.0,
        description="a puck is picked when its centre is this close to the robot's rim [m] "
        "(RoundForageEnvironment.java maxpickdistance 0.05)",
    )
    puck_radius: float = Field(
        0.025, gt=0.0, le=0.5, description="[m] (RoundForageEnvironment.java PREY_RADIUS)"
    )
    sensor_cone_deg: float = Field(
        45.0,
        gt=0.0,
        lt=360.0,
        description="opening of the puck and nest sensors [deg] (paper; forage.conf angle=45)",
    )
    puck_sensor_range: float = Field(
        2.5,
        gt=0.0,
        le=100.0,
        description="[m] (forage.conf PreySensor range=2.5; paper: 'about 60' % of the width)",
    )
    nest_sensor_range: float = Field(
        2.5, gt=0.0, le=100.0, description="[m] (forage.conf NestSensor range=2.5)"
    )
    reposition: bool = Field(
        True,
        description="move a robot pressed against a wall at the start of an evaluation "
        "(paper sec. 3.2)",
    )
    wall_margin: float = Field(
        0.1,
        ge=0.0,
        le=1.0,
        description="'against a wall' = centre closer than this to a wall [m]; new place uniform "
        "over the floor shrunk by 2x this (RoundForageEnvironment.placeRobots, "
        "wallThickness)",
    )
    separate_arenas: bool = Field(
        True, description="each robot in an arena of its own (paper sec. 3.3, 4)"
    )
    collision: Literal["revert", "slide"] = Field(
        "revert",
        description="robot at a wall: revert = back to its previous position (JBotEvolver "
        "SimpleCollisionManager); slide = pushed out along the wall",
    )
    command_delay: int = Field(
        2,
        ge=0,
        le=2,
        description="control steps between a pose and the wheel command it causes, beyond ours "
        "(sense, decide, move): JBotEvolver's Simulator.performOneSimulationStep (lines "
        "165-195) decides on the sensors read in the step before, and a robot moves with the "
        "speeds its actuator set in the step before (DifferentialDriveRobot.updateActuators: "
        "move, then actuator.apply): 2; 0 = act at once",
    )
    integration: Literal["euler", "arc"] = Field(
        "euler",
        description="euler = JBotEvolver's step along the old heading, then the turn "
        "(DifferentialDriveRobot.updateActuators lines 45-49); arc = the exact arc",
    )
    push_pucks: bool = Field(
        True,
        description="free pucks a robot runs into are pushed aside (JBotEvolver moves "
        "robot and puck half each; ours moves the puck only: our choice)",
    )
    body_radius: float | None = Field(
        None,
        gt=0.0,
        le=0.5,
        description="None = the robot model's (e-puck 0.035 m, paper '7 cm'; the original "
        "code ran JBotEvolver's default 0.05, Robot.java). e-puck only: sensors "
        "stay on the rim and the wheel axis = diameter (DifferentialDriveRobot)",
    )
    wheel_noise_sd: float | None = Field(
        None,
        ge=0.0,
        le=1.0,
        description="None = the robot's own (e-puck 0.05, TwoWheelActuator.java NOISESTDEV)",
    )
    ir_noise_sd: float | None = Field(
        None,
        ge=0.0,
        le=1000.0,
        description="None = the robot's own (e-puck 0: ConeTypeSensor.java has no noise) "
        "for the e-puck, the world's ir_noise_sd for the Thymio",
    )

    @model_validator(mode="after")
    def _geometry(self):
        half = self.arena_width / 2
        if self.forage_limit - self.nest_radius - self.wall_thickness < 0:
            raise ValueError(
                f"need forage_limit >= nest_radius + wall_thickness, got {self.forage_limit}, "
                f"{self.nest_radius}, {self.wall_thickness}"
            )
        if self.respawn_max >= half:
            raise ValueError(
                "pucks would respawn outside the arena: respawn radius up to "
                f"{self.respawn_max:.3f} m >= arena_width/2 = {half}"
            )
        if 4 * self.wall_margin >= self.arena_width:
            raise ValueError(
                f"wall_margin {self.wall_margin} leaves no floor for re-placed robots"
            )
        return self

    @property
    def respawn_min(self) -> float:
        return 1.1 * self.nest_radius

    @property
    def respawn_max(self) -> float:
        return self.forage_limit - self.nest_radius - self.wall_thickness + 1.1 * self.nest_radius

    @property
    def n_inputs(self) -> int:
        return (8 if self.robot == "epuck" else 7) + 3

    def world_kwargs(self, backend: str, world_section=None) -> dict | None:
        """Return the planar world's keyword arguments for this task; None for other backends."""
        return planar_world_kwargs(self, world_section) if backend == "planar" else None

    def check_world(self, world_section) -> None:
        """
        Refuse a planar world setting this task overrides, unless it agrees (ValueError).

        The task sets its world up itself (:func:`planar_world_kwargs`): its robot, arena,
        arenas, collisions and wheel noise, and the IR noise of the e-puck. A ``world.*`` value
        of those that is not the world's default and differs from the task's would be ignored
        without a word; it names the ``task.*`` field that decides instead.
        """
        if getattr(world_section, "backend", None) != "planar":
            return
        decided = {
            name: (f"task.{name} = {getattr(self, name)!r}", getattr(self, name))
            for name in ("robot", "separate_arenas", "collision", "wheel_noise_sd")
        }
        decided["arena"] = ("its own 'forage' arena, task.arena_width wide", "forage")
        if self.robot == "epuck" or self.ir_noise_sd is not None:
            decided["ir_noise_sd"] = (f"task.ir_noise_sd = {self.ir_noise_sd!r}", self.ir_noise_sd)
        fields = type(world_section).model_fields
        for name, (owner, value) in decided.items():
            given = getattr(world_section, name)
            if given != fields[name].default and given != value:
                raise ValueError(
                    f"world.{name} = {given!r} would be ignored: the foraging task decides it "
                    f"({owner}); set the task's instead"
                )


def foraging_setup(cfg: ForagingTaskConfig):
    """Return the kernel's foraging mechanics for ``cfg`` (a ``ForagingSetup``)."""
    from thymio_adapt.world.planar.foraging_setup import ForagingSetup

    return ForagingSetup(
        n_pucks=cfg.pucks,
        nest_radius=cfg.nest_radius,
        pick_distance=cfg.pick_distance,
        cone=math.radians(cfg.sensor_cone_deg),
        puck_range=cfg.puck_sensor_range,
        nest_range=cfg.nest_sensor_range,
        respawn_min=cfg.respawn_min,
        respawn_max=cfg.respawn_max,
        puck_radius=cfg.puck_radius,
        push_pucks=cfg.push_pucks,
    )


def foraging_robot(cfg: ForagingTaskConfig, world_ir_noise_sd: float | None = None):
    """Return the :class:`~thymio_adapt.world.planar.model.PlanarRobot` the task runs."""
    from thymio_adapt.world.planar.model import planar_robot

    ir_sd = cfg.ir_noise_sd
    if ir_sd is None and cfg.robot == "thymio":
        ir_sd = world_ir_noise_sd
    robot = planar_robot(cfg.robot, ir_noise_sd=ir_sd, wheel_noise_sd=cfg.wheel_noise_sd)
    if cfg.body_radius is not None:
        if cfg.robot != "epuck":
            raise ValueError(
                "task.body_radius: only the e-puck's body can be resized (got robot 'thymio')"
            )
        r = cfg.body_radius
        m = robot.model
        poses = m.sensor_poses.copy()
        poses[:, 0] = m.body_offset + r * np.cos(poses[:, 2])
        poses[:, 1] = r * np.sin(poses[:, 2])
        poses.setflags(write=False)
        robot = robot.with_(model=replace(m, body_radius=r, wheel_axis=2 * r, sensor_poses=poses))
    return robot


def planar_world_kwargs(cfg: ForagingTaskConfig, world_cfg=None) -> dict:
    """
    Return the keyword arguments of a planar world for this task.

    For :class:`~thymio_adapt.world.planar.world.PlanarWorld`: robot, arena, mechanics, arenas,
    collisions; noise left to the robot unless set.
    """
    from thymio_adapt.world.planar.arenas import forage_arena

    world_sd = getattr(world_cfg, "ir_noise_sd", None)
    return {
        "robot": foraging_robot(cfg, world_sd),
        "arena": forage_arena(cfg.arena_width, cfg.wall_thickness),
        "foraging": foraging_setup(cfg),
        "separate_arenas": cfg.separate_arenas,
        "collision": cfg.collision,
        "command_delay": cfg.command_delay,
        "integration": cfg.integration,
        "ir_noise_sd": None,
        "wheel_noise_sd": None,
    }


def make_foraging_world(
    cfg: ForagingTaskConfig,
    n_robots: int,
    rng: np.random.Generator,
    control_period: float = 0.1,
    world_cfg=None,
):
    """Return a planar world set up for the task (seed 001: 0.1 s steps, sensors every step)."""
    from thymio_adapt.world.planar.config import PlanarWorldConfig, make_planar_world

    if world_cfg is None:
        world_cfg = PlanarWorldConfig(
            arena="forage", robot=cfg.robot, sensor_period=control_period
        )
    return make_planar_world(world_cfg, n_robots, control_period, rng, task=cfg)


def outputs_to_wheels(outputs: np.ndarray, max_speed: float) -> np.ndarray:
    """(n, 2) network outputs in [0, 1] → wheel speeds (o − 0.5)·2·max (TwoWheelActuator)."""
    return (np.asarray(outputs, dtype=np.float64) - 0.5) * 2.0 * max_speed


class Foraging(TaskBase):
    """
    Scores evaluations.

    A robot's reward of a step is the pucks it delivered in that step, so an evaluation's fitness
    is the pucks delivered between :meth:`begin` and the end.

    Task contract (:mod:`thymio_adapt.tasks`): ``begin(world)``, ``step_reward(motors, inputs,
    world) -> (n,)``, ``end(world) -> (n,)`` (a final bonus: zeros here), ``max_fitness``.
    ``world`` is a planar world built with :func:`planar_world_kwargs` (``events()`` and
    ``reposition_against_walls``).
    """

    def __init__(self, cfg: ForagingTaskConfig, n_robots: int = 1):
        super().__init__(n_robots)
        self.cfg = cfg
        self.max_fitness = float(cfg.max_fitness)
        self.steps = int(cfg.steps)
        self._start: np.ndarray | None = None
        self.repositioned: np.ndarray | None = None
        self._box_cache: tuple | None = None  # (world, plain-box bounds or None, |body offset|)
        self._loop_cache: tuple | None = None  # (world, controller, the world's bound loop)

    def begin(self, world) -> None:
        """Start an evaluation: re-place robots pressed against a wall (the seed's rule)."""
        if world is None:
            raise RuntimeError("the foraging task needs the planar world (got no world)")
        if self.cfg.reposition:
            if self._clear_of_walls(world):
                self.repositioned = np.zeros(world.n_robots, dtype=bool)
            else:
                self.repositioned = world.reposition_against_walls(self.cfg.wall_margin)
        else:
            self.repositioned = np.zeros(world.n_robots, dtype=bool)
        self._start = world.events()["pucks_delivered_total"].copy()

    def _clear_of_walls(self, world) -> bool:
        """
        Tell whether no robot can be within ``wall_margin`` of a wall, tested on the poses alone.

        In a plain walled box (walls outside the floor, nothing inside) a point's distance to any
        wall is at least its distance to the rim of the floor, and the body centre is at most
        ``|body_offset|`` from the pose point; 1e-9 m of slack covers rounding. Then
        ``reposition_against_walls`` would move nobody and draw nothing, and its NumPy work (about
        a tenth of a short evaluation's time) is skipped. False = ask the world.
        """
        box = self._box_cache
        if box is None or box[0] is not world:
            from thymio_adapt.world.planar.arenas import is_plain_box

            arena = getattr(world, "arena", None)
            bounds = arena.bounds if arena is not None and is_plain_box(arena) else None
            box = self._box_cache = (world, bounds, abs(float(world.model.body_offset)))
        _, bounds, off = box
        if bounds is None:
            return False
        x0, x1, y0, y1 = bounds
        p = world.poses()
        need = self.cfg.wall_margin + off + 1e-9
        for x, y in zip(p[:, 0].tolist(), p[:, 1].tolist()):
            if not min(x - x0, x1 - x, y - y0, y1 - y) > need:
                return False
        return True

    def step_reward(self, motors: np.ndarray, inputs: np.ndarray, world=None) -> np.ndarray:
        """Pucks delivered in the world's last step, per robot."""
        return world.events()["pucks_delivered"]

    def end(self, world) -> np.ndarray:
        """No final bonus (the deliveries were counted step by step)."""
        return np.zeros(self.n_robots)

    def delivered(self, world) -> np.ndarray:
        """(n,) pucks delivered since :meth:`begin` (= the evaluation's fitness so far)."""
        if self._start is None:
            raise RuntimeError("delivered() before begin()")
        return world.events()["pucks_delivered_total"] - self._start

    def evaluate(self, world, controller, params: np.ndarray, state: np.ndarray) -> np.ndarray:
        """
        One whole evaluation in compiled code.

        :meth:`begin`, ``steps`` closed-loop steps with the numba ``controller`` (see
        :mod:`thymio_adapt.world.planar.controllers`); returns the (n,) fitness. The world's loop
        for the controller is bound once
        (:meth:`~thymio_adapt.world.planar.world.PlanarWorld.closed_loop`) and kept for the next
        evaluation in the same world.
        """
        loop = self._loop_cache
        if loop is None or loop[0] is not world or loop[1] is not controller:
            from thymio_adapt.world.planar.kernel import delivered_reward

            bind = getattr(world, "closed_loop", None)
            if bind is not None:
                run = bind(controller, delivered_reward)
            else:

                def run(params, state, n_steps):
                    return world.run_steps(
                        controller, params, state, n_steps, reward=delivered_reward
                    )

            loop = self._loop_cache = (world, controller, run)
        self.begin(world)
        return loop[2](params, state, self.steps)


def make_foraging_task(cfg, n_robots: int = 1, robot=None) -> Foraging:
    """
    Task-registry factory.

    ``cfg`` is the experiment configuration (``cfg.task`` a :class:`ForagingTaskConfig`).
    """
    return Foraging(cfg.task, n_robots)


register("task", ForagingTaskConfig, make_foraging_task)
