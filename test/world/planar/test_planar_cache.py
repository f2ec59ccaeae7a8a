"""
The planar world's cached closed loops (:func:`thymio_adapt.world.planar.kernel.cached_loop`).

The known (controller, reward) pairs run loops numba caches on disk; they must give the bits of
the generic uncached loop, and a change to any file holding code they inline (not only the
file defining them, all numba itself checks) must make the stored loop stale.
"""

import os
import subprocess
import sys
import textwrap

from numba import njit
import numpy as np
import pytest

from thymio_adapt.controllers.neat_network import __file__ as NEAT_NETWORK_FILE
from thymio_adapt.controllers.perceptron import __file__ as PERCEPTRON_FILE
from thymio_adapt.tasks import obstacle_avoidance_loop as OAL
from thymio_adapt.tasks.obstacle_avoidance import __file__ as OA_FILE
from thymio_adapt.tasks.obstacle_avoidance import obstacle_avoidance_params
from thymio_adapt.world import raycast
from thymio_adapt.world.planar import controllers as C
from thymio_adapt.world.planar import kernel as K
from thymio_adapt.world.planar import neat_controller as N
from thymio_adapt.world.planar.world import PlanarWorld


def _real(path):
    return os.path.abspath(path)


def test_known_pairs_have_cached_loops_stamped_with_every_inlined_file():
    seed000 = K.loop_for(C.perceptron, OAL.obstacle_avoidance_reward)
    seed001 = K.loop_for(N.neat_controller, K.delivered_reward)
    assert seed000 is OAL.loop_perceptron_obstacle_avoidance
    assert seed001 is N.loop_neat_delivered
    assert K.loop_for(C.fixed_wheels, C.no_reward) is None  # others: the generic loop
    for loop, files in ((seed000, (PERCEPTRON_FILE, OA_FILE, OAL.__file__)),
                        (seed001, (NEAT_NETWORK_FILE, N.__file__))):
        assert type(loop._cache).__name__ == "FunctionCache"  # cached on disk, not a NullCache
        sources = K.compiled_sources(loop)
        for f in files + (K.__file__, raycast.__file__):
            assert _real(f) in sources
        stamp = loop._cache._cache_file._source_stamp
        assert dict(stamp[1]).keys() == set(sources)


def _seed000_world():
    return PlanarWorld(6, 0.05, np.random.default_rng(3))


def test_cached_seed000_loop_gives_the_generic_loops_bits():
    rng = np.random.default_rng(4)
    params = C.perceptron_params(rng.uniform(-4, 4, (6, 16)), np.ones((6, 7), dtype=bool), 300.0,
                                 2250.0, 2250.0)
    rp = obstacle_avoidance_params(300.0, 4500.0)
    out = []
    for loop in (None, OAL.loop_perceptron_obstacle_avoidance):
        w = _seed000_world()
        rewards = np.zeros(6)
        seen_p, seen_i = np.zeros_like(w._prox), np.zeros_like(w._inputs)
        args = (params, np.zeros((6, 1)), rp, 205, 30, rewards, seen_p, seen_i, np.zeros(2),
                w._cached_args)
        if loop is None:
            done = K.run_loop(C.perceptron, args[0], args[1], OAL.obstacle_avoidance_reward,
                              *args[2:-2], True, *args[-2:])
        else:
            done = loop(*args)
        out.append((done, rewards, w.poses(), w.read_proximity()))
    (d0, r0, p0, s0), (d1, r1, p1, s1) = out
    assert d0 == d1 == 205
    assert r0.tobytes() == r1.tobytes() and np.any(r0 != 0.0)
    assert p0.tobytes() == p1.tobytes() and s0.tobytes() == s1.tobytes()


def test_closed_loop_equals_run_steps():
    rng = np.random.default_rng(5)
    params = C.perceptron_params(rng.uniform(-4, 4, (6, 16)), np.ones((6, 7), dtype=bool), 300.0,
                                 2250.0, 2250.0)
    rp = obstacle_avoidance_params(300.0, 4500.0)
    a, b = _seed000_world(), _seed000_world()
    run = b.closed_loop(C.perceptron, OAL.obstacle_avoidance_reward, rp)
    for _ in range(3):
        fa = a.run_steps(C.perceptron, params, np.zeros((6, 1)), 60, OAL.obstacle_avoidance_reward,
                         rp, measure_from=10)
        fb = run(params, np.zeros((6, 1)), 60, 10)
        assert fa.tobytes() == fb.tobytes()
    assert a.poses().tobytes() == b.poses().tobytes()
    with pytest.raises(ValueError, match="6 rows"):
        run(params[:2], np.zeros((2, 1)), 5)


