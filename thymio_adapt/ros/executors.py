"""
The executor all nodes spin on.

Rclpy's C++ EventsExecutor where present (several times faster per callback than the Python
SingleThreadedExecutor), else the SingleThreadedExecutor. Set ``THYMIO_ADAPT_EXECUTOR=single`` to
force the latter.
"""

from __future__ import annotations

import os

from rclpy.executors import SingleThreadedExecutor


def make_executor(*nodes):
    executor = None
    if os.environ.get("THYMIO_ADAPT_EXECUTOR", "events") == "events":
        try:
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor()
        except ImportError:
            executor = None
    if executor is None:
        executor = SingleThreadedExecutor()
    for n in nodes:
        executor.add_node(n)
    return executor


def freeze_startup_heap() -> None:
    """
    Move everything built so far out of the cyclic garbage collector's sight (``gc.freeze``).

    Called once a process's nodes are built: the imports, the world and rclpy's objects are
    long-lived, yet every collection walked them; in the arena that was a tenth of its time per
    lock-step tick. Later garbage is collected as usual.
    """
    import gc

    gc.collect()
    gc.freeze()


#: unexpected callback errors survived by :func:`spin` in this process
callback_errors = 0


def spin(executor, until=lambda: False, context=None) -> None:
    """
    Spin until shutdown (or ``until()``).

    A ``spin_once`` loop, since this EventsExecutor's own ``spin()`` delivers nothing from other
    processes. An exception escaping a callback is counted and logged (throttled), never allowed to
    end the node.
    """
    import sys
    import time

    import rclpy
    from rclpy.executors import ExternalShutdownException

    global callback_errors
    last_report = 0.0
    while rclpy.ok(context=context) and not until():
        try:
            executor.spin_once(timeout_sec=0.25)
        except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
            raise
        except Exception as exc:
            if not rclpy.ok(context=context):
                break
            callback_errors += 1
            if time.monotonic() - last_report > 2.0:
                last_report = time.monotonic()
                print(
                    f"callback error #{callback_errors} survived: {type(exc).__name__}: "
                    f"{str(exc)[:300]}",
                    file=sys.stderr,
                    flush=True,
                )


def spin_in_thread(executor, name: str = "executor"):
    """
    Spin ``executor`` on a daemon thread of its own.

    E.g. the social node, apart from the lock-step control. Returns ``stop()``, which ends the
    thread (call it before destroying the executor's nodes).
    """
    import threading

    from rclpy.executors import ExternalShutdownException

    done = threading.Event()

    def run():
        try:
            spin(executor, until=done.is_set)
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    t = threading.Thread(target=run, name=name, daemon=True)
    t.start()

    def stop(timeout: float = 2.0) -> None:
        done.set()
        t.join(timeout)

    return stop


def stop_on_signals(*extra) -> list:
    """
    From now on let SIGINT, SIGTERM (and the ``extra`` signals) only append to the returned list.

    A process's spin loop ends when the list is not empty. With rclpy's own handlers a Ctrl-C
    raised KeyboardInterrupt wherever the process was (a numba compile, a callback, a destroy),
    and the second SIGINT that ``ros2 launch`` sends after the terminal's aborted it inside
    pybind11. Call it before ``rclpy.init(..., signal_handler_options=SignalHandlerOptions.NO)``.
    """
    import signal

    stop: list = []
    for sig in (signal.SIGINT, signal.SIGTERM, *extra):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    return stop


def ignore_signals() -> dict:
    """
    Ignore SIGINT and SIGTERM for the rest of the process (its teardown); return the old handlers.

    Called before a node is destroyed and again after ``rclpy.try_shutdown()``, which puts the
    default handlers back: a second Ctrl-C (``ros2 launch`` forwards one after the terminal's) then
    killed the process with -2 between its shutdown and its exit. The HAL puts the old handlers
    back once its motors are stopped.
    """
    import signal

    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):  # not the main thread
            pass
    return previous


def run_node(name: str, factory, args=None, until=None, on_exit=None) -> int:
    """
    Run ``main()`` of a node.

    Init, build (a bad configuration exits 2 with its message), spin until SIGINT/SIGTERM or
    ``until(node)``, then ``on_exit(node)`` and a clean shutdown.

    A signal only sets a flag the spin loop reads (as in the supervisor): with rclpy's handlers
    it raised KeyboardInterrupt inside whatever callback ran, which the EventsExecutor logged as
    a FATAL error at the normal end of every run.
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from thymio_adapt.config import ConfigError

    from thymio_adapt.ros.lifeline import exit_deadline, hold_lifeline

    hold_lifeline()
    stop = stop_on_signals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = factory()
    except ConfigError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except Exception as exc:  # a clear message, no traceback, no hang
        print(f"{name}: cannot start: {type(exc).__name__}: {str(exc)[:500]}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    freeze_startup_heap()
    try:
        done = (lambda: bool(stop) or until(node)) if until else (lambda: bool(stop))
        spin(make_executor(node), until=done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ignore_signals()
        if on_exit is not None:
            on_exit(node)
        exit_deadline()  # the middleware's teardown can deadlock holding the GIL
        node.destroy_node()
        rclpy.try_shutdown()
        ignore_signals()
    return 0
