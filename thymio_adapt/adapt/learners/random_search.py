"""
A baseline learner: every challenger is a fresh uniform draw of the used weights.

``learning: {type: random_search}``. No step size (σ is reported as 0). It shows that a learner
is one module and one config choice, and is the learner of the plug-in test.
May import numpy, :mod:`thymio_adapt.config` and :mod:`..memome`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from thymio_adapt.config.base import Section
from thymio_adapt.config.registry import register


class RandomSearchConfig(Section):
    """Random search with the seed's re-evaluation."""

    reevaluation_rate: float = Field(
        0.2, ge=0.0, le=1.0, description="chance the current memome is re-evaluated"
    )
    reevaluation_weight: float = Field(
        0.8, ge=0.0, le=1.0, description="weight of the old fitness"
    )
    type: Literal["random_search"] = Field(  # noqa: A003
        "random_search", description="learner plug-in"
    )


class RandomSearch:
    sigma = 0.0

    def __init__(self, cfg: RandomSearchConfig, space):
        self.cfg = cfg
        self.space = space

    def reset(self) -> None:
        pass

    def mutate(
        self, weights: np.ndarray, genome: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        fresh = self.space.random(rng)
        return np.where(self.space.used(genome), fresh, weights)

    def tell(self, success: bool) -> None:
        pass


register("learner", RandomSearchConfig, RandomSearch)
