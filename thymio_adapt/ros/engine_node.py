"""
Adaptation-engine node: one robot's :class:`~thymio_adapt.adapt.agent.RobotAgent` on ROS topics.

Each ``proximity/raw`` tick is one controller step of the agent's current evaluation; the answer
goes out on ``wheel_targets`` for the same tick. At the end of an evaluation the agent applies
the evaluation-boundary rule (the same code the batch runner drives), and the node publishes the
``fitness`` record and hands the broadcasts to the social-learning node (``social/outbox/*``).
Broadcasts of other robots arrive already filtered (``social/inbox/*``) and wait in the agent's
inbox; the social node's reject count (``social/rejected``) is the count the records carry.

The robot stays idle (zero wheels) until the supervisor's start command, and after its budget.
"""

from __future__ import annotations

import sys

import numpy as np
from rclpy.node import Node
from std_msgs.msg import UInt32
from thymio_adapt_msgs.msg import FitnessRecord as FitnessMsg
from thymio_adapt_msgs.msg import Genome, Memome, Proximity, WheelTargets

from ..names import robot_name
from ..records import GenomeBroadcast
from ..running.agents import make_agent
from . import topics
from .callback_lock import LockedCallbacks
from .control import RunControl
from .convert import genome_from_ros, memome_from_ros, to_ros
from .executors import run_node
from .params import LiveConfig, config_from_node, declare, declare_config


class EngineNode(LockedCallbacks, Node):
    def __init__(self, **kwargs):
        super().__init__("engine", **kwargs)
        declare_config(self, live=True)  # LIVE fields writable: LiveConfig below
        self.index = int(
            declare(
                self,
                "robot_index",
                0,
                "index of this robot in the swarm (seeds its random stream)",
            )
        )
        self.robot = declare(
            self, "robot_name", "", "robot name (default: thymio_<robot_index>)"
        ) or robot_name(self.index)
        self.wait_for_start = bool(
            declare(self, "wait_for_start", True, "stay idle until the supervisor's start command")
        )
        self.cfg = config_from_node(self)
        # the social node filters what the swarm sends; this agent takes only what it passed
        self.agent = make_agent(
            self.cfg, self.index, self.robot, with_filter=False, with_cycle=True
        )
        self.engine = self.agent.engine
        self.n_sensors = self.cfg.robot_model().n_sensors
        self.T = self.cfg.timing.control_period
        self.started = not self.wait_for_start
        self.wheels = self.create_publisher(WheelTargets, topics.WHEEL_TARGETS, topics.CONTROL_QOS)
        self.fitness_pub = self.create_publisher(FitnessMsg, topics.FITNESS, topics.FITNESS_QOS)
        self.out_genome = self.create_publisher(Genome, topics.OUTBOX_GENOME, topics.RECORD_QOS)
        self.out_memome = self.create_publisher(Memome, topics.OUTBOX_MEMOME, topics.RECORD_QOS)
        self.prox_sub = self.create_subscription(
            Proximity, topics.PROXIMITY_RAW, self._on_proximity, topics.CONTROL_QOS
        )
        self.send_wheels = self.wheels.publish
        self.create_subscription(
            Genome,
            topics.INBOX_GENOME,
            lambda m: self._accept(genome_from_ros(m)),
            topics.RECORD_QOS,
        )
        self.create_subscription(
            Memome,
            topics.INBOX_MEMOME,
            lambda m: self._accept(memome_from_ros(m)),
            topics.RECORD_QOS,
        )
        #: the inbox holds at most this many broadcasts (the oldest dropped, counted)
        self.inbox_limit = 50 * self.cfg.robots
        self.inbox_dropped = 0
        self.create_subscription(UInt32, topics.REJECTED, self._on_rejected, topics.RECORD_QOS)
        self.control = RunControl(self, on_start=self._on_start)  # only with the run's id
        self._raw = np.zeros((1, self.n_sensors))
        self._cmd = WheelTargets()
        self._stepped = False
        self.live = LiveConfig(self, self.cfg, self._apply_live)
        self.get_logger().info(f"{self.robot}: engine ready, {self.cfg.evaluations} evaluations")

    def _apply_live(self, cfg) -> None:
        """
        Apply a validated ``ros2 param set`` of a LIVE field.

        The engine reads these sections at evaluation boundaries only, so they act from the next
        evaluation on.
        """
        parts = self.engine.parts
        parts.learning = cfg.learning
        if hasattr(parts.learner, "cfg"):
            parts.learner.cfg = cfg.learning
        parts.social.cfg = cfg.social
        self.cfg = cfg

    def _accept(self, record) -> None:
        """
        Put a broadcast the social node passed into the bounded inbox.

        Oldest dropped, counted.
        """
        inbox = self.agent.inbox
        if len(inbox) >= self.inbox_limit:
            del inbox[0]
            self.inbox_dropped += 1
            self.get_logger().warning(
                f"inbox full ({self.inbox_limit}): oldest broadcast dropped "
                f"({self.inbox_dropped} so far)",
                throttle_duration_sec=2.0,
            )
        self.agent.accept(record)

    def _on_start(self, _msg) -> None:
        self.started = True

    def _on_rejected(self, msg: UInt32) -> None:
        self.agent.remote_rejected = int(msg.data)

    def _on_proximity(self, msg: Proximity) -> None:
        cmd = self._cmd
        if msg.tick == cmd.tick and self._stepped:  # a repeated tick: answer again, do not step
            self.send_wheels(cmd)
            return
        self._stepped = True
        cmd.stamp, cmd.tick = msg.stamp, msg.tick
        cmd.left = cmd.right = 0.0
        if self.started and not self.agent.done and len(msg.values) == self.n_sensors:
            self._raw[0] = msg.values
            motors, outcome = self.agent.step(self._raw, (msg.tick + 1) * self.T)
            cmd.left, cmd.right = float(motors[0, 0]), float(motors[0, 1])
            if outcome is not None:
                self._publish(outcome)
        self.send_wheels(cmd)

    def attach_local(self, hal) -> None:
        """
        Composed with its HAL in one process.

        Take ``proximity/raw`` and answer with wheel targets by direct calls instead of through DDS
        (what rclcpp's intra-process communication does); the HAL still publishes its sensor topics
        for other tools.
        """
        self.destroy_subscription(self.prox_sub)
        hal.local_controller = self._on_proximity
        self.send_wheels = hal.on_wheel_targets

    def _publish(self, outcome) -> None:
        if (
            outcome.record is not None
        ):  # None: an individual's first evaluation outside its lifetime
            self.fitness_pub.publish(to_ros(outcome.record))
        for b in outcome.broadcasts:
            (self.out_genome if isinstance(b, GenomeBroadcast) else self.out_memome).publish(
                to_ros(b)
            )
        if self.agent.done:
            self.get_logger().info(f"{self.robot}: all {self.cfg.evaluations} evaluations done")


def main(args=None) -> int:
    return run_node("engine", EngineNode, args)


if __name__ == "__main__":
    sys.exit(main())
