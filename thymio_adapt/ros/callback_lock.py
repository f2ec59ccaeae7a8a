"""
A node whose callbacks can run under one lock shared with a thread outside its executor.

Why: the shared-memory lock-step (:mod:`.lockstep_shm`) answers a robot's tick on its waiter
thread, directly, one thread wake-up less per tick than handing it to the executor. The HAL and
engine state the tick touches is also touched by the nodes' own callbacks (broadcasts into the
inbox, start and stop, parameter changes, the HAL's watchdog), so while a lock is set
(``callback_lock``) every subscription, timer and service callback of the node -- rclpy's own
(the /clock subscription, the parameter services) included -- runs holding it, and so does the
tick. With no lock set (the default) callbacks run as they are.
"""

from __future__ import annotations

import functools


class LockedCallbacks:
    """Mixin for a :class:`rclpy.node.Node`: callbacks run under ``self.callback_lock`` if set."""

    callback_lock = None

    def _locked(self, callback):
        if callback is None:
            return None

        # functools.wraps: rclpy reads the callback's signature (message info, timer info)
        @functools.wraps(callback)
        def run(*args):
            lock = self.callback_lock
            if lock is None:
                return callback(*args)
            with lock:
                return callback(*args)

        return run

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        return super().create_subscription(
            msg_type, topic, self._locked(callback), *args, **kwargs
        )

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        return super().create_timer(timer_period_sec, self._locked(callback), *args, **kwargs)

    def create_service(self, srv_type, srv_name, callback, *args, **kwargs):
        return super().create_service(srv_type, srv_name, self._locked(callback), *args, **kwargs)


__all__ = ["LockedCallbacks"]
