"""
Obstacle-avoidance fitness of seed 000: f = Σ_t s_trans·(1 − s_rot)·(1 − v_sens).

``task: {name: obstacle_avoidance}`` (the default). Its compiled equivalent
(:meth:`ObstacleAvoidance.compiled`, a numba kernel doing the same float operations as
:meth:`ObstacleAvoidance.step_reward`) lets a world run a whole evaluation compiled.

May import numpy, numba (on first use of the kernel) and the config.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field

from thymio_adapt.config.base import Section
from thymio_adapt.config.registry import register
from thymio_adapt.tasks import TaskBase


class ObstacleAvoidanceConfig(Section):
    """Obstacle-avoidance fitness f = Σ s_trans·(1 − s_rot)·(1 − v_sens)."""

    name: Literal["obstacle_avoidance"] = Field("obstacle_avoidance", description="task plug-in")
    max_fitness: float = Field(
        105_000.0,
        gt=0.0,
        le=1e9,
        description="theoretical maximum " "(2·m_max·steps = 2·300·175, seed 000)",
    )
    sensor_max: float = Field(
        4500.0,
        gt=0.0,
        le=10_000.0,
        description="raw reading mapped to v_sens = 1 " "(Thymio's largest raw value, seed 000)",
    )
    rotation_divisor: Literal["max_speed", "twice_max_speed"] = Field(
        "max_speed",
        description="s_rot = |left - right| / m_max clipped to 1 (original code: "
        "original_code_ICES.py:480-487, m_max = 300) or / (2 m_max) (an alternative kept for "
        "comparison)",
    )


#: divisor of |left − right| in s_rot per ``task.rotation_divisor``, in units of m_max
ROTATION_DIVISORS = {"max_speed": 1.0, "twice_max_speed": 2.0}


def obstacle_avoidance_params(
    max_speed: float, sensor_max: float, rotation_divisor: str = "max_speed"
) -> np.ndarray:
    """
    Return the rparams of the reward kernel (:func:`reward_kernel`).

    (s_rot's divisor, sensor_max), the divisor being m_max (``max_speed``, the original code's) or
    2·m_max (``twice_max_speed``), as ``task.rotation_divisor`` chooses; the divisor
    :class:`ObstacleAvoidance` divides by too.
    """
    if rotation_divisor not in ROTATION_DIVISORS:
        raise ValueError(
            f"rotation_divisor must be one of {sorted(ROTATION_DIVISORS)}, "
            f"not {rotation_divisor!r}"
        )
    return np.array(
        [max_speed * ROTATION_DIVISORS[rotation_divisor], sensor_max], dtype=np.float64
    )


def _reward(i, cmd, prox, inputs, ev, rparams):
    """
    Robot i's s_trans·(1 − s_rot)·(1 − v_sens) from row i of ``cmd`` and ``prox``.

    ``rparams`` = (s_rot's divisor, sensor_max). Same operations, in the same order, as
    :meth:`ObstacleAvoidance.step_reward` (readings are >= 0, so a max started at 0 is theirs).
    """
    left = cmd[i, 0]
    right = cmd[i, 1]
    s_rot = min(abs(left - right) / rparams[0], 1.0)
    vmax = 0.0
    for j in range(prox.shape[1]):
        if prox[i, j] > vmax:
            vmax = prox[i, j]
    v_sens = min(max(vmax / rparams[1], 0.0), 1.0)
    return (left + right) * (1.0 - s_rot) * (1.0 - v_sens)


_REWARD = None


def reward_kernel():
    """
    Return the numba kernel ``reward(i, cmd, prox_seen, inputs_seen, ev, rparams) -> float``.

    It follows the contract of :meth:`thymio_adapt.world.planar.world.PlanarWorld.run_steps`;
    compiled once.
    """
    global _REWARD
    if _REWARD is None:
        from numba import njit

        try:
            _REWARD = njit(cache=True)(_reward)
        except RuntimeError:  # read-only install: no on-disk cache
            _REWARD = njit(cache=False)(_reward)
    return _REWARD


class CompiledReward(NamedTuple):
    """
    A task's compiled per-step reward.

    ``step`` is a numba ``reward(i, cmd, prox_seen, inputs_seen, ev, rparams) -> float`` and
    ``params`` its float64 ``rparams``. The task's ``begin`` and ``end`` still run in Python around
    the compiled steps.
    """

    step: object
    params: np.ndarray


class ObstacleAvoidance(TaskBase):
    """
    Per-step reward from the commanded wheel speeds and all proximity sensors.

    - s_trans: left + right speed as assigned to the motors (not normalised);
    - s_rot: |left − right| / m_max clipped to 1 (``rotation_divisor: max_speed``, the original
      code) or / (2·m_max) (``twice_max_speed``), in [0, 1];
    - v_sens: the reading of the sensor nearest to an obstacle / sensor_max, in [0, 1], over
      all sensors whatever the genome (else a robot without front sensors pressed against a
      wall at full speed would score the maximum, seed 000 sec. III-C).
    """

    def __init__(self, cfg, n_robots: int = 1, robot=None):
        super().__init__(n_robots)
        self.max_speed = cfg.controller.max_speed
        self.sensor_max = cfg.task.sensor_max
        self.max_fitness = cfg.task.max_fitness
        self.rotation_divisor = cfg.task.rotation_divisor
        self.rotation_scale = self.max_speed * ROTATION_DIVISORS[self.rotation_divisor]

    def step_reward(self, motors: np.ndarray, raw: np.ndarray, world=None) -> np.ndarray:
        left, right = motors[:, 0], motors[:, 1]
        s_trans = left + right
        s_rot = np.minimum(np.abs(left - right) / self.rotation_scale, 1.0)
        v_sens = np.clip(raw.max(axis=1) / self.sensor_max, 0.0, 1.0)
        return s_trans * (1.0 - s_rot) * (1.0 - v_sens)

    def compiled(self) -> CompiledReward | None:
        """
        Return the compiled equivalent of :meth:`step_reward`.

        None in a subclass that changes it.
        """
        if type(self).step_reward is not ObstacleAvoidance.step_reward:
            return None
        # registers the kernel's closed loop with seed 000's perceptron, cached on disk
        import thymio_adapt.tasks.obstacle_avoidance_loop  # noqa: F401

        return CompiledReward(
            reward_kernel(),
            obstacle_avoidance_params(self.max_speed, self.sensor_max, self.rotation_divisor),
        )


register("task", ObstacleAvoidanceConfig, ObstacleAvoidance)
