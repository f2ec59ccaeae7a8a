"""
The numba kernel of the planar world: n differential-drive robots, IR rays, collisions, foraging.

Everything works on plain arrays (struct of arrays, robot index first, one
:class:`~.kernel_layout.KernelArrays`) so one call advances many robots -- and many independent
arenas -- at once. :class:`~.world.PlanarWorld` owns the arrays. This module holds the world's
step and the closed loops; the parts live in

* :mod:`.kernel_layout`: the arrays, the indices of the parameter vectors (``MP_*``, ``WP_*``,
  ``FP_*``, ``IS_*``, ``EV_*``), the two compile flavours;
* :mod:`.kernel_physics`: wheels and collisions;
* :mod:`.kernel_foraging`: deliveries, pick-ups, pushed pucks, respawns;
* :mod:`.kernel_sensing`: IR rays, puck and nest sensors;
* :mod:`.jit_cache`: inlined twins and the closed loops cached on disk.

One world step, for every robot in index order
  1. wheels: commanded speeds (robot units), optional multiplicative noise (1 + sd·N), clipped to
     ± max, then the *exact* differential-drive arc over the control period (in substeps so that no
     robot moves more than half its radius at once in the "slide" collision mode);
  2. collisions, kinematic: "slide" pushes the body disc out of walls along the contact normal and
     pushes overlapping robots of the same arena apart (half each); "revert" (JBotEvolver's
     ``SimpleCollisionManager``) puts a robot that touches a wall back at its previous position,
     its heading unchanged;
  3. foraging (when on): a carried puck is delivered when its robot's centre is inside the nest and
     respawns at once at a random place; then a robot carrying nothing picks the nearest free puck
     whose centre is within ``pick`` of its rim; free pucks a robot runs into are pushed aside;
  4. sensors, when a sensor period has elapsed: IR rays vs walls and vs the discs of other robots
     in the same arena, the robot's value curve, mean over the rays of a sensor, additive noise;
     puck and nest sensors (cone, range) and the carrying flag.

Random numbers come from two pools of pre-drawn numbers (standard normals, uniforms) that the
Python side refills from seeded generators; a step that could run a pool dry returns first.

The per-step functions (``_hot``) run without numba's reference counting: they allocate nothing,
and the counting of their array arguments was most of a step's time. ``run_loop`` keeps it (the
controllers it is given may allocate). The closed loop of a known (controller, reward) pair is
cached on disk (:func:`~.jit_cache.cached_loop`, with a freshness stamp covering every file it
inlines).

May import numpy, numba, the standard library and the kernel's modules listed above.
"""

from __future__ import annotations

import math

from thymio_adapt.numba_cache import ensure_cache_dir

ensure_cache_dir()

from numba import njit  # noqa: E402

# cached_loop, compiled_sources, loop_for, delivered_reward, EV_DELIVERED, WP_BOX: the kernel's
# names for the controller modules and the tasks
from thymio_adapt.world.planar.jit_cache import (  # noqa: E402, F401
    cached_loop,
    compiled_sources,
    inline_twin,
    loop_for,
)
from thymio_adapt.world.planar.kernel_foraging import (  # noqa: E402, F401
    _forage,
    delivered_reward,
)
from thymio_adapt.world.planar.kernel_layout import (  # noqa: E402, F401
    _hot,
    EV_DELIVERED,
    IS_NEXT_REFRESH,
    IS_NPOS,
    IS_STEPS,
    IS_UPOS,
    KernelArrays,
    MP_IR_NOISE,
    MP_WHEEL_NOISE,
    WP_BOX,
    WP_CMD_DELAY,
    WP_DT,
    WP_FORAGE,
    WP_SENSOR_PERIOD,
)
from thymio_adapt.world.planar.kernel_physics import _move_and_collide  # noqa: E402
from thymio_adapt.world.planar.kernel_sensing import sense  # noqa: E402

_EPS_T = 1e-9


@_hot
def clip_speeds(speeds, max_units, out):
    """
    Copy (n, 2) speeds clipped to ± max_units into ``out``.

    False (``out`` untouched) when any is NaN or infinite.
    """
    n = speeds.shape[0]
    for i in range(n):
        for j in range(2):
            if not math.isfinite(speeds[i, j]):
                return False
    for i in range(n):
        for j in range(2):
            out[i, j] = min(max(speeds[i, j], -max_units), max_units)
    return True


@_hot
def pools_ok(n, k, mp, wp, npool, upool, istate):
    """Whether both pools hold enough numbers for one more world step of n robots."""
    need_n = 0
    if mp[MP_WHEEL_NOISE] > 0.0:
        need_n += 2 * n
    if mp[MP_IR_NOISE] > 0.0:
        need_n += k * n
    need_u = 2 * n if wp[WP_FORAGE] != 0.0 else 0
    return (npool.shape[0] - istate[IS_NPOS] >= need_n) and (
        upool.shape[0] - istate[IS_UPOS] >= need_u
    )


@_hot
def step_all(a):
    """
    One control step of the whole world, ``a`` its :class:`~.kernel_layout.KernelArrays`.

    The caller has checked :func:`pools_ok`.
    """
    _move_and_collide(
        a.poses, a.prev, a.cmd, a.mp, a.wp, a.walls, a.gstart, a.centres, a.npool, a.istate
    )
    if a.wp[WP_FORAGE] != 0.0:
        _forage(
            a.centres, a.mp, a.wp, a.fp, a.grp, a.pucks, a.carrier, a.carried, a.ev, a.upool,
            a.istate,
        )
    istate = a.istate
    istate[IS_STEPS] += 1
    dt = a.wp[WP_DT]
    sp = a.wp[WP_SENSOR_PERIOD]
    t = istate[IS_STEPS] * dt
    if t + _EPS_T >= istate[IS_NEXT_REFRESH] * sp:
        sense(a)
        istate[IS_NEXT_REFRESH] = int(math.floor(t / sp + _EPS_T)) + 1


