"""
A process holding ``lifeline.stop_deadline`` exits soon after a stop signal, however it hangs.

Its main thread deadlocks on a lock after the signal flag is set (as rclpy's teardown can hang
inside its C++ layer), so only the watchdog can end it: within the grace period, exit 0, every
thread's stack on stderr. Without the deadline the same process stays alive.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import pytest

CHILD = textwrap.dedent("""
    import signal, sys, threading
    from thymio_adapt.ros.lifeline import stop_deadline
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    if sys.argv[1] == "deadline":
        stop_deadline(1.0)
    held = threading.Lock()
    held.acquire()
    print("ready", flush=True)
    held.acquire()  # the deadlock: never released
""")


def _start(mode: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, mode], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    return proc


def test_a_hung_process_exits_within_the_grace_period_and_shows_where_it_hung():
    proc = _start("deadline")
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    waited = time.monotonic() - t0
    assert proc.returncode == 0
    assert 0.9 <= waited < 10.0
    assert "still running 1 s after the stop signal" in err
    assert "held.acquire()" in err or 'File "<string>"' in err  # the main thread's stack


def test_without_the_deadline_the_same_process_stays_alive():
    proc = _start("none")
    proc.send_signal(signal.SIGINT)
    with pytest.raises(subprocess.TimeoutExpired):
        proc.wait(timeout=3)
    proc.kill()
    proc.wait()
