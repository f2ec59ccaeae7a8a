"""
Modular (ARE) robot bodies of seed 002.

CPPN decoding into a voxel skeleton with organs, the morphological descriptor and diversity, URDF
export.

ROS-free and physics-free: may import numpy only.
"""

from .body import N_BODY_PLANS, Body, Organ, descriptor_code, descriptor_index, diversity
from .constants import CASTER, JOINT, ORGAN_TYPES, SENSOR, WHEEL, MorphologyParams
from .cppn import CPPN_ACTIVATIONS, CompiledCppn
from .decode import decode_body
from .urdf import body_to_urdf, expected_inertials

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
