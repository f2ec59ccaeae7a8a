"""Supervisor node: starts the experiment, records the swarm topics into a bag, ends it.

- Waits until every robot's ``engine``, ``social`` and ``hal`` nodes (and the arena, when
  simulated) are in the graph, then publishes the start command (``/experiment/start``, latched),
  as the seed's computer did over TCP.
- Records ``/swarm/genome``, ``/swarm/memome`` and every ``/<robot>/fitness`` through raw
  subscriptions straight into an MCAP bag with ``rosbags`` (plus the configuration), readable by
  ``thymio-adapt analyze``.
- A robot whose engine node leaves the graph is declared lost; the experiment ends when every
  robot has finished its evaluations or is lost, then publishes ``/experiment/stop``.
- SIGINT/SIGTERM close the bag cleanly with every finished evaluation in it.

Progress goes to stdout as ``PROGRESS <done> <total>`` lines (the launcher reads them).
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String
from thymio_adapt_msgs.msg import FitnessRecord as FitnessMsg
from thymio_adapt_msgs.msg import Genome, Memome

from ..bagio import FITNESS_TYPE, GENOME_TYPE, MEMOME_TYPE, BagRecorder
from ..config import ConfigError
from . import topics
from .executors import make_executor
from .params import config_from_node, declare_config


class SupervisorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("supervisor", **kwargs)
        declare_config(self)
        self.bag_path = Path(self.declare_parameter("bag", "swarm_bag").value)
        prefix = self.declare_parameter("robot_prefix", "thymio_").value
        self.simulated = bool(self.declare_parameter("simulated", True).value)
        self.lost_after = float(self.declare_parameter("lost_after", 3.0).value)
        self.quiet_period = float(self.declare_parameter("quiet_period", 0.5).value)
        self.last_message = time.monotonic()
        self._all_done_at: float | None = None
        self.start_timeout = float(self.declare_parameter("start_timeout", 120.0).value)
        self.cfg = config_from_node(self)
        self.robots = [f"{prefix}{i}" for i in range(self.cfg.robots)]
        self.counts = {r: 0 for r in self.robots}
        self.lost: set[str] = set()
        self.missing_since: dict[str, float] = {}
        self.recorder = BagRecorder(self.bag_path, self.cfg.to_yaml()).open()
        self.started = False
        self.finished = False
        self.start_pub = self.create_publisher(String, topics.START, topics.LATCHED_QOS)
        self.stop_pub = self.create_publisher(String, topics.STOP, topics.LATCHED_QOS)
        n = len(self.robots)
        self.subs = [
            (self.create_subscription(Genome, topics.GENOME, lambda b: self._record(topics.GENOME, GENOME_TYPE, b, Genome),
                                      topics.RECORD_QOS, raw=True), n),
            (self.create_subscription(Memome, topics.MEMOME, lambda b: self._record(topics.MEMOME, MEMOME_TYPE, b, Memome),
                                      topics.RECORD_QOS, raw=True), n),
        ]
        for r in self.robots:
            topic = topics.robot_topic(r, topics.FITNESS)
            self.subs.append((self.create_subscription(FitnessMsg, topic, lambda b, r=r, t=topic: self._on_fitness(r, t, b),
                                                       topics.FITNESS_QOS, raw=True), 1))
        self.created = time.monotonic()
        self.create_timer(0.25, self._check_graph, clock=topics.wall_clock())
        self.total = self.cfg.robots * self.cfg.evaluations
        self.get_logger().info(f"recording to {self.bag_path}; waiting for {len(self.robots)} robots")

    # -- recording ---------------------------------------------------------------------------
    def _record(self, topic: str, msgtype: str, raw: bytes, cls):
        if self.finished:
            return None
        msg = deserialize_message(raw, cls)
        self.recorder.write_raw(topic, msgtype, raw, msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec)
        self.last_message = time.monotonic()
        return msg

    def _on_fitness(self, robot: str, topic: str, raw: bytes) -> None:
        msg = self._record(topic, FITNESS_TYPE, raw, FitnessMsg)
        if msg is None:
            return
        self.counts[robot] = max(self.counts[robot], msg.evaluation + 1)
        print(f"PROGRESS {self.done_evaluations} {self.total}", flush=True)

    @property
    def done_evaluations(self) -> int:
        return sum(self.counts.values())

    # -- graph watching ------------------------------------------------------------------------
    def _present(self) -> dict[str, set[str]]:
        nodes: dict[str, set[str]] = {}
        for name, ns in self.get_node_names_and_namespaces():
            nodes.setdefault(ns, set()).add(name)
        return nodes

    def _check_graph(self) -> None:
        if self.finished:
            return
        present = self._present()
        if not self.started:
            ready = all({"engine", "social", "hal"} <= present.get(f"/{r}", set()) for r in self.robots)
            # and every robot's publishers matched with the recorder's subscriptions
            ready = ready and all(s.get_publisher_count() >= n for s, n in self.subs)
            if self.simulated:
                ready = ready and "arena" in present.get("/", set())
            if ready:
                self.started = True
                self.start_pub.publish(String(data=f"start {self.cfg.name} seed {self.cfg.seed}"))
                self.get_logger().info("all robots present: start")
            elif time.monotonic() - self.created > self.start_timeout:
                self.get_logger().error("robots did not appear in time; stopping")
                self.finish()
            return
        now = time.monotonic()
        for r in self.robots:
            if self._settled(r):
                continue
            if "engine" in present.get(f"/{r}", set()):
                self.missing_since.pop(r, None)
            elif now - self.missing_since.setdefault(r, now) > self.lost_after:
                self.lost.add(r)
                self.get_logger().warning(f"{r} lost after {self.counts[r]} evaluations")
        if all(self._settled(r) for r in self.robots):
            # the last broadcasts travel one hop more (engine -> social node -> swarm) than the
            # fitness records: record until the swarm topics have been quiet for a moment
            if self._all_done_at is None:
                self._all_done_at = now
            if now - self.last_message > self.quiet_period or now - self._all_done_at > 10.0:
                self.finish()

    def _settled(self, robot: str) -> bool:
        """The robot has done all its evaluations, or is lost."""
        return robot in self.lost or self.counts[robot] >= self.cfg.evaluations

    def finish(self) -> None:
        if self.finished:
            return
        self.finished = True
        self.stop_pub.publish(String(data="stop"))
        self.recorder.close()
        complete = [r for r in self.robots if self.counts[r] >= self.cfg.evaluations]
        self.get_logger().info(f"experiment over: {self.done_evaluations} evaluations recorded, "
                               f"{len(complete)} of {len(self.robots)} robots finished; bag {self.bag_path}")


def main(args=None) -> int:
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = SupervisorNode()
    except ConfigError as exc:
        print(f"supervisor: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    interrupted = []
    signal.signal(signal.SIGINT, lambda *_: interrupted.append(1))
    signal.signal(signal.SIGTERM, lambda *_: interrupted.append(1))
    executor = make_executor(node)
    try:
        while not node.finished and not interrupted:
            executor.spin_once(timeout_sec=0.1)
        if interrupted:
            node.get_logger().info("interrupted: closing the bag")
        # let the stop command reach the others before leaving
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    finally:
        node.finish()
        node.destroy_node()
        rclpy.try_shutdown()
    return 130 if interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
