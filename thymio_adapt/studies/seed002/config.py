"""
Configuration of seed 002 (DLES): budgets, variant, arena, body, motors, sensors, physics, NEAT.

Defaults are the seed's Table I budget; Table II's five ablation budgets are named presets
(``budget: setup3`` or ``budget: {outer_population: ...}``). Each field's description says where
its number comes from: P = the seed paper, AREF = its original code (AutonomousRoboticEvolution/
AREFramework; file named), NN2 = the nn2 CPPN library that code uses, MNEAT = MultiNEAT (the
HyperNEAT library of AREF's FixedMorphology substrates), OURS = our choice (measured where said).

May import pydantic and the project's ``config``.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from thymio_adapt.config import ConfigError, Section

Variant = Literal["evolution_only", "baldwinian", "lamarckian"]
ArenaName = Literal["escape_room", "amphitheatre", "escape_amphitheatre"]
VARIANTS: tuple[str, ...] = ("evolution_only", "baldwinian", "lamarckian")
ARENAS: tuple[str, ...] = ("escape_room", "amphitheatre", "escape_amphitheatre")


class DlesBudget(Section):
    """Computational budget (P Table I: 50 / 10 / 25 / 10 = 125 500 evaluations)."""

    outer_population: int = Field(
        50, ge=2, le=10_000, description="P Table I: evolution population"
    )
    outer_generations: int = Field(
        10, ge=1, le=10_000, description="P Table I: evolution generations"
    )
    inner_population: int = Field(
        25, ge=2, le=10_000, description="P Table I: learning population"
    )
    inner_generations: int = Field(
        10, ge=1, le=10_000, description="P Table I: learning generations"
    )

    def evaluations(self, learning: bool = True) -> int:
        """
        P Sec. IV-C: pop·gen·learn_pop·learn_gen + pop·gen (learning variants).

        Pop·gen otherwise.
        """
        outer = self.outer_population * self.outer_generations
        return outer * (self.inner_population * self.inner_generations + 1) if learning else outer


#: P Table II: the ablation setups
BUDGET_PRESETS: dict[str, dict[str, int]] = {
    "setup1": {
        "outer_population": 50,
        "outer_generations": 10,
        "inner_population": 25,
        "inner_generations": 10,
    },
    "setup2": {
        "outer_population": 100,
        "outer_generations": 10,
        "inner_population": 25,
        "inner_generations": 10,
    },
    "setup3": {
        "outer_population": 50,
        "outer_generations": 20,
        "inner_population": 25,
        "inner_generations": 10,
    },
    "setup4": {
        "outer_population": 50,
        "outer_generations": 10,
        "inner_population": 50,
        "inner_generations": 10,
    },
    "setup5": {
        "outer_population": 50,
        "outer_generations": 10,
        "inner_population": 25,
        "inner_generations": 20,
    },
}


class DlesBodyConfig(Section):
    """Body decoding and masses (AREF morphology_constants.hpp / Morphology_CPPNMatrix.cpp)."""

    head_slots: int = Field(8, ge=0, le=16, description="P: the head has 8 electrical connections")
    max_organs: int = Field(
        16, ge=0, le=16, description="P / AREF organ_trait_limit: at most 16 organs"
    )
    max_head_joints: int = Field(
        4, ge=0, le=8, description="AREF check_repress_organs: legs limited to 4"
    )
    max_chain_depth: int = Field(
        4, ge=1, le=8, description="AREF dimension_limit 0.55 m = 0.23 + 4 x 0.08 m joints"
    )
    organ_threshold: float = Field(
        0.0,
        ge=-1e9,
        le=1.0,
        description="OURS: highest organ output must exceed this "
        "(AREF places an organ at every surface site; -1e9 reproduces that)",
    )
    skeleton_input_divisor: float = Field(
        1.0,
        ge=0.1,
        le=10,
        description="AREF GenomeDecoder.cpp:153-156: the skeleton query gets the raw voxel "
        "indices -5..5 (divisor 1); 5 scales them to [-1, 1]",
    )
    organ_input_divisor: float = Field(
        1.0,
        ge=0.1,
        le=10,
        description="AREF Morphology_CPPNMatrix.cpp:537-540 of the segmented-leg branches "
        "(learning_algos, icra_2025): raw indices (1); main's :437-443 divides by 5",
    )
    gripper_access: bool = Field(
        True,
        description="P Sec. III-A / AREF Organ.cpp:348-419, 288-299: an organ the assembly "
        "gripper cannot reach is removed (box proxy of the gripper, robots/modular/constants.py)",
    )
    gripper_reach: float = Field(
        0.20,
        ge=0.0,
        le=1.0,
        description="OURS [m]: gripper proxy length out from the mount face (AREF Organ.cpp:"
        "379-390 places the gripper models 0.17-0.24 m back from the organ connector)",
    )
    gripper_clearance: float = Field(
        0.0,
        ge=0.0,
        le=0.05,
        description="OURS [m]: gripper proxy margin around the organ (finger thickness, unknown:"
        " 0 only asks the organ's insertion path to be free)",
    )
    size_limit: float = Field(
        0.55,
        gt=0.0,
        le=100.0,
        description="AREF morphology_constants.hpp:8 dimension_limit 0.55 m (defined, never "
        "applied there); OURS as P's rule: an organ making the rest-pose bounding box larger "
        "along x, y or z is removed",
    )
    head_mass: float = Field(
        0.503, gt=0, le=10, description="AREF convex_decomposition: head organ 503 g [kg]"
    )
    voxel_mass: float = Field(
        0.00116, gt=0, le=1, description="AREF: skeleton mass = voxels x 0.00116 + 0.114 kg"
    )
    wheel_mass: float = Field(0.10, gt=0, le=10, description="OURS [kg]")
    sensor_mass: float = Field(0.03, gt=0, le=10, description="OURS [kg]")
    joint_mass: float = Field(0.10, gt=0, le=10, description="OURS [kg]")
    caster_mass: float = Field(0.05, gt=0, le=10, description="OURS [kg]")
    wheel_radius: float = Field(0.035, gt=0.005, le=0.2, description="OURS [m]")
    caster_radius: float = Field(
        0.02, gt=0.005, le=0.1, description="OURS [m]; ball bottom level with the wheel bottom"
    )


class DlesMotorConfig(Section):
    """Motor limits (AREF simulation/models/organs/README.md torques)."""

    wheel_torque: float = Field(
        0.183, gt=0, le=100, description="AREF organs README: standard motor 0.183 Nm"
    )
    wheel_max_speed: float = Field(
        10.0, gt=0, le=200, description="OURS: wheel speed at output 1 [rad/s]"
    )
    joint_torque: float = Field(
        0.287, gt=0, le=100, description="AREF organs README: joint 'Mid' 0.287 Nm"
    )
    joint_range: float = Field(
        1.5708, gt=0, le=3.1416, description="OURS: target angle at output +-1 [rad]"
    )
    joint_max_speed: float = Field(
        6.0, gt=0, le=100, description="OURS: servo speed limit [rad/s]"
    )
    joint_control: Literal["oscillatory", "position"] = Field(
        "oscillatory",
        description="AREF morphneuro parameters.csv:105 jointControllerType 2 = OSCILLATORY "
        "(Settings.h:386-390, Morphology.cpp:41-48): each step the target moves by "
        "A f dt cos(f t), f from the command (misc/utilities.cpp:57-69); position = AREF "
        "DIRECT (coppelia_communication.cpp:193-196): target = command x joint_range",
    )
    oscillator_amplitude: float = Field(
        1.3963,
        gt=0,
        le=3.1416,
        description="AREF misc/utilities.cpp:58,63-67: amplitude pi/2 x 8/9 and target clip "
        "4/9 pi, both 80 deg [rad]; the target is also kept inside +-joint_range",
    )
    oscillator_max_frequency: float = Field(
        3.0,
        gt=0,
        le=100,
        description="AREF misc/utilities.cpp:59-60: f = 1.5 (command + 1), 0..3 [rad/s]",
    )


class DlesSensorConfig(Section):
    """
    Sensor organ: a time-of-flight distance ray and an IR beacon receiver.

    2 inputs per sensor.

    2 inputs per sensor.

    2 inputs per sensor.
    """

    range: float = Field(  # noqa: A003
        1.0, gt=0.01, le=10, description="OURS: distance ray length [m]"
    )
    beacon_fov: float = Field(
        90.0, gt=0, le=360, description="OURS: beacon receiver field of view [deg]"
    )
    beacon_height: float = Field(
        0.1, ge=0, le=1, description="OURS: beacon point above the target's floor [m]"
    )


class DlesPhysicsConfig(Section):
    """
    Simulation settings.

    Engine, time step and solver iterations chosen by convergence on evolved robots
    (studies/seed002/convergence.py, docs/seed002.md).
    """

    evaluation_time: float = Field(30.0, gt=0, le=3600, description="P: 30 s per evaluation [s]")
    control_period: float = Field(
        0.05,
        gt=0,
        le=1,
        description="OURS: controller period [s] (CoppeliaSim's default 50 ms step)",
    )
    substeps: int = Field(
        24,
        ge=1,
        le=100,
        description="OURS (measured, studies/seed002/convergence.py): 24 x 2.08 ms per 50 ms; "
                    "the bests evolved here keep fitness and ranking at 48 x 200 (20 of 20, "
                    "Spearman rho 0.98)",
    )
    solver_iterations: int = Field(
        100,
        ge=1,
        le=1000,
        description="OURS (measured, with substeps): MuJoCo solver iterations "
                    "(pybullet: numSolverIterations)",
    )
    target_radius: float = Field(
        0.1, gt=0, le=1, description="OURS: 'target reached' distance, stops early [m]"
    )
    ground_friction: float = Field(
        1.0, ge=0, le=10, description="OURS: lateral friction of floor, walls and steps"
    )
    wheel_friction: float = Field(
        1.0, ge=0, le=10, description="OURS: lateral friction of wheels and skeleton"
    )
    caster_friction: float = Field(0.02, ge=0, le=10, description="OURS: low-friction caster ball")
    backend: Literal["pybullet", "mujoco"] = Field(
        "mujoco",
        description="OURS (measured): physics engine, MuJoCo (world/modular/mujoco_sim.py) or "
                    "pybullet (sim.py, the one with a GUI); pybullet at 12 x 50 stays unconverged "
                    "for its own bests at 1.8 x the cost of MuJoCo 24 x 100",
    )


class DlesArenaGeometry(Section):
    """
    The three arenas (P Sec. IV-B1, Fig. 6: 2 m x 2 m, start (0, 0), target/beacon (0.75, 0.75)).

    Walls from AREF simulation/models/scenes/escape_room.ttt (a binary CoppeliaSim scene, decoded:
    New_wall_31..40 and Outer_walls). AREF has no amphitheatre scene: steps are OURS (measured).
    """

    size: float = Field(2.0, gt=0.5, le=20, description="P: arena side [m]")
    target_x: float = Field(0.75, ge=-10, le=10, description="P: target / beacon x [m]")
    target_y: float = Field(0.75, ge=-10, le=10, description="P: target / beacon y [m]")
    wall_height: float = Field(
        0.15, gt=0, le=2, description="AREF escape_room.ttt: walls 0.15 m high [m]"
    )
    wall_thickness: float = Field(
        0.01,
        gt=0,
        le=0.5,
        description="OURS: AREF's plates are 3 mm (escape_room.ttt); 1 cm so a link moving at "
        "servo speed cannot pass through within one 12.5 ms step [m]",
    )
    room_half_size: float = Field(
        0.475,
        gt=0.1,
        le=5,
        description="AREF escape_room.ttt: room walls centred on x, y = +-0.475 [m]",
    )
    room_wall_shift: float = Field(
        0.025,
        ge=0,
        le=1,
        description="AREF escape_room.ttt: each 0.5 m side wall is shifted 0.025 m along its "
        "side (pinwheel): a corner opens by gap on one side, gap + 2 x shift on the other [m]",
    )
    escape_room_gap: float = Field(
        0.20,
        gt=0,
        le=2,
        description="AREF escape_room.ttt: a side wall ends 0.20 m (other side 0.25 m) before "
        "each corner [m]",
    )
    escape_amphitheatre_gap: float = Field(
        0.15,
        gt=0,
        le=2,
        description="P: narrower than the escape room's; OURS: 5 cm less on each side [m]",
    )
    step_height: float = Field(
        0.03,
        gt=0,
        le=0.5,
        description="OURS (measured, test/world/modular/test_dles_arenas.py): a 2-wheel, "
        "2-caster robot driving straight climbs 0.02 m, not 0.025 m; 0.03 m for margin; "
        "P Fig. 6: no scale [m]",
    )
    step_edges: tuple[float, ...] = Field(
        (0.5, 0.6, 0.7),
        min_length=1,
        max_length=20,
        description="OURS: half sides of the square step edges [m]; the target stands on the top",
    )

    @model_validator(mode="after")
    def _check(self):
        edges = list(self.step_edges)
        if edges != sorted(edges) or len(set(edges)) != len(edges):
            raise ValueError(f"step_edges must increase strictly, got {edges}")
        if edges[-1] >= self.size / 2:
            raise ValueError(
                f"step_edges must stay inside the arena (< {self.size / 2}), got {edges[-1]}"
            )
        if self.room_half_size + self.wall_thickness / 2 >= edges[0]:
            raise ValueError(
                f"room_half_size {self.room_half_size} (+ half a wall) must be smaller than the "
                f"first step edge {edges[0]}"
            )
        for gap in (self.escape_room_gap, self.escape_amphitheatre_gap):
            if gap + self.room_wall_shift >= self.room_half_size:
                raise ValueError(
                    f"gap {gap} + room_wall_shift {self.room_wall_shift} must be smaller than "
                    f"room_half_size {self.room_half_size}"
                )
        return self


class DlesControllerConfig(Section):
    """HyperNEAT controller (P Sec. III-B: two hidden layers of 10 signed-sigmoid nodes)."""

    hidden_layers: tuple[int, ...] = Field(
        (10, 10), min_length=1, max_length=5, description="P: 2 x 10"
    )
    network: Literal["multineat", "recurrent", "layered"] = Field(
        "multineat",
        description=(
            "AREF morphneuro (isRNN substrate, NNControl: flush + 2 passes per step, memoryless) "
            "= multineat; recurrent = OURS, same links with node state kept between steps and "
            "reset per evaluation; layered = consecutive layers only (controllers/hyperneat.py)"
        ),
    )
    link_threshold: float = Field(
        0.0,
        ge=0,
        lt=1,
        description=(
            "MNEAT (ci-group a727ce8 Genome.cpp:1196-1209): with m_query_weights_only every "
            "queried link is kept, no threshold"
        ),
    )
    max_weight: float = Field(
        5.0, gt=0, le=100, description="MNEAT Substrate m_max_weight_and_bias default"
    )


class DlesNeatConfig(Section):
    """
    NEAT settings for both CPPNs (the paper gives none).

    NN2 rates where they map, else neat-python's.
    """

    weight_range: float = Field(
        5.0, gt=0, le=100, description="OURS: CPPN weights and biases in [-r, r]"
    )
    weight_mutate_rate: float = Field(
        0.1, ge=0, le=1, description="NN2 evo_float mutation_rate 0.1"
    )
    weight_mutate_power: float = Field(0.5, ge=0, le=10, description="NN2 evo_float sigma 0.5")
    conn_add_prob: float = Field(0.1, ge=0, le=1, description="NN2 _rate_add_conn 0.1")
    conn_delete_prob: float = Field(
        0.1, ge=0, le=1, description="NN2 _rate_del_conn 0.1 (AREF dual_cppn params)"
    )
    node_add_prob: float = Field(0.1, ge=0, le=1, description="NN2 _rate_add_neuron 0.1")
    node_delete_prob: float = Field(
        0.1, ge=0, le=1, description="NN2 _rate_del_neuron 0.1 (AREF dual_cppn params)"
    )
    activation_mutate_rate: float = Field(0.1, ge=0, le=1, description="NN2 _rate_mutate_neur 0.1")
    compatibility_threshold: float = Field(
        3.0, gt=0, le=100, description="neat-python example default"
    )
    elitism: int = Field(1, ge=0, le=100, description="OURS: best genome of each species kept")
    survival_threshold: float = Field(0.2, gt=0, le=1, description="neat-python default")
    max_stagnation: int = Field(15, ge=1, le=1000, description="neat-python default")


class DlesConfig(Section):
    """Everything a DLES run needs besides the experiment seed."""

    variant: Variant = Field(
        "lamarckian",
        description="P: evolution only / learning, controller not "
        "inherited (Baldwinian) / learning, controller inherited (Lamarckian)",
    )
    arena: ArenaName = Field("escape_amphitheatre", description="P Sec. IV-B1")
    budget: DlesBudget = DlesBudget()
    body: DlesBodyConfig = DlesBodyConfig()
    motors: DlesMotorConfig = DlesMotorConfig()
    sensors: DlesSensorConfig = DlesSensorConfig()
    physics: DlesPhysicsConfig = DlesPhysicsConfig()
    arenas: DlesArenaGeometry = DlesArenaGeometry()
    controller: DlesControllerConfig = DlesControllerConfig()
    neat: DlesNeatConfig = DlesNeatConfig()
    d_max: float = Field(1.06, gt=0, le=100, description="P eq. (1): start-target distance 1.06 m")

    @model_validator(mode="before")
    @classmethod
    def _budget_preset(cls, data: Any):
        if isinstance(data, dict) and isinstance(data.get("budget"), str):
            name = data["budget"]
            if name not in BUDGET_PRESETS:
                raise ValueError(
                    f"budget: unknown preset {name!r}; allowed: {', '.join(BUDGET_PRESETS)} "
                    "or a mapping of "
                    "outer_population/outer_generations/inner_population/inner_generations"
                )
            data = dict(data, budget=BUDGET_PRESETS[name])
        return data

    @property
    def learning(self) -> bool:
        return self.variant != "evolution_only"


def dles_config(data: dict | None = None, **overrides) -> DlesConfig:
    """
    Validate a mapping into a :class:`DlesConfig`.

    Errors name the dotted field (ConfigError).
    """
    from pydantic import ValidationError

    from thymio_adapt.config import format_validation_error

    payload = dict(data or {}, **overrides)
    try:
        return DlesConfig.model_validate(payload)
    except ValidationError as err:
        raise ConfigError(
            format_validation_error(err, "dles", root=DlesConfig, prefix="dles.")
        ) from None
