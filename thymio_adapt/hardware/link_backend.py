"""
The interface every link backend implements, and the Thymio II variables they use.

:class:`~thymio_adapt.hardware.thymio_link.ThymioLink` holds one :class:`Backend`
(:mod:`.link_aseba` for thymiodirect, :mod:`.link_tdm` for the Thymio Device Manager) and
calls it under its lock.
"""

from __future__ import annotations

from thymio_adapt.robots.thymio import SENSOR_NAMES

PROX_VAR = "prox.horizontal"
LEFT_VAR = "motor.left.target"
RIGHT_VAR = "motor.right.target"
N_PROX = len(SENSOR_NAMES)


class Backend:
    """One connected robot, as :class:`~thymio_adapt.hardware.thymio_link.ThymioLink` uses it."""

    kind: str
    description: str

    def read_proximity(self) -> list[float]:
        raise NotImplementedError

    def write_targets(self, left: int, right: int) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError
