"""
Seed 001's foraging mechanics as the planar kernel runs them: :class:`ForagingSetup`.

Plain data (lengths in metres) and its packing into the kernel's foraging vector ``fp``.

May import numpy and :mod:`.kernel_layout`.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from thymio_adapt.world.planar import kernel_layout as KL


@dataclass(frozen=True)
class ForagingSetup:
    """
    Foraging mechanics the kernel runs.

    Lengths in metres; defaults are seed 001's, sources in
    :class:`thymio_adapt.tasks.foraging.ForagingTaskConfig`.
    """

    n_pucks: int = 5
    nest_x: float = 0.0
    nest_y: float = 0.0
    nest_radius: float = 0.5
    pick_distance: float = 0.05
    cone: float = math.radians(45.0)
    puck_range: float = 2.5
    nest_range: float = 2.5
    respawn_min: float = 0.55
    respawn_max: float = 1.95
    puck_radius: float = 0.025
    push_pucks: bool = True

    def __post_init__(self):
        if self.n_pucks < 0:
            raise ValueError(f"n_pucks must be >= 0, got {self.n_pucks}")
        if not 0 <= self.respawn_min <= self.respawn_max:
            raise ValueError(
                f"need 0 <= respawn_min <= respawn_max, got {self.respawn_min}, {self.respawn_max}"
            )
        if not 0 < self.cone < 2 * math.pi:
            raise ValueError(f"cone must be in (0, 2 pi), got {self.cone}")

    def vector(self) -> np.ndarray:
        """Return the kernel's foraging vector ``fp`` (``FP_*`` indices)."""
        fp = np.zeros(KL.N_FP)
        fp[KL.FP_NEST_X] = self.nest_x
        fp[KL.FP_NEST_Y] = self.nest_y
        fp[KL.FP_NEST_R] = self.nest_radius
        fp[KL.FP_PICK] = self.pick_distance
        fp[KL.FP_CONE_COS] = math.cos(0.5 * self.cone)
        fp[KL.FP_PUCK_RANGE] = self.puck_range
        fp[KL.FP_NEST_RANGE] = self.nest_range
        fp[KL.FP_RMIN] = self.respawn_min
        fp[KL.FP_RMAX] = self.respawn_max
        fp[KL.FP_PUCK_R] = self.puck_radius
        fp[KL.FP_PUSH] = 1.0 if self.push_pucks else 0.0
        return fp
