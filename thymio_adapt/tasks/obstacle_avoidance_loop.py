"""
Seed 000's obstacle-avoidance reward in the planar world's compiled closed loop.

The reward kernel of :class:`~thymio_adapt.tasks.obstacle_avoidance.ObstacleAvoidance`, its
parameters (:func:`obstacle_avoidance_params`) and the pair's loop cached on disk
(:func:`~thymio_adapt.world.planar.jit_cache.cached_loop`) with seed 000's perceptron: importing
this module registers the loop, which :meth:`ObstacleAvoidance.compiled` does before a world can
look it up. A task module, so that the planar world never imports a task.

May import numpy, numba, :mod:`thymio_adapt.world.planar` and the seed-000 controller and task.
"""

from __future__ import annotations

import numpy as np

from thymio_adapt.tasks.obstacle_avoidance import reward_kernel
from thymio_adapt.world.planar import kernel as K
from thymio_adapt.world.planar.controllers import perceptron
from thymio_adapt.world.planar.jit_cache import cached_loop

#: divisor of |left − right| in s_rot per ``task.rotation_divisor``, in units of m_max
ROTATION_DIVISORS = {"max_speed": 1.0, "twice_max_speed": 2.0}


def obstacle_avoidance_params(
    max_speed: float, sensor_max: float, rotation_divisor: str = "max_speed"
) -> np.ndarray:
    """
    Return the rparams of :func:`obstacle_avoidance_reward`.

    (s_rot's divisor, sensor_max), the divisor being m_max (``max_speed``, the original code's) or
    2·m_max (``twice_max_speed``), as ``task.rotation_divisor`` chooses in
    :class:`~thymio_adapt.tasks.obstacle_avoidance.ObstacleAvoidance`.
    """
    if rotation_divisor not in ROTATION_DIVISORS:
        raise ValueError(
            f"rotation_divisor must be one of {sorted(ROTATION_DIVISORS)}, "
            f"not {rotation_divisor!r}"
        )
    return np.array(
        [ROTATION_DIVISORS[rotation_divisor] * max_speed, sensor_max], dtype=np.float64
    )


#: seed 000's obstacle-avoidance reward: the kernel of
#: :meth:`thymio_adapt.tasks.obstacle_avoidance.ObstacleAvoidance.compiled`
obstacle_avoidance_reward = reward_kernel()


# the world's arrays come as one tuple, ``tuple(KernelArrays)``
@cached_loop(perceptron, obstacle_avoidance_reward)
def loop_perceptron_obstacle_avoidance(
    cparams, cstate, rparams, n_steps, measure_from, rewards, seen_prox, seen_inputs, out,
    world_args,
):
    """Seed 000's closed loop: the perceptron and :func:`obstacle_avoidance_reward`."""
    return K.run_loop_inline(
        perceptron,
        cparams,
        cstate,
        obstacle_avoidance_reward,
        rparams,
        n_steps,
        measure_from,
        rewards,
        seen_prox,
        seen_inputs,
        True,  # its reward reads the IR values seen
        out,
        world_args,
    )
