"""
Numbers of the modular (ARE) body: voxel matrix, head slot, organ sizes and masses, limits.

Sources (AREFramework = the seed's original code, AutonomousRoboticEvolution/AREFramework):
- MC  = simulation/include/simulatedER/morphology_constants.hpp
- GD  = simulation/src/GenomeDecoder.cpp (skeleton decoding and repair)
- MCM = simulation/src/Morphology_CPPNMatrix.cpp (organ placement, masses of head and skeleton)
- MCS = MCM on the branches with multi-segmented legs, the paper's decoding (``learning_algos``
  007aa867, ``icra_2025`` e91d9223; line numbers of ``learning_algos``)
- ORG = simulation/src/Organ.cpp (organ offsets relative to the skeleton surface, gripper test)
Paths and lines are of AREFramework main 54e34d7c unless marked MCS.
- TQ  = simulation/models/organs/README.md (torques of the organ motors)
- P   = the seed paper; OURS = our choice where neither says (organ CAD models are binary .ttm
  files).
May import nothing but the standard library.
"""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass(frozen=True)
class MorphologyParams:
    # --- voxel matrix ---------------------------------------------------------------------------
    voxel_size: float = 0.0198  # MC voxel_real_size [m]
    half_extent: int = 5  # MC real_matrix_size 11 -> indices -5..5 (11^3 = 1331 voxels)
    skeleton_threshold: float = 1e-5  # GD decodeGenome: filled if output > 0.00001
    # CPPN inputs are voxel indices divided by these (1 = the raw integers -5..5). GD:153-156 and
    # MCS:537-540 feed raw integers to the skeleton and organ queries; main MCM:437-443 divides
    # the organ query by 5. The orientation query is always raw (MCM:407-411, rounded indices).
    skeleton_input_divisor: float = 1.0
    organ_input_divisor: float = 1.0
    # head slot (voxel indices, inclusive) and the skeleton base ring around it
    head_limit: int = 2  # MC x/yHeadUpper/LowerLimit = +-2
    base_thickness: int = 1  # MC skeletonBaseThickness
    base_height: int = 1  # MC skeletonBaseHeight = 2 -> one layer (z = -5) in GD loops
    # --- organ limits ---------------------------------------------------------------------------
    head_slots: int = 8  # P + MCM check_repress_organs: at most 8 organs on the head
    organs_per_joint: int = 1  # P: a joint daisy-chains one more component
    max_organs: int = 16  # P / MC organ_trait_limit
    max_head_joints: int = 4  # MCM check_repress_organs: "Limit number of legs to 4"
    max_chain_depth: int = 4  # MC dimension_limit 0.55 m = skeleton 0.23 + 4 joints x 0.08
    organ_threshold: float = 0.0  # OURS: an organ needs its highest output > this (MCM places one
    #   at every surface site; None-equivalent = -inf)
    orientation_range: float = 0.523599  # MCM setOrganOrientation: output * 30 deg
    # --- manufacturability (P Sec. III-A: a component failing a test is removed) -------------
    # Gripper access, ORG isGripperCollision:348-419 / repressOrgan:288-299: the RoboFab gripper,
    # placed on the organ's connector and moved 0.17-0.24 m back along the approach (ORG:379-390),
    # must not touch the skeleton, the head or an organ already placed. Its CAD models
    # (models/utils/gripper_*.ttm) are compressed binaries, so the shape is a proxy (OURS): a box
    # from the mount face out to ``gripper_reach`` along the outward normal, as wide and tall as
    # the organ plus ``gripper_clearance`` on each side (the fingers). Clearance 0 (the organ's
    # own insertion path must be free) assumes nothing about the fingers and so removes fewest:
    # on 200 random genomes 5 mm raised gripper removals from 1.7 to 4.2 organs per body.
    gripper_access: bool = True
    gripper_reach: float = 0.20  # [m] from the mount face, OURS within ORG:379-390's 0.17-0.24
    gripper_clearance: float = 0.0  # [m] finger margin around the organ (OURS)
    # Overall size, MC dimension_limit 0.55 m ("skeleton 0.23 + 4 joints x 0.08"). Defined but
    # never applied in any AREFramework branch; applied here (OURS) as P Sec. III-A's rule: an
    # organ is removed when the rest-pose bounding box of the body (skeleton, head, organs) would
    # exceed this along x, y or z.
    size_limit: float = 0.55
    # --- head and skeleton masses ---------------------------------------------------------------
    head_size: tuple[float, float, float] = (0.084, 0.084, 0.11)  # MCM brainSize [m]
    head_mass: float = 0.503  # MCM "Head organ weighs 503g" [kg]
    voxel_mass: float = 0.00116  # MCM skeletonMass = n_voxels * 0.00116 + 0.114 [kg]
    skeleton_base_mass: float = 0.114  # MCM (same formula)
    # --- organs (OURS unless noted; sizes of the printed organs, offsets from ORG) -------------
    wheel_radius: float = 0.035
    wheel_width: float = 0.015
    wheel_offset: float = 0.025  # wheel disc centre plane beyond the surface [m]
    wheel_drop: float = 0.013  # ORG wheel: -0.013 "relative to the floor" [m]
    wheel_mass: float = 0.10
    sensor_size: float = 0.03  # square face of the ToF + beacon sensor organ [m]
    sensor_depth: float = 0.02
    sensor_mass: float = 0.03
    caster_radius: float = 0.02  # ball radius; ball bottom level with the wheel bottom
    caster_offset: float = 0.025
    caster_mass: float = 0.05
    joint_size: float = 0.05  # MC organ_voxel_size 0.05 m: the servo housing cube
    joint_mass: float = 0.10
    cuboid_size: float = 0.04  # P Fig. 3: "a cuboid skeleton with 4 cm side"
    cuboid_mass: float = 0.02
    joint_range: float = 1.5708  # +-90 deg servo travel

    @property
    def n(self) -> int:
        return 2 * self.half_extent + 1

    def skeleton_mass(self, n_voxels: int) -> float:
        return n_voxels * self.voxel_mass + self.skeleton_base_mass

    @classmethod
    def from_config(cls, section) -> "MorphologyParams":
        """Build from any object with some of these fields as attributes (``DlesBodyConfig``)."""
        names = [f.name for f in fields(cls)]
        return cls(**{k: getattr(section, k) for k in names if hasattr(section, k)})


ORGAN_TYPES = ("wheel", "sensor", "joint", "caster")
WHEEL, SENSOR, JOINT, CASTER = range(4)
