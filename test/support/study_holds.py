"""
Holding a study's worker processes still while a test interrupts it or kills a node.

The studies' counterpart of :mod:`holds` (which holds a swarm graph): the processes that execute
a study's runs are stopped (SIGSTOP) before the action and continued (SIGCONT) after it, and the
study is checked to be unfinished while they are held: with every worker stopped no run can
finish, however fast the machine, so the action provably lands mid-study.

- :func:`pool_workers` / :func:`ray_workers`: the worker processes under a driver or a Ray node
  (never the driver, a raylet, the GCS or a resource tracker).
- :func:`unplaced_runs` / :func:`committed_generation`: progress a held study cannot make (a
  run's bag is moved into place by its worker; a DLES run commits its generations there).
- :func:`study_held`: hold workers and fail with :class:`~holds.RunEnded` when nothing is pending.
- :func:`interrupt_held`: SIGINT a driver with its workers held; continue them once it reacted.
- :func:`terminated` / :func:`interrupted`: whether the held workers have been sent the driver's
  SIGTERM / the group's SIGINT (:func:`holds.pending_signals`).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
from pathlib import Path
from typing import Callable, Iterable

from support.holds import (  # noqa: F401 (alive, cmdline, state: for the tests)
    RunEnded,
    alive,
    cmdline,
    descendants,
    held,
    pending_signals,
    state,
    wait_until,
)


def pool_workers(pid: int) -> list[int]:
    """Return a driver's multiprocessing worker processes (``spawn_main`` in their argv)."""
    return sorted(p for p in descendants(pid) if b"spawn_main" in cmdline(p))


def ray_workers(pid: int, busy: bool = False) -> list[int]:
    """
    Return the Ray worker processes under ``pid`` (a private instance's driver, ``ray start``).

    Ray titles them ``ray::IDLE`` or ``ray::<task>`` (``ray::execute_task`` while executing a
    run); ``busy``: only those executing a task. Ray's own agents and servers are left out.
    """
    out = []
    for p in descendants(pid):
        title = cmdline(p).split(b"\0")[0]
        if title.startswith(b"ray::") and not title.endswith(b"Agent"):
            if not busy or title != b"ray::IDLE":
                out.append(p)
    return sorted(out)


def unplaced_runs(out: Path) -> int:
    """
    Count the runs of the study in ``out`` whose bag is not at its final place yet.

    A worker moves a finished run's bag there itself (one rename) before it reports the run: with
    the workers held this count cannot fall, and the study cannot finish while it is above 0.
    """
    runs = json.loads((out / "manifest.json").read_text())["runs"]
    return sum(not (out / r["bag"]).exists() for r in runs if r.get("bag"))


def committed_generation(work: Path) -> int:
    """Return the last generation a DLES run in ``work`` committed (-1: none yet)."""
    try:
        return int(json.loads((work / "committed.json").read_text())["generation"])
    except (OSError, ValueError, KeyError):
        return -1


@contextlib.contextmanager
def study_held(workers: Callable[[], Iterable[int]], pending: Callable[[], int],
               what: str = "the study"):
    """
    Hold the processes ``workers()`` lists (SIGSTOP) for the block, then continue them (SIGCONT).

    They are listed again once stopped and newcomers (a worker Ray just started) held too, until
    none comes. ``pending()``, read then, counts the work they still have to do (runs or
    generations); it must be positive, else :class:`~holds.RunEnded`. Yields (held pids, count).
    The workers are continued whatever happens in the block.
    """
    with contextlib.ExitStack() as stack:
        stopped: list[int] = []
        todo = sorted(set(workers()))
        assert todo, f"no worker process of {what} to hold"
        while todo:
            stopped += stack.enter_context(held(todo))
            todo = sorted(set(workers()) - set(stopped))
        left = pending()
        if left <= 0:
            raise RunEnded(f"{what} had nothing left to do when held: the moment came too late")
        yield stopped, left


def interrupt_held(
    proc: subprocess.Popen,
    workers_of: Callable[[int], Iterable[int]],
    pending: Callable[[], int],
    reacted: Callable[[list[int]], bool],
    group: bool = False,
    timeout: float = 30.0,
) -> int:
    """
    SIGINT the driver ``proc`` (its process group with ``group``, as Ctrl-C) mid-study.

    With its workers (``workers_of(proc.pid)``, e.g. :func:`pool_workers`) held and ``pending()``
    > 0 (:func:`study_held`); they are continued once ``reacted(held pids)`` tells the interrupt
    has been acted on, or the driver ended (at most ``timeout`` s later; an assertion error if
    neither). Returns ``pending()`` at the interrupt.
    """
    with study_held(lambda: workers_of(proc.pid), pending) as (stopped, left):
        assert proc.poll() is None, f"the driver ended (exit {proc.returncode}) before the SIGINT"
        (os.killpg if group else os.kill)(proc.pid, signal.SIGINT)
        ok = wait_until(lambda: reacted(stopped) or proc.poll() is not None, timeout)
    assert ok, f"no reaction to the SIGINT in {timeout} s with the workers held (driver: running)"
    return left


def terminated(stopped: list[int]) -> bool:
    """Tell whether every held worker was sent SIGTERM (an interrupted close), or ended."""
    return all(signal.SIGTERM in pending_signals(p) or not alive(p) for p in stopped)


def interrupted(stopped: list[int]) -> bool:
    """Tell whether every held worker has the SIGINT pending (it stops its job on continuing)."""
    return all(signal.SIGINT in pending_signals(p) or not alive(p) for p in stopped)