@_hot
def step_n(
    n_steps, poses, prev, cmd, mp, wp, fp, sens, rays, walls, curve_x, curve_y, gstart, grp, pucks,
    carrier, carried, ev, prox, dist, inputs, centres, near, istate, npool, upool,
):
    """
    Up to ``n_steps`` steps with the held commands.

    The world's arrays follow one by one, in :class:`~.kernel_layout.KernelArrays` order
    (``step_n(n, *arrays)``): the per-step call from Python, and numba dispatches separate array
    arguments fastest (0.7 us a call, 1.1 us for one tuple of them). Returns the steps done
    (fewer when a pool ran low).
    """
    a = KernelArrays(
        poses, prev, cmd, mp, wp, fp, sens, rays, walls, curve_x, curve_y, gstart, grp, pucks,
        carrier, carried, ev, prox, dist, inputs, centres, near, istate, npool, upool,
    )
    n = poses.shape[0]
    k = sens.shape[0]
    for s in range(n_steps):
        if not pools_ok(n, k, mp, wp, npool, upool, istate):
            return s
        step_all(a)
    return n_steps


# step_n's parameters are KernelArrays' fields (one list, checked here)
assert step_n.py_func.__code__.co_varnames[1: 1 + len(KernelArrays._fields)] == (
    KernelArrays._fields
)


@_hot
def refresh_sensors(world_args):
    """
    Refresh every robot's sensors now (:func:`~.kernel_sensing.sense`).

    ``world_args``: ``tuple(KernelArrays)``, the plain tuple Python passes in fastest.
    """
    sense(KernelArrays(*world_args))


def _run_loop(
    ctrl,
    cparams,
    cstate,
    reward,
    rparams,
    n_steps,
    measure_from,
    rewards,
    seen_prox,
    seen_inputs,
    keep_seen,
    out,
    world_args,
):
    """
    Run the closed loop, compiled.

    Every step each robot's controller turns its sensors into wheel commands, the world steps
    (with the command of ``WP_CMD_DELAY`` steps before, 0 = this step's), and
    from step ``measure_from`` on the reward of the step is added to ``rewards``. Returns the steps
    done (fewer when a pool ran low; call again for the rest). ``world_args``: the world's arrays
    as one plain tuple, ``tuple(KernelArrays)``.

    ``ctrl(i, prox, inputs, params, state, out2)`` writes robot i's (left, right) commands in
    robot speed units into ``out2``, reading row i of the 2-D arrays ``prox`` (n, n_ir) raw IR,
    ``inputs`` (n, n_inputs), ``params`` (n, P), ``state`` (n, S) (rows, not views, so no array
    is created per call); ``reward(i, cmd, prox_seen, inputs_seen, ev, rparams) -> float`` scores
    robot i's step from row i of the commands, of the sensor values the controller saw and of the
    step's events (``ev[i, EV_DELIVERED]``). Both must be numba-compiled functions.
    ``keep_seen`` False skips the copies into ``seen_prox`` / ``seen_inputs`` for a reward that
    never reads them (seed 001's pucks delivered: 4 % of a step). ``out``: a scratch of 2 floats
    for the controller's commands (the loop allocates nothing, see :data:`run_loop`).
    """
    a = KernelArrays(*world_args)
    cmd = a.cmd
    prox = a.prox
    inputs = a.inputs
    n = a.poses.shape[0]
    k = a.sens.shape[0]
    n_in = inputs.shape[1]
    delay = int(a.wp[WP_CMD_DELAY])
    last = 2 * delay  # the newest command's column
    for s in range(n_steps):
        if not pools_ok(n, k, a.mp, a.wp, a.npool, a.upool, a.istate):
            return s
        for i in range(n):
            out[0] = 0.0
            out[1] = 0.0
            ctrl(i, prox, inputs, cparams, cstate, out)
            a0 = out[0]
            b0 = out[1]
            for c in range(last):  # the waiting commands move up; the oldest is applied
                cmd[i, c] = cmd[i, c + 2]
            cmd[i, last] = a0 if math.isfinite(a0) else 0.0
            cmd[i, last + 1] = b0 if math.isfinite(b0) else 0.0
        if keep_seen and s >= measure_from:
            for i in range(n):
                for j in range(k):
                    seen_prox[i, j] = prox[i, j]
                for j in range(n_in):
                    seen_inputs[i, j] = inputs[i, j]
        step_all(a)
        if s >= measure_from:
            for i in range(n):
                rewards[i] += reward(i, cmd, seen_prox, seen_inputs, a.ev, rparams)
    return n_steps


# Not cached on disk: the controller and reward arrive as first-class functions, so every process
# compiles its own specialisation and numba's cache index for it only grows (and was seen to
# break: 'underlying object has vanished'). Compiling it costs ~2 s once per process; the known
# pairs run cached loops instead (:func:`cached_loop`). With reference counting: its controller
# and reward may allocate.
run_loop = njit(cache=False, error_model="numpy")(_run_loop)


_step_all_inline = inline_twin(
    step_all,
    _move_and_collide=inline_twin(_move_and_collide),
    _forage=inline_twin(_forage),
    sense=inline_twin(sense),
)
#: :func:`_run_loop` for a :func:`~.jit_cache.cached_loop`, inlined into it with the step's parts
#: inlined too (there the pair are globals, no function pointers, so numba can cache the whole).
#: The loop allocates nothing and is compiled without reference counting: so must be the pair.
run_loop_inline = inline_twin(
    _run_loop, step_all=_step_all_inline, pools_ok=inline_twin(pools_ok)
)
