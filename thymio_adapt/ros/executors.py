"""The executor all nodes spin on: rclpy's C++ EventsExecutor where present (several times
faster per callback than the Python SingleThreadedExecutor), else the SingleThreadedExecutor.
Set ``THYMIO_ADAPT_EXECUTOR=single`` to force the latter."""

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


def spin(executor, until=lambda: False) -> None:
    """Spin until shutdown (or ``until()``): a ``spin_once`` loop, since this EventsExecutor's
    own ``spin()`` delivers nothing from other processes."""
    import rclpy

    while rclpy.ok() and not until():
        executor.spin_once(timeout_sec=0.25)


def run_node(name: str, factory, args=None, until=None, on_exit=None) -> int:
    """``main()`` of a node: init, build (a bad configuration exits 2 with its message), spin
    until shutdown or ``until(node)``, then ``on_exit(node)`` and a clean shutdown."""
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from ..config import ConfigError

    rclpy.init(args=args)
    try:
        node = factory()
    except ConfigError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        spin(make_executor(node), until=(lambda: until(node)) if until else (lambda: False))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if on_exit is not None:
            on_exit(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
