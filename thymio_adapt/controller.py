"""The perceptron controller, vectorised over robots: m = m_max·tanh(Σ w·s)."""

from __future__ import annotations

import numpy as np

from .config import ControllerConfig
from .records import N_SENSORS


class Controllers:
    """Motor commands for ``n`` robots, each with its own weights and genome."""

    def __init__(self, cfg: ControllerConfig, n: int):
        self.cfg = cfg
        self._w = np.zeros((n, N_SENSORS + 1, 2))   # inputs (7 sensors + bias) × motors
        self._inputs = np.ones((n, N_SENSORS + 1))

    def load(self, index: int, weights: np.ndarray, genome: np.ndarray) -> None:
        """Install a memome for robot ``index``; weights of inactive sensors are zeroed."""
        w = np.asarray(weights, dtype=float).reshape(2, N_SENSORS + 1).T.copy()
        w[:N_SENSORS][~np.asarray(genome, dtype=bool)] = 0.0
        self._w[index] = w

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        """(n, 7) raw proximity → (n, 2) left/right targets in Thymio units."""
        s = self._inputs
        np.subtract(raw, self.cfg.sensor_offset, out=s[:, :N_SENSORS])
        s[:, :N_SENSORS] /= self.cfg.sensor_scale
        np.clip(s[:, :N_SENSORS], -1.0, 1.0, out=s[:, :N_SENSORS])
        return self.cfg.max_speed * np.tanh(np.einsum("ni,nim->nm", s, self._w))
