"""Simulated arena node: owns the one pybullet world all simulated robots share.

Lock-step: after each tick it publishes ``/clock`` and every robot's ``sim/proximity`` (stamped
with the tick), then waits until every live robot's ``sim/wheels`` for that tick is in before
stepping the physics. Results therefore do not depend on CPU load, and the world runs as fast as
the graph answers. A robot that does not answer within ``tick_timeout`` wall seconds is declared
lost: its wheels stop and the others go on without it.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from thymio_adapt_msgs.msg import Proximity, WheelTargets

from ..config import ConfigError
from ..seeding import world_rng
from . import topics
from .convert import to_time
from .params import config_from_node, declare_config


class ArenaNode(Node):
    def __init__(self, **kwargs):
        super().__init__("arena", **kwargs)
        declare_config(self)
        self.declare_parameter("robot_prefix", "thymio_")
        self.declare_parameter("tick_timeout", 5.0)
        self.declare_parameter("resend_after", 0.5)
        self.declare_parameter("clock_every", 1)
        self.cfg = config_from_node(self)
        from ..world import make_world

        prefix = self.get_parameter("robot_prefix").value
        self.robots = [f"{prefix}{i}" for i in range(self.cfg.robots)]
        self.tick_timeout = float(self.get_parameter("tick_timeout").value)
        self.resend_after = float(self.get_parameter("resend_after").value)
        self.clock_every = max(1, int(self.get_parameter("clock_every").value))
        self.world = make_world(self.cfg.world, self.cfg.robots, self.cfg.timing.control_period,
                                world_rng(self.cfg.seed))
        self.tick = 0
        self.alive = [True] * self.cfg.robots
        self.commands: dict[int, tuple[float, float]] = {}
        self.started = False
        self.stopped = False
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, topics.CONTROL_QOS)
        self.sensor_pubs = [self.create_publisher(Proximity, topics.robot_topic(r, topics.SIM_PROXIMITY),
                                                  topics.CONTROL_QOS) for r in self.robots]
        self.wheel_subs = [
            self.create_subscription(WheelTargets, topics.robot_topic(r, topics.SIM_WHEELS),
                                     lambda msg, i=i: self._on_wheels(i, msg), topics.CONTROL_QOS)
            for i, r in enumerate(self.robots)]
        self.create_subscription(String, topics.START, self._on_start, topics.LATCHED_QOS)
        self.create_subscription(String, topics.STOP, self._on_stop, topics.LATCHED_QOS)
        self._msg = Proximity()
        self.get_logger().info(f"arena with {self.cfg.robots} robots, waiting for {topics.START}")

    # -- callbacks ---------------------------------------------------------------------------
    def _on_start(self, msg: String) -> None:
        if not self.started:
            self.get_logger().info(f"start: {msg.data}")
        self.started = True

    def _on_stop(self, msg: String) -> None:
        self.stopped = True

    def _on_wheels(self, i: int, msg: WheelTargets) -> None:
        if msg.tick == self.tick and self.alive[i]:
            left, right = float(msg.left), float(msg.right)
            if np.isfinite(left) and np.isfinite(right):
                self.commands[i] = (left, right)

    # -- lock-step loop --------------------------------------------------------------------
    def publish_tick(self, only: list[int] | None = None) -> None:
        """Sensors of the current tick to every live robot (or again to ``only``)."""
        stamp = to_time(self.world.time)
        if only is None and self.tick % self.clock_every == 0:
            self.clock_pub.publish(Clock(clock=stamp))
        raw = self.world.read_proximity()
        msg = self._msg
        msg.stamp = stamp
        msg.tick = self.tick
        for i, pub in enumerate(self.sensor_pubs):
            if self.alive[i] and (only is None or i in only):
                msg.values = raw[i].tolist()
                pub.publish(msg)

    def waiting_for(self) -> list[int]:
        return [i for i, a in enumerate(self.alive) if a and i not in self.commands]

    def advance(self) -> None:
        speeds = np.zeros((self.cfg.robots, 2))
        for i, (left, right) in self.commands.items():
            speeds[i] = (left, right)
        self.world.set_wheel_speeds(speeds)
        self.world.step()
        self.commands.clear()
        self.tick += 1

    def declare_lost(self, missing: list[int]) -> None:
        for i in missing:
            self.alive[i] = False
            self.get_logger().warning(
                f"{self.robots[i]} sent no wheel command for tick {self.tick} within {self.tick_timeout} s: "
                "declared lost, its wheels stop")

    def wait_for_matches(self, executor, timeout: float = 10.0) -> None:
        """Before the first tick, wait until every robot's HAL is connected both ways."""
        end = time.monotonic() + timeout
        while rclpy.ok() and time.monotonic() < end:
            if all(p.get_subscription_count() > 0 for p in self.sensor_pubs) and all(
                    s.get_publisher_count() > 0 for s in self.wheel_subs):
                return
            executor.spin_once(timeout_sec=0.05)

    def run(self, executor) -> None:
        while rclpy.ok() and not self.started and not self.stopped:
            executor.spin_once(timeout_sec=0.1)
        self.wait_for_matches(executor)
        self.publish_tick()
        sent = time.monotonic()
        resend = sent + self.resend_after
        while rclpy.ok() and not self.stopped and any(self.alive):
            executor.spin_once(timeout_sec=0.05)
            missing = self.waiting_for()
            if missing:
                now = time.monotonic()
                if now < sent + self.tick_timeout:
                    if now > resend:   # a message may have been lost on the way: ask again
                        self.publish_tick(only=missing)
                        resend = now + self.resend_after
                    continue
                self.declare_lost(missing)
            self.advance()
            self.publish_tick()
            sent = time.monotonic()
            resend = sent + self.resend_after
        self.get_logger().info(f"arena stopped at tick {self.tick} ({self.world.time:.1f} simulated s)")

    def destroy_node(self):
        self.world.close()
        return super().destroy_node()


def main(args=None) -> int:
    rclpy.init(args=args)
    try:
        node = ArenaNode()
    except ConfigError as exc:
        print(f"arena: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        node.run(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
