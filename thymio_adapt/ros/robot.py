"""
One robot's HAL, engine and social-learning nodes in one process (as on a robot's Raspberry Pi).

``ros2 run thymio_adapt robot --ros-args -r __ns:=/thymio_0 -p robot_index:=0 --params-file ...``
"""

from __future__ import annotations

import sys
import threading

from thymio_adapt.ros.executors import ignore_signals, stop_on_signals


def main(args=None) -> int:
    """
    Build the three nodes and spin until the run ends, the robot is lost, or SIGINT/SIGTERM.

    Signals only set a flag, from before the nodes are imported (a Ctrl-C during start-up, a
    second one from ``ros2 launch``, or one during shutdown leaves no traceback); exit 0 on a
    signal, 2 on a bad configuration or a lost robot. The process exits at most
    :data:`~.lifeline.STOP_GRACE` seconds after the first signal, however its teardown goes.
    """
    stop = stop_on_signals()

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from thymio_adapt.config import ConfigError
    from thymio_adapt.ros.engine_node import EngineNode
    from thymio_adapt.ros.executors import freeze_startup_heap, make_executor, spin, spin_in_thread
    from thymio_adapt.ros.hal_node import HalNode
    from thymio_adapt.ros.lifeline import exit_deadline, hold_lifeline, stop_deadline
    from thymio_adapt.ros.social_node import SocialNode
    from thymio_adapt.ros.topics import clocks_from_ticks

    hold_lifeline()
    stop_deadline()  # rclpy's teardown can hang: the process exits anyway, stacks printed
    sys.setswitchinterval(
        0.0005
    )  # the control thread gets the GIL back quickly from the social one
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    try:
        for cls in (HalNode, EngineNode, SocialNode):
            nodes.append(cls())
    except (ConfigError, Exception) as exc:  # a clear message, no hang
        print(f"robot: {exc}", file=sys.stderr)
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
        return 2 if isinstance(exc, ConfigError) else 1
    hal, engine, social = nodes
    # one lock for the HAL's and engine's callbacks and the shared-memory lock-step's ticks,
    # which are answered on their own thread (callback_lock, lockstep_shm)
    hal.callback_lock = engine.callback_lock = threading.RLock()
    if hal.backend == "sim":
        engine.attach_local(hal)
        # broadcasts sent and taken in on the control thread, behind the delivery barrier
        engine.attach_social(social)
        hal.impl.on_time = clocks_from_ticks(nodes)  # sim time from the ticks, not /clock
    executor = make_executor(hal, engine)
    if hal.backend == "sim":
        hal.impl.ready()  # the shared-memory lock-step may start (once everything is built)
    # swarm traffic on an executor thread of its own: a flood must not queue ahead of the control
    stop_social = spin_in_thread(make_executor(social), name="social")
    freeze_startup_heap()
    try:
        spin(executor, until=lambda: bool(stop) or hal.failure is not None)
    except ExternalShutdownException:
        pass
    finally:
        ignore_signals()
        nodes[0].shutdown()  # motors to zero first, whatever happens next
        stop_social()
        # rclpy's and Fast DDS's teardown can deadlock holding the GIL: bounded natively
        exit_deadline(code=2 if hal.failure is not None else 0)
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
        ignore_signals()
    if hal.failure is not None:
        print(f"robot: {hal.failure}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
