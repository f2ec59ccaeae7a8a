"""
Callbacks under the robot process's lock (issue 12: ticks answered on the lock-step's thread).

While another thread holds the lock, no subscription or timer callback of a LockedCallbacks node
runs; without a lock they run as usual.
"""

from __future__ import annotations

import threading
import time

import pytest
from support.node_waits import PATIENCE, WatchedLock, matched, wait_for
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


@pytest.mark.moment
def test_no_callback_runs_while_the_lock_is_held(ros_context):
    node = _Locked("locked_cb", context=ros_context)
    node.callback_lock = lock = WatchedLock()
    got, ticks = [], []
    sub = node.create_subscription(UInt32, "/test_locked/x", lambda m: got.append(m.data), 10)
    node.create_timer(0.02, lambda: ticks.append(1))
    pub = node.create_publisher(UInt32, "/test_locked/x", 10)
    close = _spin_in_thread(node)
    try:
        matched(pub, sub)
        with node.callback_lock:
            n_ticks, waited = len(ticks), lock.waited
            pub.publish(UInt32(data=7))
            # not a time: the executor has come to a callback and waits for the lock
            wait_for(lambda: lock.waited > waited, what="a callback waiting for the lock")
            assert got == [] and len(ticks) == n_ticks  # all waiting for the lock
        wait_for(lambda: got, what="the message, once the lock is released")
        assert got == [7]
        wait_for(lambda: len(ticks) > n_ticks, what="a timer tick, once the lock is released")
    finally:
        close()
        node.destroy_node()


def test_without_a_lock_callbacks_run_as_usual(ros_context):
    node = _Locked("unlocked_cb", context=ros_context)
    ticks = []
    node.create_timer(0.02, lambda: ticks.append(1))
    close = _spin_in_thread(node)
    try:
        deadline = time.monotonic() + PATIENCE
        while len(ticks) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(ticks) >= 3
    finally:
        close()
        node.destroy_node()
