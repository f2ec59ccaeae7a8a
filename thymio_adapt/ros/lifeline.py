"""
A child of the swarm launcher dies with it: parent-death signal plus a watchdog thread.

The launcher starts every node process with ``THYMIO_ADAPT_PARENT_PID`` set to its own pid.
:func:`hold_lifeline`, called first thing in a node's ``main``, asks the kernel for SIGTERM when
the parent dies (``prctl(PR_SET_PDEATHSIG)``; that covers SIGKILL of the launcher too) and
starts a daemon thread that notices a changed parent anyway (SIGTERM once, ``os._exit`` after a
grace period if the process is still alive, e.g. stuck in a callback). SIGTERM makes the nodes
stop cleanly: the HAL zeroes the motors, the supervisor closes its bag. :func:`stop_deadline`
bounds the time from a stop signal to the exit the same way.

``python -m thymio_adapt.ros.lifeline MODULE ARGS`` holds it and runs MODULE (how the launcher
starts node processes). Standard library only (no ROS); the launcher side uses :data:`PARENT_ENV`.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

PARENT_ENV = "THYMIO_ADAPT_PARENT_PID"
PR_SET_PDEATHSIG = 1
GRACE = 8.0  # s between the SIGTERM and the hard exit


def _prctl_pdeathsig(sig: int) -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _orphaned(parent: int) -> bool:
    return os.getppid() != parent


def _watch(parent: int, period: float) -> None:
    while not _orphaned(parent):
        time.sleep(period)
    print(
        f"{os.path.basename(sys.argv[0])}: the launcher (pid {parent}) is gone: stopping",
        file=sys.stderr,
        flush=True,
    )
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(GRACE)
    os._exit(143)


_held = False


def hold_lifeline(period: float = 0.5) -> bool:
    """
    Tie this process to the launcher named in the environment (no-op without it; once per process).

    Returns whether a lifeline is held.
    """
    global _held
    value = os.environ.get(PARENT_ENV)
    if _held:
        return True
    if not value:
        return False
    try:
        parent = int(value)
    except ValueError:
        return False
    _prctl_pdeathsig(signal.SIGTERM)
    if _orphaned(parent):  # the launcher died before prctl took effect
        os.kill(os.getpid(), signal.SIGTERM)
    threading.Thread(target=_watch, args=(parent, period), name="lifeline", daemon=True).start()
    _held = True
    return True


#: wall seconds from the first stop signal to the exit of a process holding :func:`stop_deadline`:
#: below the 5 s after which ``ros2 launch`` escalates a SIGINT to SIGTERM (and then SIGKILL)
STOP_GRACE = 4.0


def _stop_watch(read_fd: int, grace: float) -> None:
    os.read(read_fd, 1)  # the first stop signal (written by the C-level handler)
    time.sleep(grace)
    name = os.path.basename(sys.argv[0])
    print(
        f"{name}: still running {grace:g} s after the stop signal; the stacks below show where "
        "it hangs; exiting",
        file=sys.stderr,
        flush=True,
    )
    import faulthandler

    faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
    os._exit(0)


def stop_deadline(grace: float = STOP_GRACE) -> bool:
    """
    Make this process exit at most ``grace`` seconds after its first SIGINT/SIGTERM.

    For processes whose teardown goes through rclpy's C++ layer, which can hang (e.g. a node
    destroyed while DDS threads hold their locks): the signal is seen through
    ``signal.set_wakeup_fd``, so even a main thread stuck in C code cannot keep the process alive
    until ``ros2 launch`` kills it. A process still alive then prints every thread's stack (what
    hung) and exits 0: it was asked to stop, and its teardown is all that is left. Call it from
    the main thread after the Python signal handlers are installed; returns False when it cannot
    (not the main thread).
    """
    if threading.current_thread() is not threading.main_thread():
        return False
    r, w = os.pipe()
    os.set_blocking(w, False)
    signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    threading.Thread(target=_stop_watch, args=(r, grace), name="stop-deadline",
                     daemon=True).start()
    return True


def main() -> None:
    """
    ``python -m thymio_adapt.ros.lifeline MODULE ARGS...``.

    Hold the lifeline, then run MODULE as ``__main__`` with ARGS (how the launcher starts every
    node process).
    """
    import runpy

    if len(sys.argv) < 2:
        print("usage: python -m thymio_adapt.ros.lifeline MODULE [ARGS...]", file=sys.stderr)
        raise SystemExit(2)
    module = sys.argv[1]
    hold_lifeline()
    sys.argv = [module, *sys.argv[2:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
