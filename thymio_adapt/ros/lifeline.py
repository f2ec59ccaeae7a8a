"""
A child of the swarm launcher dies with it: parent-death signal plus a watchdog thread.

The launcher starts every node process with ``THYMIO_ADAPT_PARENT_PID`` set to its own pid.
:func:`hold_lifeline`, called first thing in a node's ``main``, asks the kernel for SIGTERM when
the parent dies (``prctl(PR_SET_PDEATHSIG)``; that covers SIGKILL of the launcher too) and
starts a daemon thread that notices a changed parent anyway (SIGTERM once, ``os._exit`` after a
grace period if the process is still alive, e.g. stuck in a callback). SIGTERM makes the nodes
stop cleanly: the HAL zeroes the motors, the supervisor closes its bag. :func:`stop_deadline`
bounds the time from a stop signal to the exit, and :func:`exit_deadline` the time a teardown
may take, with watchdogs that need no GIL (rclpy's destructors can deadlock while holding it).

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
    if not exit_deadline(GRACE, 143):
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
#: s between faulthandler's stack dump and the exit, for the dump to reach the pipe
_DUMP_LEAD = 0.25

_SIGEV_THREAD = 2
_CLOCK_MONOTONIC = 1
_armed: list = []  # the native timer, kept alive (and armed once) for the process's life
_arming = threading.RLock()


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [("it_interval", _Timespec), ("it_value", _Timespec)]


class _Sigevent(ctypes.Structure):
    """glibc's ``struct sigevent`` (64 bytes) with the ``SIGEV_THREAD`` member of its union."""

    _fields_ = [("sigev_value", ctypes.c_long), ("sigev_signo", ctypes.c_int),
                ("sigev_notify", ctypes.c_int), ("function", ctypes.c_void_p),
                ("attribute", ctypes.c_void_p), ("_pad", ctypes.c_int * 8)]


def _native_exit_timer(seconds: float, code: int) -> bool:
    """
    Call libc's ``_exit(code)`` after ``seconds`` from a thread libc starts, without the GIL.

    A POSIX timer with ``SIGEV_THREAD`` whose notify function is ``_exit`` itself and whose value
    is the exit code: nothing of it runs Python, so a main thread stuck in C code while holding
    the GIL (Fast DDS's participant teardown racing a peer's departure does this) cannot keep it
    from firing. Linux only; returns False where it cannot be armed.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        event = _Sigevent(sigev_value=int(code), sigev_notify=_SIGEV_THREAD,
                          function=ctypes.cast(libc._exit, ctypes.c_void_p).value)
        timer = ctypes.c_void_p()
        if libc.timer_create(_CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)) != 0:
            return False
        whole = int(seconds)
        spec = _Itimerspec(it_value=_Timespec(whole, int((seconds - whole) * 1e9)))
        if libc.timer_settime(timer, 0, ctypes.byref(spec), None) != 0:
            return False
    except (OSError, AttributeError):
        return False
    _armed.append((timer, event))
    return True


def exit_deadline(grace: float = STOP_GRACE, code: int = 0) -> bool:
    """
    End this process with ``code`` at most ``grace`` seconds from now, however its teardown goes.

    For the teardown after a node's own work is done (motors zeroed, bag closed): rclpy's and the
    middleware's destructors can deadlock, and they hold the GIL while they do, so no Python
    thread could end the process. Two native watchdogs can: faulthandler prints every thread's
    stack at ``grace`` (under a "Timeout" header: where it hung), and a POSIX timer calls
    ``_exit(code)`` just after. The first call arms them; later calls return True and change
    nothing. Returns False when no native timer could be armed.
    """
    with _arming:  # re-entrant: a signal handler may arm while the main thread is arming
        if _armed:
            return True
        if not _native_exit_timer(grace + _DUMP_LEAD, code):
            return False
        import faulthandler

        try:
            faulthandler.dump_traceback_later(grace, exit=False, file=sys.stderr)
        except (ValueError, OSError, AttributeError):  # no usable stderr: the exit still comes
            pass
        return True


def _stop_watch(read_fd: int, grace: float) -> None:
    os.read(read_fd, 1)  # the first stop signal (written by the C-level handler)
    exit_deadline(grace)


def stop_deadline(grace: float = STOP_GRACE) -> bool:
    """
    Make this process exit (0) at most ``grace`` seconds after its first SIGINT/SIGTERM.

    The first signal arms :func:`exit_deadline`, so a process asked to stop exits even when its
    main thread then hangs in C code (printing every thread's stack first). It is armed from the
    Python handlers already installed for the two signals (wrapped: they still run), before the
    main thread can go on to hang, and from a thread woken through ``signal.set_wakeup_fd``, for
    a main thread that is inside a C call when the signal comes. Call it from the main thread
    after those handlers are installed; returns False when it cannot (not the main thread).
    """
    if threading.current_thread() is not threading.main_thread():
        return False
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous = signal.getsignal(sig)
        if callable(previous):
            signal.signal(sig, _arming_handler(previous, grace))
    r, w = os.pipe()
    os.set_blocking(w, False)
    signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    threading.Thread(target=_stop_watch, args=(r, grace), name="stop-deadline",
                     daemon=True).start()
    return True


def _arming_handler(previous, grace: float):
    def handler(signum, frame):
        exit_deadline(grace)
        previous(signum, frame)

    return handler


def main() -> None:
    """
    ``python -m thymio_adapt.ros.lifeline MODULE ARGS...``.

    Hold the lifeline, then run MODULE as ``__main__`` with ARGS (how the launcher starts every
    node process). A SIGINT that reaches the node before it handles signals itself (sent to it
    directly while it still imports; the launcher stops its nodes with SIGTERM) ends it with one
    line and exit code 130, not a traceback.
    """
    import runpy

    if len(sys.argv) < 2:
        print("usage: python -m thymio_adapt.ros.lifeline MODULE [ARGS...]", file=sys.stderr)
        raise SystemExit(2)
    module = sys.argv[1]
    hold_lifeline()
    sys.argv = [module, *sys.argv[2:]]
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except KeyboardInterrupt:
        print(f"{module}: interrupted before it could stop by itself", file=sys.stderr)
        raise SystemExit(130) from None


if __name__ == "__main__":
    main()
