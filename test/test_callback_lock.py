"""
Callbacks under the robot process's lock (issue 12: ticks answered on the lock-step's thread).

While another thread holds the lock, no subscription or timer callback of a LockedCallbacks node
runs; without a lock they run as usual.
"""

from __future__ import annotations

import threading
import time

from rclpy.node import Node
from std_msgs.msg import UInt32

from thymio_adapt.ros.callback_lock import LockedCallbacks


class _Locked(LockedCallbacks, Node):
    pass


def _spin_in_thread(node):
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    stop = threading.Event()

    def run():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    t = threading.Thread(target=run, daemon=True)
    t.start()

    def close():
        stop.set()
        t.join(2)
        executor.shutdown()

    return close


def test_no_callback_runs_while_the_lock_is_held(ros_context):
    node = _Locked("locked_cb", context=ros_context)
    node.callback_lock = threading.RLock()
    got, ticks = [], []
    node.create_subscription(UInt32, "/test_locked/x", lambda m: got.append(m.data), 10)
    node.create_timer(0.02, lambda: ticks.append(1))
    pub = node.create_publisher(UInt32, "/test_locked/x", 10)
    close = _spin_in_thread(node)
    try:
        deadline = time.monotonic() + 5
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        with node.callback_lock:
            n_ticks = len(ticks)
            pub.publish(UInt32(data=7))
            time.sleep(0.3)
            assert got == [] and len(ticks) == n_ticks  # all waiting for the lock
        deadline = time.monotonic() + 3
        while not got and time.monotonic() < deadline:
            time.sleep(0.02)
        assert got == [7] and len(ticks) > n_ticks
    finally:
        close()
        node.destroy_node()


def test_without_a_lock_callbacks_run_as_usual(ros_context):
    node = _Locked("unlocked_cb", context=ros_context)
    ticks = []
    node.create_timer(0.02, lambda: ticks.append(1))
    close = _spin_in_thread(node)
    try:
        deadline = time.monotonic() + 3
        while len(ticks) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(ticks) >= 3
    finally:
        close()
        node.destroy_node()
