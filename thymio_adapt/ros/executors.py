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
