"""
Individual learning: the (1+1) evolution strategy on the used weights (seed 000).

Registered as ``learning: {type: es}`` (the default). Numbers from the seed's parameter table.
May import numpy, :mod:`thymio_adapt.config` and :mod:`..memome`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from thymio_adapt.config.base import Section
from thymio_adapt.config.registry import register


class ESLearnerConfig(Section):
    """(1+1)-ES individual learning and re-evaluation."""

    sigma_initial: float = Field(
        1.0,
        gt=0.0,
        le=100.0,
        description="initial mutation step σ, also for every new "
        "individual (seed table: 1; ASSUMPTION from the original code: reset to it for a "
        "new individual, original_code_ICES.py:597)",
    )
    sigma_min: float = Field(
        0.01,
        gt=0.0,
        le=100.0,
        description="σ after a success (seed table: 0.01; ASSUMPTION "
        "from the original code: σ is reset to its minimum on success, "
        "original_code_ICES.py:639, 661 -- the paper only says doubled on failure)",
    )
    sigma_max: float = Field(
        4.0, gt=0.0, le=100.0, description="cap of σ, doubled on each failure (seed: 4)"
    )
    reevaluation_rate: float = Field(
        0.2, ge=0.0, le=1.0, description="chance the current memome is re-evaluated " "(seed: 0.2)"
    )
    reevaluation_weight: float = Field(
        0.8, ge=0.0, le=1.0, description="weight of the old fitness (seed: 0.8)"
    )
    sigma_after_social: bool = Field(
        True,
        description="a social step updates σ like an individual one: minimum on success, doubled "
                    "on failure (original code: original_code_ICES.py:636-645); false = only "
                    "individual steps (an alternative kept for comparison)",
    )
    type: Literal["es"] = Field("es", description="learner plug-in")  # noqa: A003

    @model_validator(mode="after")
    def _sigma_order(self):
        if not self.sigma_min <= self.sigma_initial <= self.sigma_max:
            raise ValueError(
                f"need sigma_min <= sigma_initial <= sigma_max, got {self.sigma_min}, "
                f"{self.sigma_initial}, {self.sigma_max}"
            )
        return self


class OnePlusOneES:
    """
    Gaussian mutation N(0, σ); σ resets to its minimum on success and doubles (capped) on failure.

    ``space`` is the memome space (weight range and which weights a genome uses).
    """

    def __init__(self, cfg: ESLearnerConfig, space):
        self.cfg = cfg
        self.space = space
        self.weight_range = space.weight_range
        self.sigma = cfg.sigma_initial

    def reset(self) -> None:
        self.sigma = self.cfg.sigma_initial

    def mutate(
        self, weights: np.ndarray, genome: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """
        Return a challenger: used weights perturbed and clipped to the weight range.

        Others untouched.
        """
        noise = rng.normal(0.0, self.sigma, weights.shape)
        child = np.clip(weights + noise, -self.weight_range, self.weight_range)
        return np.where(self.space.used(genome), child, weights)

    def tell(self, success: bool) -> None:
        if success:
            self.sigma = self.cfg.sigma_min
        else:
            self.sigma = min(2.0 * self.sigma, self.cfg.sigma_max)


register("learner", ESLearnerConfig, OnePlusOneES)
