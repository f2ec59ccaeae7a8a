"""The world backend interface: what the runner and the HAL node need from a (simulated) arena.

A backend holds ``n_robots`` Thymios. All arrays are indexed by robot. Wheel speeds are in
Thymio speed units (±500 max; 1 mm/s ≈ 2.93 units), proximity readings are raw Thymio
``prox.horizontal`` values (0 … ~4500, higher = nearer) in ``records.SENSOR_NAMES`` order.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class WorldBackend(Protocol):
    n_robots: int
    control_period: float  # seconds advanced by one step()

    @property
    def time(self) -> float:
        """Simulated seconds since reset."""

    def set_wheel_speeds(self, speeds: np.ndarray) -> None:
        """Set (n_robots, 2) left/right targets in Thymio units, held until the next call."""

    def step(self) -> None:
        """Advance the world by one control period."""

    def read_proximity(self) -> np.ndarray:
        """(n_robots, 7) raw proximity values as the robots' sensors last refreshed them."""

    def poses(self) -> np.ndarray:
        """(n_robots, 3) x [m], y [m], heading [rad] in the arena frame."""

    def close(self) -> None:
        """Release the physics client."""
