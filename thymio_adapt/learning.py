"""Individual learning: the (1+1) evolution strategy on the used weights (seed 000)."""

from __future__ import annotations

import numpy as np

from .config import LearningConfig
from .memome import used_weights


class OnePlusOneES:
    """Gaussian mutation N(0, σ); σ resets to its minimum on success and doubles (capped) on failure."""

    def __init__(self, cfg: LearningConfig, weight_range: float):
        self.cfg = cfg
        self.weight_range = weight_range
        self.sigma = cfg.sigma_initial

    def reset(self) -> None:
        self.sigma = self.cfg.sigma_initial

    def mutate(self, weights: np.ndarray, genome: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A challenger: used weights perturbed and clipped to the weight range, others untouched."""
        noise = rng.normal(0.0, self.sigma, weights.shape)
        child = np.clip(weights + noise, -self.weight_range, self.weight_range)
        return np.where(used_weights(genome), child, weights)

    def tell(self, success: bool) -> None:
        if success:
            self.sigma = self.cfg.sigma_min
        else:
            self.sigma = min(2.0 * self.sigma, self.cfg.sigma_max)
