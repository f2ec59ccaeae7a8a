"""
The planar kernel's data layout: its arrays, parameter indices and compile flavours.

The kernel works on plain arrays (struct of arrays, robot index first):
:class:`~.world.PlanarWorld` allocates them once and hands them over as one
:class:`KernelArrays`. The ``MP_*``, ``WP_*``, ``FP_*``, ``IS_*`` and ``EV_*`` indices place the
entries of the model, world and foraging parameter vectors ``mp``, ``wp``, ``fp``, of the integer
state ``istate`` and of the per-robot events ``ev``; ``_inl`` and ``_hot`` are the two ways the
kernel's functions are compiled (both cached with a stamp of every file they reach,
:func:`~.jit_cache.stamped_njit`).

May import numpy, numba and :mod:`.jit_cache`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from thymio_adapt.numba_cache import ensure_cache_dir

ensure_cache_dir()

from thymio_adapt.world.planar.jit_cache import stamped_njit  # noqa: E402

#: small helpers of the hot loops, inlined into their callers
_inl = stamped_njit(error_model="numpy", inline="always")
#: the per-step functions (no Python division-by-zero checks: a zero divisor cannot occur by
#: construction); they allocate nothing, so they run without numba's reference counting
#: (``_nrt=False``). With it, every call increfs and decrefs each array argument (atomic updates):
#: 20-50 of them per robot-step, about half of its time (the move alone: 170 -> 64 ns).
#: Results are unchanged (no arithmetic differs).
_hot = stamped_njit(error_model="numpy", _nrt=False)

# model parameters (mp)
(
    MP_RADIUS,
    MP_OFFSET,
    MP_AXIS,
    MP_UPM,
    MP_MAXU,
    MP_IR_RANGE,
    MP_WHEEL_NOISE,
    MP_IR_NOISE,
    MP_IR_ROUND,
    MP_IR_SCALE,
    MP_REACH,
) = range(11)
N_MP = 11
# world parameters (wp)
(
    WP_DT, WP_SENSOR_PERIOD, WP_BOX, WP_X0, WP_X1, WP_Y0, WP_Y1, WP_COLLISION, WP_FORAGE,
    WP_CMD_DELAY, WP_EULER,
) = range(11)  # fmt: skip
N_WP = 11
#: the most control steps a command may wait before it moves the robot (``WP_CMD_DELAY``); the
#: world's command array holds the applied pair and this many waiting pairs
MAX_CMD_DELAY = 2
COLLISION_SLIDE, COLLISION_REVERT = 0, 1
# foraging parameters (fp)
(
    FP_NEST_X,
    FP_NEST_Y,
    FP_NEST_R,
    FP_PICK,
    FP_CONE_COS,
    FP_PUCK_RANGE,
    FP_NEST_RANGE,
    FP_RMIN,
    FP_RMAX,
    FP_PUCK_R,
    FP_PUSH,
) = range(11)
N_FP = 11
# integer state (istate)
IS_NPOS, IS_UPOS, IS_STEPS, IS_NEXT_REFRESH = range(4)
N_IS = 4
# events (ev), per robot
EV_DELIVERED, EV_PICKED, EV_DELIVERED_TOTAL, EV_PICKED_TOTAL = range(4)
N_EV = 4
#: task inputs appended after the IR values when foraging is on (original code's input order:
#: WallRaySensor id 1, PreyCarriedSensor id 2, PreySensor id 3, NestSensor id 4 in forage.conf)
TASK_INPUTS = ("carrying", "puck", "nest")


class KernelArrays(NamedTuple):
    """
    Every array of a planar world the kernel reads or writes, in the kernel's fixed order.

    Numba compiles a function taking it as if it took the arrays one by one (same code, same
    bits). From Python, numba dispatches separate arrays fastest, a plain ``tuple(arrays)`` next
    (a named one is typed in Python: about 1.5 us more per call), so the entry points Python
    calls take one of those and name them inside: ``kernel.step_n(n, *arrays)`` (per step), the
    closed loops and ``kernel.refresh_sensors`` ``tuple(arrays)``. n robots, k IR sensors, g
    arenas, p pucks per arena.
    """

    poses: np.ndarray  # (n, 3) x, y, heading of each wheel-axis midpoint
    prev: np.ndarray  # (n, 3) the poses before the last move
    cmd: np.ndarray  # (n, 2 + 2 MAX_CMD_DELAY) applied (left, right), then the waiting pairs
    mp: np.ndarray  # (N_MP,) model parameters
    wp: np.ndarray  # (N_WP,) world parameters
    fp: np.ndarray  # (N_FP,) foraging parameters
    sens: np.ndarray  # (k, 5) sensor x, y, yaw, cos(yaw), sin(yaw)
    rays: np.ndarray  # (rays, 2) unit ray directions of a sensor, in its frame
    walls: np.ndarray  # (w, 6) wall boxes: centre x, y, cos, sin, half lengths
    curve_x: np.ndarray  # IR value curve: distances ...
    curve_y: np.ndarray  # ... and values
    gstart: np.ndarray  # (g + 1,) first robot of each arena, then n
    grp: np.ndarray  # (n,) arena of each robot
    pucks: np.ndarray  # (g, p, 2) puck centres
    carrier: np.ndarray  # (g, p) robot carrying each puck, -1 when free
    carried: np.ndarray  # (n,) puck each robot carries, -1 when none
    ev: np.ndarray  # (n, N_EV) events
    prox: np.ndarray  # (n, k) raw IR values
    dist: np.ndarray  # (n, k) nearest ray distances, inf = none
    inputs: np.ndarray  # (n, n_inputs) network inputs
    centres: np.ndarray  # (n, 4) body-disc centre x, y and cos, sin of the heading
    near: np.ndarray  # (max(w, 1),) scratch: the walls near a robot
    istate: np.ndarray  # (N_IS,) integer state
    npool: np.ndarray  # pre-drawn standard normals
    upool: np.ndarray  # pre-drawn uniforms
