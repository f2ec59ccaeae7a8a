"""
A decoded modular body as plain data: skeleton voxels, organs, repair counts.

Descriptor and diversity.

Body frame: x, y horizontal with the head's column at the origin, z up with the skeleton's bottom
face at z = 0. Voxel index (i, j, k), each in -h..h, has its centre at (i·s, j·s, (k + h + 0.5)·s).
May import numpy and this package only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from thymio_adapt.robots.modular.constants import (
    CASTER,
    JOINT,
    ORGAN_TYPES,
    SENSOR,
    WHEEL,
    MorphologyParams,
)

DIGITS = "0123456789ABCDEFG"
N_BODY_PLANS = 17**4  # seed eq. (2): P = 17^4 = 83521


@dataclass(frozen=True)
class Organ:
    """
    One organ at rest pose.

    ``parent`` is -1 for the head's skeleton, else the index (in ``Body.organs``) of the joint
    whose end cuboid carries it.
    """

    kind: int
    mount: tuple[float, float, float]  # centre of the surface face it sits on [m, body frame]
    normal: tuple[float, float, float]  # outward unit normal (axis-aligned at rest)
    roll: float  # rotation about the normal [rad] (orientation output)
    parent: int = -1
    depth: int = 0  # number of joints between it and the head

    @property
    def name(self) -> str:
        return ORGAN_TYPES[self.kind]

    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, t, up): outward normal, horizontal tangent, vertical."""
        n = np.asarray(self.normal, dtype=float)
        up = np.array([0.0, 0.0, 1.0])
        return n, np.cross(up, n), up

    def hinge_axis(self) -> np.ndarray:
        """Joint axis: the horizontal tangent rolled about the normal by ``roll``."""
        _, t, up = self.frame()
        return np.cos(self.roll) * t + np.sin(self.roll) * up


@dataclass(frozen=True)
class Body:
    voxels: np.ndarray  # bool (n, n, n), index [i + h, j + h, k + h]
    organs: tuple[Organ, ...]
    params: MorphologyParams = field(default_factory=MorphologyParams)
    repairs: dict[str, int] = field(default_factory=dict)

    # --- counts ---------------------------------------------------------------------------------
    @property
    def n_voxels(self) -> int:
        return int(self.voxels.sum())

    def count(self, kind: int) -> int:
        return sum(1 for o in self.organs if o.kind == kind)

    @property
    def wheels(self) -> list[int]:
        return [i for i, o in enumerate(self.organs) if o.kind == WHEEL]

    @property
    def sensors(self) -> list[int]:
        return [i for i, o in enumerate(self.organs) if o.kind == SENSOR]

    @property
    def joints(self) -> list[int]:
        return [i for i, o in enumerate(self.organs) if o.kind == JOINT]

    @property
    def casters(self) -> list[int]:
        return [i for i, o in enumerate(self.organs) if o.kind == CASTER]

    @property
    def actuators(self) -> list[int]:
        """Organs driven by the controller, in output order: wheels then joints."""
        return self.wheels + self.joints

    def descriptor(self) -> tuple[int, int, int, int]:
        """Seed's morphological descriptor [wheels, sensors, joints, casters]."""
        return (self.count(WHEEL), self.count(SENSOR), self.count(JOINT), self.count(CASTER))

    def voxel_centres(self) -> np.ndarray:
        """(n_voxels, 3) centres of filled voxels in the body frame."""
        h, s = self.params.half_extent, self.params.voxel_size
        idx = np.argwhere(self.voxels)
        return np.column_stack([(idx[:, 0] - h) * s, (idx[:, 1] - h) * s, (idx[:, 2] + 0.5) * s])

    def summary(self) -> str:
        return (
            f"{self.n_voxels} voxels, organs {dict(zip(ORGAN_TYPES, self.descriptor()))}, "
            f"code {descriptor_code(self.descriptor())}"
        )


def descriptor_code(desc: Sequence[int]) -> str:
    """Four base-17 digits, e.g. (1, 2, 5, 10) -> '014A' (seed Sec. IV-B2)."""
    if len(desc) != 4 or any(not 0 <= int(c) <= 16 for c in desc):
        raise ValueError(f"descriptor must be 4 counts in 0..16, got {tuple(desc)}")
    return "".join(DIGITS[int(c)] for c in desc)


def descriptor_index(desc: Sequence[int]) -> int:
    """Return the descriptor as one integer in 0..17^4-1."""
    return int(descriptor_code(desc), 17)


def diversity(descriptors: Iterable[Sequence[int]]) -> float:
    """Seed eq. (2): D = N_d / 17^4, N_d = number of distinct descriptors in the population."""
    return len({descriptor_index(d) for d in descriptors}) / N_BODY_PLANS
