"""
Modular (ARE) robot bodies of seed 002.

CPPN decoding into a voxel skeleton with organs, the morphological descriptor and diversity, URDF
export.

ROS-free and physics-free: may import numpy only.
"""

from thymio_adapt.robots.modular.body import (
    N_BODY_PLANS,
    Body,
    Organ,
    descriptor_code,
    descriptor_index,
    diversity,
)
from thymio_adapt.robots.modular.constants import (
    CASTER,
    JOINT,
    ORGAN_TYPES,
    SENSOR,
    WHEEL,
    MorphologyParams,
)
from thymio_adapt.robots.modular.cppn import CPPN_ACTIVATIONS, CompiledCppn
from thymio_adapt.robots.modular.decode import decode_body
from thymio_adapt.robots.modular.urdf import body_to_urdf, expected_inertials

__all__ = [
    "Body",
    "CASTER",
    "CPPN_ACTIVATIONS",
    "CompiledCppn",
    "JOINT",
    "MorphologyParams",
    "N_BODY_PLANS",
    "ORGAN_TYPES",
    "Organ",
    "SENSOR",
    "WHEEL",
    "body_to_urdf",
    "decode_body",
    "descriptor_code",
    "descriptor_index",
    "diversity",
    "expected_inertials",
]
