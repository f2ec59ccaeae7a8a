"""
A process holding ``lifeline.stop_deadline`` exits soon after a stop signal, however it hangs.

Its main thread deadlocks after the signal flag is set, as rclpy's teardown can hang inside Fast
DDS (``destroy_participant`` waiting on a discovery callback that waits on it): on a Python lock,
or on a C mutex while it holds the GIL, as the real deadlock does, so that no Python thread can
run. Only the watchdog can end it: within the grace period, exit 0, the main thread's stack on
stderr. ``exit_deadline`` bounds a teardown the same way with the process's own exit code.
Without a deadline the same process stays alive.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import pytest

CHILD = textwrap.dedent("""
    import ctypes, signal, sys, threading, time
    from thymio_adapt.ros.lifeline import exit_deadline, stop_deadline
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    deadline, hang = sys.argv[1], sys.argv[2]
    if deadline == "stop":
        stop_deadline(1.0)
    print("ready", flush=True)
    while not stop:
        time.sleep(0.01)
    if deadline == "teardown":
        exit_deadline(1.0, code=3)
    if hang == "lock":
        held = threading.Lock()
        held.acquire()
        held.acquire()  # never released; the GIL is free meanwhile
    else:
        mutex = ctypes.create_string_buffer(64)  # PTHREAD_MUTEX_INITIALIZER: zeros
        libc = ctypes.PyDLL(None)  # its calls keep the GIL
        libc.pthread_mutex_lock(mutex)
        libc.pthread_mutex_lock(mutex)  # never returns, and the GIL stays taken
""")


def _start(deadline: str, hang: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, deadline, hang],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    return proc


def _stop_and_wait(proc) -> tuple[float, str]:
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()  # a failed deadline leaves no process behind
        proc.communicate()
        raise
    return time.monotonic() - t0, err


@pytest.mark.parametrize("hang", ["lock", "mutex_holding_the_gil"])
def test_a_hung_process_exits_within_the_grace_period_and_shows_where_it_hung(hang):
    waited, err = _stop_and_wait(_start("stop", hang))
    assert waited < 10.0
    assert waited >= 0.9  # the deadline, not an early exit
    assert "Timeout (0:00:01)!" in err  # faulthandler's dump: no GIL needed
    assert "pthread_mutex_lock" in err or "held.acquire()" in err or 'File "<string>"' in err


def test_exit_status_is_zero_after_a_stop_signal():
    proc = _start("stop", "mutex_holding_the_gil")
    _stop_and_wait(proc)
    assert proc.returncode == 0


def test_a_teardown_deadline_ends_the_process_with_its_own_exit_code():
    proc = _start("teardown", "mutex_holding_the_gil")
    waited, err = _stop_and_wait(proc)
    assert proc.returncode == 3
    assert 0.9 <= waited < 10.0
    assert "Timeout (0:00:01)!" in err


@pytest.mark.parametrize("hang", ["lock", "mutex_holding_the_gil"])
def test_without_the_deadline_the_same_process_stays_alive(hang):
    proc = _start("none", hang)
    proc.send_signal(signal.SIGINT)
    with pytest.raises(subprocess.TimeoutExpired):
        proc.wait(timeout=3)
    proc.kill()
    proc.wait()