@njit
def _allocating_wheels(i, prox, inputs, params, state, out):
    """fixed_wheels through a temporary array (a cached loop, uncounted, could not hold it)."""
    tmp = np.zeros(2)
    tmp[0] = params[i, 0]
    tmp[1] = params[i, 1]
    out[0] = tmp[0]
    out[1] = tmp[1]


def test_a_controller_that_allocates_runs_in_the_generic_loop():
    params = np.tile([120.0, -80.0], (6, 1))
    a, b = _seed000_world(), _seed000_world()
    a.run_steps(_allocating_wheels, params, np.zeros((6, 1)), 40)
    b.run_steps(C.fixed_wheels, params, np.zeros((6, 1)), 40)
    assert a.poses().tobytes() == b.poses().tobytes()
    assert np.any(a.poses() != _seed000_world().poses())  # the robots moved


_CALLEE = """
from numba import njit


@njit(cache=True)
def ctrl(x):
    return x * {factor}
"""

_LOOP = """
import callee
from thymio_adapt.world.planar import kernel as K


@K.cached_loop(callee.ctrl, None)
def loop(x):
    return callee.ctrl(x)


print(loop(2.0), sum(loop.stats.cache_hits.values()), sum(loop.stats.cache_misses.values()))
"""


@pytest.mark.slow
def test_a_changed_callee_file_makes_the_cached_loop_stale(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "callee.py").write_text(textwrap.dedent(_CALLEE.format(factor=3.0)))
    (pkg / "user.py").write_text(textwrap.dedent(_LOOP))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(pkg))

    def run():
        out = subprocess.run([sys.executable, str(pkg / "user.py")], env=env, cwd=pkg,
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        value, hits, misses = out.stdout.split()
        return float(value), int(hits), int(misses)

    assert run() == (6.0, 0, 1)     # compiled and stored
    assert run() == (6.0, 1, 0)     # loaded
    # same size, new content: numba alone would load the stale loop (user.py is unchanged)
    (pkg / "callee.py").write_text(textwrap.dedent(_CALLEE.format(factor=5.0)))
    assert run() == (10.0, 0, 1)
    assert run() == (10.0, 1, 0)


def _cached_dispatchers():
    """Every dispatcher of the package numba caches on disk, with its module's name."""
    import importlib
    from pathlib import Path

    from numba.core.dispatcher import Dispatcher

    root = Path(K.__file__).resolve().parents[2]
    for path in sorted(root.rglob("*.py")):
        if "njit" not in path.read_text():
            continue
        name = ".".join(path.relative_to(root.parent).with_suffix("").parts)
        module = importlib.import_module(name)
        for obj in vars(module).values():
            if (isinstance(obj, Dispatcher) and obj.py_func.__module__ == name
                    and type(obj._cache).__name__ == "FunctionCache"):
                yield name, obj


def test_every_cached_function_that_calls_into_another_file_is_stamped_with_it():
    """
    Find every cached function that reaches another file's code unstamped.

    Numba checks only the defining file of a cached function, so one that calls another
    module's code must carry a stamp of that file (``jit_cache.stamped_njit``), or an edit of
    the callee leaves stale machine code in use (a fixed ``cube`` kept its old bits that way).
    """
    checked = 0
    for name, d in _cached_dispatchers():
        sources = K.compiled_sources(d)
        if len(sources) < 2:
            continue
        stamp = d._cache._cache_file._source_stamp
        assert isinstance(stamp, tuple) and len(stamp) == 2 and isinstance(stamp[1], tuple), (
            f"{name}.{d.py_func.__name__} reaches {sources} but is stamped with its own file only"
        )
        assert dict(stamp[1]).keys() == set(sources), (name, d.py_func.__name__)
        checked += 1
    assert checked >= 5  # the kernel's steps, the NEAT controller, the cached loops
