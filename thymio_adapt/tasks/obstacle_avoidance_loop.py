"""
Seed 000's obstacle-avoidance reward in the planar world's compiled closed loop.

The reward kernel of :class:`~thymio_adapt.tasks.obstacle_avoidance.ObstacleAvoidance` (its
parameters: :func:`~thymio_adapt.tasks.obstacle_avoidance.obstacle_avoidance_params`) and the
pair's loop cached on disk (:func:`~thymio_adapt.world.planar.jit_cache.cached_loop`) with seed
000's perceptron: importing this module registers the loop, which
:meth:`ObstacleAvoidance.compiled` does before a world can look it up. A task module, so that
the planar world never imports a task.

May import numba, :mod:`thymio_adapt.world.planar` and the seed-000 controller and task.
"""

from __future__ import annotations

from thymio_adapt.tasks.obstacle_avoidance import reward_kernel
from thymio_adapt.world.planar import kernel as K
from thymio_adapt.world.planar.controllers import perceptron
from thymio_adapt.world.planar.jit_cache import cached_loop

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
