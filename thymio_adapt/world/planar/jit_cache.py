"""
The planar kernel's compilation machinery: inlined twins and closed loops cached on disk.

``run_loop`` (:mod:`.kernel`) takes the controller and the reward as arguments, so it cannot be
cached and every process compiles it (1-2 s). For the known (controller, reward) pairs a module
defines a *specialised* loop with :func:`cached_loop`: a plain ``@njit(cache=True)`` function that
calls ``run_loop_inline`` with the pair as globals (the same code, so the same bits; passed on to
``run_loop``, a dispatcher, the pair would become function pointers, which numba refuses to
cache: "uses dynamic globals"). Like ``run_loop`` it takes the world's arrays as one plain tuple
(cheap to dispatch: numba type-checks a tuple of arrays in C, while each function argument
costs microseconds per call). ``PlanarWorld`` runs a pair's cached loop when one is registered,
``run_loop`` otherwise.

Staleness: numba only checks the hash of the file that defines a cached function, yet the
specialised loop holds the compiled code of everything it calls (the kernel's modules, the
controller's and the reward's modules, :mod:`thymio_adapt.world.raycast`, ...).
:func:`cached_loop` therefore adds the hashes of all those files to the cache's freshness stamp:
a change to any callee's source file makes the stored loop stale and it is compiled anew. Any
other cached function that calls into another module is compiled by :func:`stamped_njit`, which
does the same (``test/world/planar/test_planar_cache.py`` finds every one that is not).

May import numba and the standard library.
"""

from __future__ import annotations

import hashlib
import inspect
import os
from pathlib import Path
import types

from thymio_adapt.numba_cache import ensure_cache_dir

ensure_cache_dir()

from numba import njit  # noqa: E402


def inline_twin(fn, **callees):
    """
    Return an inlined twin of the ``_hot`` function ``fn``: its code, callees swapped by name.

    For the cached closed loops, which run without reference counting: there the parts of a world
    step are inlined (numba IR) instead of called. Called, each took its array arguments as
    separate scalars (nine per 2-D array, about 500 per robot-step): inlined, a seed-001 step
    takes 0.29 instead of 0.42 us, the same operations in the same order. Not for counted
    callers (:data:`.kernel.run_loop`, whose controllers may allocate): inlined there, every array
    use would be counted and cost more, not less. Not cached itself (only ever inlined).
    """
    py = fn.py_func if hasattr(fn, "py_func") else fn
    scope = dict(py.__globals__)
    scope.update(callees)
    twin = types.FunctionType(py.__code__, scope, py.__name__, py.__defaults__, py.__closure__)
    twin.__qualname__ = py.__qualname__
    return njit(error_model="numpy", _nrt=False, inline="always")(twin)


#: (controller, reward) -> its cached loop
_LOOPS: dict = {}


def _code_names(code) -> set:
    names = set(code.co_names)
    for c in code.co_consts:
        if hasattr(c, "co_names"):
            names |= _code_names(c)
    return names


def compiled_sources(dispatcher) -> list[str]:
    """
    Return the source files of ``dispatcher`` and of every numba function it reaches, sorted.

    Reached through its globals (also as ``module.function``).
    """
    from types import ModuleType

    from numba.core.dispatcher import Dispatcher

    seen: set = set()
    files: set = set()
    todo = [dispatcher]
    while todo:
        d = todo.pop()
        if id(d) in seen:
            continue
        seen.add(id(d))
        py = d.py_func
        files.add(os.path.abspath(inspect.getfile(py)))
        names = _code_names(py.__code__)
        for name in names:
            obj = py.__globals__.get(name)
            if isinstance(obj, Dispatcher):
                todo.append(obj)
            elif isinstance(obj, ModuleType):
                attrs = (getattr(obj, n, None) for n in names)
                todo.extend(a for a in attrs if isinstance(a, Dispatcher))
    return sorted(files)


def _sources_stamp(files) -> tuple:
    return tuple((f, hashlib.sha256(Path(f).read_bytes()).hexdigest()) for f in files)


def _stamp(dispatcher) -> bool:
    """Add the sources ``dispatcher`` reaches to its cache's freshness stamp (False: cannot)."""
    try:
        stamp_file = dispatcher._cache._cache_file
        stamp_file._source_stamp = (
            stamp_file._source_stamp,
            _sources_stamp(compiled_sources(dispatcher)),
        )
    except (AttributeError, OSError, RuntimeError):
        return False
    return True


def stamped_njit(**options):
    """
    ``njit(cache=True, **options)`` whose cache is fresh only while every file it reaches is.

    For a cached function that calls numba functions of other modules: numba checks only its own
    file, so an edit of a callee would leave the stored code in use. Compiled uncached where the
    stamp cannot be set (not numba 0.68's cache, no cache folder).
    """

    def decorate(fn):
        compiled = njit(cache=True, **options)(fn)
        return compiled if _stamp(compiled) else njit(cache=False, **options)(fn)

    return decorate


def cached_loop(ctrl, reward):
    """
    Register the decorated loop as the cached loop of its (controller, reward) pair.

    Decorator registering ``fn(cparams, cstate, rparams, n_steps, measure_from, rewards, seen_prox,
    seen_inputs, out, world_args)`` -- which must return ``kernel.run_loop_inline(ctrl, ...,
    keep_seen, out, world_args)`` with ``ctrl`` and ``reward`` as globals and ``keep_seen`` a
    constant -- as the cached loop of that pair. Compiled with ``cache=True`` and without
    reference counting (the pair must allocate nothing), its cache fresh only while every source
    file it reaches is unchanged (see the module's docstring); where numba's cache internals
    differ from 0.68's, it is compiled uncached instead.
    """

    def register(fn):
        # not numba 0.68's cache, or no cache folder (read-only install): compiled per process
        loop = stamped_njit(error_model="numpy", _nrt=False)(fn)
        _LOOPS[(ctrl, reward)] = loop
        return loop

    return register


def loop_for(ctrl, reward):
    """
    Return the registered cached loop of (``ctrl``, ``reward``).

    Or None (then use :data:`.kernel.run_loop`).
    """
    return _LOOPS.get((ctrl, reward))
