"""
The shared-memory lock-step (issue 12, graph speed): block, pipes and waiter threads.

In one process, both ends: what the arena writes is what the robot reads, the arena hears of a
tick only when every live robot answered it, and the layout is checked.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from support.node_waits import PATIENCE

from thymio_adapt.ros.lockstep_shm import ArenaSide, RobotSide, create


def _wait(event: threading.Event, timeout: float = PATIENCE) -> bool:
    """Wait for what a waiter thread reports (generous: it returns as soon as it is set)."""
    return event.wait(timeout)


@pytest.fixture
def ends(tmp_path):
    n, k = 3, 7
    create(tmp_path, n, k)
    done = threading.Event()
    ticks = [threading.Event() for _ in range(n)]
    arena = ArenaSide(tmp_path, n, k, done.set)
    robots = [RobotSide(tmp_path, i, k, ticks[i].set) for i in range(n)]
    try:
        yield arena, robots, done, ticks
    finally:
        for r in robots:
            r.close()
        arena.close()


def test_a_tick_reaches_every_robot_with_its_own_row(ends):
    arena, robots, _, ticks = ends
    readings = np.arange(21, dtype=float).reshape(3, 7) * 10.0
    arena.publish(4, 12, 500, readings, 9)
    for i, r in enumerate(robots):
        assert _wait(ticks[i])
        assert r.read() == (12, 500, 4, readings[i].tolist(), 9)


def test_the_arena_hears_once_every_live_robot_answered(ends):
    arena, robots, done, ticks = ends
    assert arena.ready() == [False] * 3
    robots[1].set_ready()
    assert arena.ready() == [False, True, False]
    arena.publish(0, 0, 0, np.zeros((3, 7)))
    assert not done.is_set()  # nobody answered tick 0 yet (answers start at tick -1)
    robots[0].answer(0, 1.5, -2.5, 3)
    robots[1].answer(0, 3.0, 4.0)
    assert not _wait(done, 0.3)  # robot 2 is still missing
    assert arena.answer(0) == (0, 1.5, -2.5, 3)
    robots[2].answer(1, 0.0, 0.0)  # an answer for another tick does not count
    assert not _wait(done, 0.3)
    robots[2].answer(0, 5.0, 6.0, 2**40)
    assert _wait(done)
    assert [arena.answer(i) for i in range(3)] == [
        (0, 1.5, -2.5, 3),
        (0, 3.0, 4.0, 0),
        (0, 5.0, 6.0, 2**40),
    ]


def test_a_robot_declared_lost_is_not_awaited(ends):
    arena, robots, done, _ = ends
    arena.publish(7, 0, 0, np.zeros((3, 7)))
    arena.alive[1] = False
    robots[0].answer(7, 1.0, 1.0)
    robots[2].answer(7, 1.0, 1.0)
    assert _wait(done)


def test_a_completed_tick_is_reported_once_unless_renotified(ends):
    arena, robots, done, _ = ends
    arena.publish(2, 0, 0, np.zeros((3, 7)))
    for r in robots:
        r.answer(2, 0.0, 0.0)
    assert _wait(done)
    done.clear()
    robots[0].answer(2, 0.0, 0.0)  # a repeated answer
    assert not _wait(done, 0.3)
    arena.renotify()
    arena.publish(2, 0, 0, np.zeros((3, 7)))  # the same tick re-sent
    robots[0].answer(2, 0.0, 0.0)
    assert _wait(done)


def test_a_block_of_another_layout_is_refused(tmp_path):
    create(tmp_path, 2, 7)
    with pytest.raises(ValueError, match="need"):
        ArenaSide(tmp_path, 3, 7, lambda: None)
    with pytest.raises(ValueError, match="outside"):
        RobotSide(tmp_path, 2, 7, lambda: None)


def test_closing_stops_the_waiter_threads(tmp_path):
    create(tmp_path, 1, 7)
    arena = ArenaSide(tmp_path, 1, 7, lambda: None)
    robot = RobotSide(tmp_path, 0, 7, lambda: None)
    threads = [arena._thread, robot._thread]
    assert all(t.is_alive() and t.daemon for t in threads)
    robot.close()
    arena.close()
    deadline = time.monotonic() + PATIENCE
    while any(t.is_alive() for t in threads) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not any(t.is_alive() for t in threads)
    robot.answer(0, 1.0, 1.0)  # after close: ignored, no error


def test_the_launcher_removes_folders_of_dead_launchers_and_its_own(tmp_path, monkeypatch):
    import os
    import subprocess
    import sys
    import tempfile

    from conftest import small_config
    from thymio_adapt.ros import launcher
    from thymio_adapt.ros.launcher import LOCKSTEP_PREFIX, Graph

    base = tmp_path / "ram"
    base.mkdir()
    monkeypatch.setattr(tempfile, "gettempdir", lambda: str(base))
    monkeypatch.setattr(launcher.os, "access", lambda *a: False)  # not /dev/shm: base instead
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale = base / f"{LOCKSTEP_PREFIX}{dead}-abc"
    alive = base / f"{LOCKSTEP_PREFIX}{os.getppid()}-def"
    stale.mkdir()
    alive.mkdir()
    graph = Graph(small_config(robots=2), tmp_path / "out", {})
    made = graph._make_lockstep_dir()
    assert not stale.exists() and alive.exists()
    assert made.parent == base and made.name.startswith(f"{LOCKSTEP_PREFIX}{os.getpid()}-")
    assert sorted(p.name for p in made.iterdir()) == [
        "block", "tick_0", "tick_1", "wheels_0", "wheels_1"]
    graph.remove_lockstep_dir()
    assert not made.exists()
