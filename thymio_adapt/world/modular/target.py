"""
The modular arena's target: reach it; fitness = 1 - d / d_max, 0 when d >= d_max (paper eq. 1).

d is the horizontal distance of the robot's final position to the target, d_max = 1.06 m the
start-target distance sqrt(0.75^2 + 0.75^2) (seed 002). Plain numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

D_MAX = 1.06  # P eq. (1)


def target_fitness(final_xy, target_xy=(0.75, 0.75), d_max: float = D_MAX) -> float:
    """Equation 1 of the seed paper."""
    if d_max <= 0:
        raise ValueError(f"d_max must be > 0, got {d_max}")
    d = float(np.hypot(*(np.asarray(final_xy, float)[:2] - np.asarray(target_xy, float)[:2])))
    ratio = d / d_max
    return 0.0 if ratio >= 1.0 else 1.0 - ratio


@dataclass(frozen=True)
class TargetReaching:
    target: tuple[float, float] = (0.75, 0.75)
    d_max: float = D_MAX
    target_radius: float = 0.1

    def fitness(self, final_xy) -> float:
        return target_fitness(final_xy, self.target, self.d_max)

    def reached(self, xy) -> bool:
        return (
            float(np.hypot(xy[0] - self.target[0], xy[1] - self.target[1])) <= self.target_radius
        )
