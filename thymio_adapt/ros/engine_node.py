"""
Adaptation-engine node: one robot's :class:`~thymio_adapt.adapt.agent.RobotAgent` on ROS topics.

Each ``proximity/raw`` tick is one controller step of the agent's current evaluation; the answer
goes out on ``wheel_targets`` for the same tick. At the end of an evaluation the agent applies
the evaluation-boundary rule (the same code the batch runner drives), and the node publishes the
``fitness`` record and hands the broadcasts to the social-learning node (``social/outbox/*``).
Broadcasts of other robots arrive already filtered (``social/inbox/*``) and wait in the agent's
inbox; the social node's reject count (``social/rejected``) is the count the records carry.

The robot stays idle (zero wheels) until the supervisor's start command, and after its budget.

The delivery barrier (a simulated robot's process, :meth:`EngineNode.attach_social`): the engine
calls its social node directly, on its own thread. It sends its broadcasts before it answers the
tick they end, and each answer carries its count of broadcasts sent; the arena sums the counts
into the next tick. Before an evaluation boundary takes in the inbox, the engine reads the swarm
topics until it has heard at least that many messages -- so every broadcast of an earlier instant
is in, whatever the load and the scheduling, and the run is the batch runner's. It waits at most
``delivery_timeout`` wall seconds (a broadcast lost with a killed robot, a reader that was not yet
matched), warns, and goes on counting that broadcast as lost. Before its first step it waits until
every robot's swarm readers are seen. Separate HAL, engine and social processes have no barrier:
the broadcasts go through the ``social/outbox`` and ``social/inbox`` topics and are taken in at the
first boundary after they arrive, as on robots on a network.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from rcl_interfaces.msg import FloatingPointRange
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
        self.inbox_subs = [
            self.create_subscription(
                Genome,
                topics.INBOX_GENOME,
                lambda m: self._accept(genome_from_ros(m)),
                topics.RECORD_QOS,
            ),
            self.create_subscription(
                Memome,
                topics.INBOX_MEMOME,
                lambda m: self._accept(memome_from_ros(m)),
                topics.RECORD_QOS,
            ),
        ]
        #: the inbox holds at most this many broadcasts (the oldest dropped, counted)
        self.inbox_limit = 50 * self.cfg.robots
        self.inbox_dropped = 0
        self.rejected_sub = self.create_subscription(
            UInt32, topics.REJECTED, self._on_rejected, topics.RECORD_QOS
        )
        self.delivery_timeout = float(
            declare(
                self,
                "delivery_timeout",
                2.0,
                "wall seconds a simulated robot waits at an evaluation boundary for the swarm's "
                "broadcasts of earlier instants (robot processes only; 0: do not wait; keep it "
                "below the arena's tick_timeout, or the waiting robot is declared lost)",
                floating_point_range=[FloatingPointRange(from_value=0.0, to_value=600.0)],
            )
        )
        self.social = None  # the social node when composed (attach_social)
        self.sent = 0  # broadcasts sent through a composed social node
        self.lost_broadcasts = 0  # broadcasts the barrier gave up waiting for
        self._swarm_sent = None
        self.control = RunControl(self, on_start=self._on_start)  # only with the run's id
        self._raw = np.zeros((1, self.n_sensors))
        self._cmd = WheelTargets()
        self._stepped = False
        self._swarm_seen = False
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
            if self._swarm_sent is not None and not self._swarm_seen:
                self._wait_for_swarm()
                self._swarm_seen = True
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

    def attach_social(self, social, hal) -> None:
        """
        Composed with its social node and a sim HAL in one process: the delivery barrier.

        Broadcasts go out through ``social.send_now`` and come in through ``social.drain`` on this
        node's thread, straight into the inbox (see the module docstring); the inbox and rejects
        topics are no longer read.
        """
        for sub in (*self.inbox_subs, self.rejected_sub):
            self.destroy_subscription(sub)
        self.social = social
        social.attach_engine(self._accept)
        hal.impl.sent_count = lambda: self.sent
        self._swarm_sent = lambda: hal.impl.swarm_broadcasts
        self.agent.before_take_in = self._delivery_barrier

    def _delivery_barrier(self) -> None:
        """Read the swarm until every broadcast the arena counted before this tick is heard."""
        social = self.social
        social.drain()
        want = self._swarm_sent() - self.lost_broadcasts
        if social.heard < want:
            deadline = time.monotonic() + self.delivery_timeout
            while social.heard < want and time.monotonic() < deadline:
                time.sleep(0.0002)
                social.drain()
            if social.heard < want:
                missing = want - social.heard
                self.lost_broadcasts += missing
                self.get_logger().warning(
                    f"{missing} swarm broadcast(s) not heard within {self.delivery_timeout:g} s "
                    f"({self.lost_broadcasts} so far): taken as lost; this run may differ from "
                    "another with the same seed"
                )
        self.agent.remote_rejected = social.rejected_total

    def _wait_for_swarm(self) -> None:
        """Before the first step: wait until every robot's swarm readers are seen (or time out)."""
        roster = self.social.filter.roster
        if not roster:
            return
        wanted = {f"/{name}" for name in roster | {self.robot}}
        deadline = time.monotonic() + max(self.delivery_timeout, 1.0)
        while time.monotonic() < deadline:
            seen = [
                {i.node_namespace for i in self.get_subscriptions_info_by_topic(topic)}
                for topic in (topics.GENOME, topics.MEMOME)
            ]
            if all(wanted <= s for s in seen):
                return
            time.sleep(0.01)
        self.get_logger().warning("not every robot's swarm readers were seen: starting anyway")

    def _publish(self, outcome) -> None:
        if (
            outcome.record is not None
        ):  # None: an individual's first evaluation outside its lifetime
            self.fitness_pub.publish(to_ros(outcome.record))
        social = self.social
        for b in outcome.broadcasts:
            msg = to_ros(b)
            if social is not None:
                social.send_now(b, msg)
                self.sent += 1
            else:
                (self.out_genome if isinstance(b, GenomeBroadcast) else self.out_memome).publish(
                    msg
                )
        if self.agent.done:
            self.get_logger().info(f"{self.robot}: all {self.cfg.evaluations} evaluations done")


def main(args=None) -> int:
    return run_node("engine", EngineNode, args)


if __name__ == "__main__":
    sys.exit(main())
