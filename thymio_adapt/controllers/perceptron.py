"""The seed-000 perceptron controller, vectorised over robots: m = m_max·tanh(Σ w·s).

``controller: {type: perceptron}`` (the default); its memome space is
:class:`~thymio_adapt.adapt.memome.PerceptronMemomeSpace`. May import numpy and the config.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..config.base import Section
from ..config.registry import register


class PerceptronConfig(Section):
    """Perceptron controller m = m_max·tanh(Σ w·s), s = (v − offset)/scale clipped to [-1, 1]."""

    max_speed: float = Field(300.0, gt=0.0, le=500.0, description="m_max in Thymio units (ASSUMPTION 300: the original code uses 0.6 x 500, example_parameters_original_code_ICES.py:17, 40; the paper implies it through max fitness 105000 = 2 x 300 x 175; hardware max 500)")
    weight_range: float = Field(4.0, gt=0.0, le=100.0, description="weights lie in [-r, r] (seed: 4)")
    sensor_offset: float = Field(2250.0, ge=0.0, le=5000.0, description="input offset: s = (v - offset)/scale "
                                 "(seed: 2250, half the sensor range)")
    sensor_scale: float = Field(2250.0, gt=0.0, le=5000.0, description="input scale (seed: 2250)")
    type: Literal["perceptron"] = Field("perceptron", description="controller plug-in")


class Controllers:
    """Motor commands for ``n`` robots with ``n_sensors`` inputs, each with its own weights and genome."""

    def __init__(self, cfg: PerceptronConfig, n: int, n_sensors: int = 7):
        self.cfg = cfg
        self.n_sensors = n_sensors
        self._w = np.zeros((n, n_sensors + 1, 2))   # inputs (sensors + bias) × motors
        self._inputs = np.ones((n, n_sensors + 1))

    def load(self, index: int, weights: np.ndarray, genome: np.ndarray) -> None:
        """Install a memome for robot ``index``; weights of inactive sensors are zeroed."""
        k = self.n_sensors
        w = np.asarray(weights, dtype=float).reshape(2, k + 1).T.copy()
        w[:k][~np.asarray(genome, dtype=bool)] = 0.0
        self._w[index] = w

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        """(n, n_sensors) raw proximity → (n, 2) left/right targets in Thymio units."""
        k = self.n_sensors
        s = self._inputs
        np.subtract(raw, self.cfg.sensor_offset, out=s[:, :k])
        s[:, :k] /= self.cfg.sensor_scale
        np.clip(s[:, :k], -1.0, 1.0, out=s[:, :k])
        return self.cfg.max_speed * np.tanh(np.einsum("ni,nim->nm", s, self._w))


def _make(cfg, n: int, robot) -> Controllers:
    return Controllers(cfg.controller, n, robot.n_sensors)


def _memome_space(cfg, robot):
    from ..adapt.memome import PerceptronMemomeSpace

    return PerceptronMemomeSpace(robot.n_sensors, cfg.controller.weight_range)


register("controller", PerceptronConfig, _make, memome_space=_memome_space)
