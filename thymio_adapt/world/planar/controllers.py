"""
Compiled controllers and rewards for :meth:`PlanarWorld.run_steps`, and how to pack their data.

Contract (all ``@njit``):

* controller ``ctrl(i, prox, inputs, params, state, out2)``: writes robot ``i``'s (left, right)
  wheel commands in robot speed units into ``out2``, reading row ``i`` of the 2-D float64 arrays
  ``prox`` (n, n_ir) raw IR, ``inputs`` (n, n_inputs) network inputs, ``params`` (n, P) and
  ``state`` (n, S) given to ``run_steps`` (whole arrays and an index, so no array view is made
  per call -- that alone cost more than the world's step);
* reward ``reward(i, cmd, prox_seen, inputs_seen, ev, rparams) -> float``: robot ``i``'s score of
  the step from row ``i`` of the commands, the sensor values the controller saw and the step's
  events (``ev[i, kernel.EV_DELIVERED]`` = pucks delivered in the step).

Shipped here: seed 000's perceptron (:func:`perceptron`, packed by :func:`perceptron_params`, the
kernel of :class:`thymio_adapt.controllers.perceptron.Controllers`), a fixed-wheels controller for
tests, :func:`no_reward`, and :func:`sigmoid_outputs_to_wheels` for networks with outputs in
[0, 1]. A task's reward kernel and its cached loop live with the task (a world never imports a
task): seed 000's in :mod:`thymio_adapt.tasks.obstacle_avoidance_loop`.

May import numpy, numba, :mod:`.kernel` and the seed-000 controller module (whose kernel it
re-exports).
"""

from __future__ import annotations

import math

import numpy as np

from thymio_adapt.world.planar import (  # noqa: F401  (sets the numba cache folder first)
    kernel as K,
)
from numba import njit  # noqa: E402

from thymio_adapt.controllers.perceptron import (  # noqa: E402
    perceptron_kernel as _perceptron_kernel,
)

#: perceptron params row: 8×2 weights (7 sensors + bias, × left/right), then m_max, offset, scale
PERCEPTRON_WEIGHTS = 16
PERCEPTRON_PARAMS = PERCEPTRON_WEIGHTS + 3


#: seed 000's perceptron: the very kernel :class:`thymio_adapt.controllers.perceptron.Controllers`
#: evaluates (sum from 0 over the sensors, bias last, libm tanh): compiled and stepped runs agree
perceptron = _perceptron_kernel()


def perceptron_params(
    weights,
    genomes,
    max_speed: float,
    sensor_offset: float,
    sensor_scale: float,
    n_sensors: int = 7,
) -> np.ndarray:
    """
    Return (n, 19) rows for :func:`perceptron` from per-robot memome weights and genomes.

    Weights: left motor's 7 + bias, then the right motor's; genomes: active-sensor masks; as
    ``Controllers.load`` does.
    """
    rows = []
    for w, g in zip(weights, genomes):
        m = np.asarray(w, dtype=float).reshape(2, n_sensors + 1).T.copy()
        m[:n_sensors][~np.asarray(g, dtype=bool)] = 0.0
        rows.append(np.concatenate((m.reshape(-1), [max_speed, sensor_offset, sensor_scale])))
    return np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(len(rows), -1))


@njit(cache=True)
def fixed_wheels(i, prox, inputs, params, state, out):
    """Constant commands: params row = (left, right)."""
    out[0] = params[i, 0]
    out[1] = params[i, 1]


@njit(cache=True)
def delivered_reward(i, cmd, prox, inputs, ev, rparams):
    """Pucks delivered in the step (seed 001's fitness: pucks delivered per evaluation)."""
    return ev[i, K.EV_DELIVERED]


@njit(cache=True)
def no_reward(i, cmd, prox, inputs, ev, rparams):
    return 0.0


@njit(cache=True, inline="always")
def sigmoid_outputs_to_wheels(o_left, o_right, max_speed, out):
    """Map outputs in [0, 1] to wheel speeds (o − 0.5)·2·max (JBotEvolver TwoWheelActuator)."""
    out[0] = (o_left - 0.5) * 2.0 * max_speed
    out[1] = (o_right - 0.5) * 2.0 * max_speed


@njit(cache=True)
def sigmoid_perceptron(i, prox, inputs, params, state, out):
    """
    Run NEAT's starting network on the network inputs.

    Inputs fully connected to 2 sigmoid outputs, no hidden nodes: o = σ(b + Σ w·x), wheels
    (o − 0.5)·2·max. params row: n_in×2 weights (input-major: w[j, left], w[j, right]), then 2
    biases, then max speed.
    """
    k = inputs.shape[1]
    a0 = params[i, 2 * k]
    a1 = params[i, 2 * k + 1]
    for j in range(k):
        a0 += params[i, 2 * j] * inputs[i, j]
        a1 += params[i, 2 * j + 1] * inputs[i, j]
    o0 = 1.0 / (1.0 + math.exp(-a0))
    o1 = 1.0 / (1.0 + math.exp(-a1))
    sigmoid_outputs_to_wheels(o0, o1, params[i, 2 * k + 2], out)


# The known pairs' closed loops, cached on disk (:func:`.jit_cache.cached_loop`; the world's
# arrays come as one tuple, ``tuple(KernelArrays)``). Seed 000's pair (perceptron and
# obstacle-avoidance reward) is the task's: :mod:`thymio_adapt.tasks.obstacle_avoidance_loop`.
@K.cached_loop(sigmoid_perceptron, K.delivered_reward)
def loop_sigmoid_perceptron_delivered(
    cparams, cstate, rparams, n_steps, measure_from, rewards, seen_prox, seen_inputs, out,
    world_args,
):
    """Foraging with NEAT's starting network (the world-alone benchmark)."""
    return K.run_loop_inline(
        sigmoid_perceptron,
        cparams,
        cstate,
        K.delivered_reward,
        rparams,
        n_steps,
        measure_from,
        rewards,
        seen_prox,
        seen_inputs,
        False,  # pucks delivered reads no sensor
        out,
        world_args,
    )
