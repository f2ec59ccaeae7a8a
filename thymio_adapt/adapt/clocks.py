"""
Robot clocks that are not in lock-step (``timing.clocks: phase_offsets``).

On the real robots every Thymio ran its own loop: evaluation boundaries were not shared
instants, and a broadcast reached another robot's inbox before or after that robot's read
depending on their clocks. :class:`RobotClocks` models this on top of a world that steps all
robots together: robot i's boundary k happens at the shared instant plus its own offset, a phase
drawn once (uniform over an evaluation period) plus a jitter drawn per boundary (normal, sd
``timing.clock_jitter`` periods), clipped to the period. The batch runner takes the robots of one
instant in the order of their offsets and hands each robot's broadcasts to the others at once,
stamped with the sender's offset time: a broadcast is then due at the first boundary after it was
sent (:class:`~.agent.RobotAgent`'s rule, unchanged). Every draw comes from the robot's own keyed
stream (:func:`thymio_adapt.running.seeding.clock_rng`).

May import numpy and :mod:`thymio_adapt.config`.
"""

from __future__ import annotations

import numpy as np

from thymio_adapt.config.base import ConfigError

#: an offset stays this far below a whole period, so a boundary never reaches the next instant
_BELOW_PERIOD = 1e-6


class RobotClocks:
    """Per-robot phases and per-boundary jitter, as offsets in seconds from the shared instant."""

    def __init__(self, rngs: list[np.random.Generator], period: float, jitter: float):
        if period <= 0:
            raise ValueError(f"the evaluation period must be positive, got {period}")
        self.rngs = rngs
        self.period = period
        self.jitter = jitter
        #: each robot's phase, a fraction of the period
        self.phases = np.array([rng.random() for rng in rngs])

    def offsets(self) -> np.ndarray:
        """Draw this boundary's offset of every robot [s], in [0, period)."""
        noise = np.array([rng.normal(0.0, self.jitter) for rng in self.rngs])
        return np.clip(self.phases + noise, 0.0, 1.0 - _BELOW_PERIOD) * self.period


def require_lockstep(cfg) -> None:
    """Refuse robot clocks the ROS graph cannot run (``timing.clocks`` other than lockstep)."""
    if cfg.timing.clocks != "lockstep":
        raise ConfigError(
            f"timing.clocks: {cfg.timing.clocks!r} runs in the batch runner only "
            "(thymio-adapt run); the ROS graph's boundary is the arena's lock-step tick "
            "('lockstep')"
        )


__all__ = ["RobotClocks", "require_lockstep"]
