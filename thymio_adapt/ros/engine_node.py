"""Adaptation-engine node: runs one robot's :class:`~thymio_adapt.engine.AdaptationEngine`.

Each ``proximity/raw`` tick is one controller step of the current evaluation; the answer goes out
on ``wheel_targets`` for the same tick. At the end of an evaluation it publishes the
``fitness`` record, hands its broadcasts to the social-learning node (``social/outbox/*``) and
picks the next candidate. Broadcasts of other robots (``social/inbox/*``, already validated) are
taken in at the next evaluation boundary in a fixed order (:func:`~thymio_adapt.runner.delivery_key`),
exactly as the in-process runner does, so a seed fixes the run through the ROS graph too.

The robot stays idle (zero wheels) until the supervisor's start command, and after its budget.
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
from rclpy.node import Node
from std_msgs.msg import String, UInt32
from thymio_adapt_msgs.msg import FitnessRecord as FitnessMsg
from thymio_adapt_msgs.msg import Genome, Memome, Proximity, WheelTargets

from ..engine import AdaptationEngine
from ..evaluation import EvaluationCycle
from ..records import N_SENSORS, GenomeBroadcast
from ..runner import deliver, delivery_key, robot_name
from ..seeding import robot_rng
from . import topics
from .convert import genome_from_ros, memome_from_ros, to_ros
from .executors import run_node
from .params import config_from_node, declare_config


class EngineNode(Node):
    def __init__(self, **kwargs):
        super().__init__("engine", **kwargs)
        declare_config(self)
        self.index = int(self.declare_parameter("robot_index", 0).value)
        self.robot = self.declare_parameter("robot_name", "").value or robot_name(self.index)
        self.wait_for_start = bool(self.declare_parameter("wait_for_start", True).value)
        self.cfg = config_from_node(self)
        self.engine = AdaptationEngine(self.cfg, self.robot, robot_rng(self.cfg.seed, self.index))
        self.cycle = EvaluationCycle(self.cfg, 1)
        self.T = self.cfg.timing.control_period
        self.started = not self.wait_for_start
        self.pending: list = []            # validated broadcasts not yet taken in
        self.social_rejected = 0
        self.wheels = self.create_publisher(WheelTargets, topics.WHEEL_TARGETS, topics.CONTROL_QOS)
        self.fitness_pub = self.create_publisher(FitnessMsg, topics.FITNESS, topics.FITNESS_QOS)
        self.out_genome = self.create_publisher(Genome, topics.OUTBOX_GENOME, topics.RECORD_QOS)
        self.out_memome = self.create_publisher(Memome, topics.OUTBOX_MEMOME, topics.RECORD_QOS)
        self.prox_sub = self.create_subscription(Proximity, topics.PROXIMITY_RAW, self._on_proximity,
                                                 topics.CONTROL_QOS)
        self.send_wheels = self.wheels.publish
        self.create_subscription(Genome, topics.INBOX_GENOME,
                                 lambda m: self.pending.append(genome_from_ros(m)), topics.RECORD_QOS)
        self.create_subscription(Memome, topics.INBOX_MEMOME,
                                 lambda m: self.pending.append(memome_from_ros(m)), topics.RECORD_QOS)
        self.create_subscription(UInt32, topics.REJECTED, self._on_rejected, topics.RECORD_QOS)
        self.create_subscription(String, topics.START, self._on_start, topics.LATCHED_QOS)
        self._raw = np.zeros((1, N_SENSORS))
        self._cmd = WheelTargets()
        self._stepped = False
        self.get_logger().info(f"{self.robot}: engine ready, {self.cfg.evaluations} evaluations")

    def _on_start(self, _msg) -> None:
        self.started = True

    def _on_rejected(self, msg: UInt32) -> None:
        self.social_rejected = int(msg.data)

    def _on_proximity(self, msg: Proximity) -> None:
        cmd = self._cmd
        if msg.tick == cmd.tick and self._stepped:   # a repeated tick: answer again, do not step
            self.send_wheels(cmd)
            return
        self._stepped = True
        cmd.stamp, cmd.tick = msg.stamp, msg.tick
        cmd.left = cmd.right = 0.0
        if self.started and not self.engine.done and len(msg.values) == N_SENSORS:
            if self.cycle.finished:
                self.cycle.begin([self.engine.next_candidate()])
            self._raw[0] = msg.values
            left, right = self.cycle.step(self._raw)[0]
            cmd.left, cmd.right = float(left), float(right)
            if self.cycle.finished:
                self._boundary((msg.tick + 1) * self.T)
        self.send_wheels(cmd)

    def attach_local(self, hal) -> None:
        """Composed with its HAL in one process: take ``proximity/raw`` and answer with wheel
        targets by direct calls instead of through DDS (what rclcpp's intra-process
        communication does); the HAL still publishes its sensor topics for other tools."""
        self.destroy_subscription(self.prox_sub)
        hal.local_controller = self._on_proximity
        self.send_wheels = hal.on_wheel_targets

    def _boundary(self, now: float) -> None:
        """End of an evaluation at sim time ``now`` — the same order of events as the runner."""
        earlier = sorted((m for m in self.pending if m.stamp < now - 1e-9), key=delivery_key)
        self.pending = [m for m in self.pending if m.stamp >= now - 1e-9]
        for m in earlier:
            deliver(self.engine, m)
        outcome = self.engine.finish_evaluation(float(self.cycle.fitness[0]), now)
        if not self.engine.done:
            self.engine.next_candidate()
        rec = outcome.record
        if self.social_rejected:
            rec = replace(rec, rejected_messages=rec.rejected_messages + self.social_rejected)
        self.fitness_pub.publish(to_ros(rec))
        for b in outcome.broadcasts:
            (self.out_genome if isinstance(b, GenomeBroadcast) else self.out_memome).publish(to_ros(b))
        if self.engine.done:
            self.get_logger().info(f"{self.robot}: all {self.cfg.evaluations} evaluations done")


def main(args=None) -> int:
    return run_node("engine", EngineNode, args)


if __name__ == "__main__":
    sys.exit(main())
