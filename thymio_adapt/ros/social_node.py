"""Social-learning node: this robot's voice on the swarm-wide topics, and its filter.

Publishes the engine's genome and memome broadcasts (``social/outbox/*``) on ``/swarm/genome``
and ``/swarm/memome``, and receives everybody's. Each received message is validated — lengths,
finite values, weight range, fitness range, sender ≠ self — before it may reach the engine
(``social/inbox/*``). Rejects are counted by reason, published as a running total on
``social/rejected`` (the engine adds it to its fitness records) and on ``/diagnostics``; they are
never adopted. The node's own broadcasts, which come back on the swarm topics, are recognised and
skipped; anything else claiming to come from this robot is a forgery and rejected.
"""

from __future__ import annotations

import sys
from collections import Counter, deque

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import UInt32
from thymio_adapt_msgs.msg import Genome, Memome

from ..records import RejectedMessage, validate_genome, validate_memome
from ..runner import robot_name
from . import topics
from .convert import genome_from_ros, memome_from_ros
from .executors import run_node
from .params import config_from_node, declare_config


class SocialNode(Node):
    def __init__(self, **kwargs):
        super().__init__("social", **kwargs)
        declare_config(self)
        index = int(self.declare_parameter("robot_index", 0).value)
        self.robot = self.declare_parameter("robot_name", "").value or robot_name(index)
        self.cfg = config_from_node(self)
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        self._own: deque = deque(maxlen=64)
        self.swarm_genome = self.create_publisher(Genome, topics.GENOME, topics.RECORD_QOS)
        self.swarm_memome = self.create_publisher(Memome, topics.MEMOME, topics.RECORD_QOS)
        self.in_genome = self.create_publisher(Genome, topics.INBOX_GENOME, topics.RECORD_QOS)
        self.in_memome = self.create_publisher(Memome, topics.INBOX_MEMOME, topics.RECORD_QOS)
        self.rejected_pub = self.create_publisher(UInt32, topics.REJECTED, topics.RECORD_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(Genome, topics.OUTBOX_GENOME, lambda m: self._send(m, self.swarm_genome),
                                 topics.RECORD_QOS)
        self.create_subscription(Memome, topics.OUTBOX_MEMOME, lambda m: self._send(m, self.swarm_memome),
                                 topics.RECORD_QOS)
        self.create_subscription(Genome, topics.GENOME, self._on_genome, topics.RECORD_QOS)
        self.create_subscription(Memome, topics.MEMOME, self._on_memome, topics.RECORD_QOS)
        self.create_timer(1.0, self.publish_diagnostics, clock=topics.wall_clock())

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def _send(self, msg, pub) -> None:
        self._own.append(msg)
        pub.publish(msg)

    def _is_own_echo(self, msg) -> bool:
        for i, own in enumerate(self._own):
            if type(own) is type(msg) and own == msg:
                del self._own[i]
                return True
        return False

    def _on_genome(self, msg: Genome) -> None:
        if self._is_own_echo(msg):
            return
        self._check(msg, lambda: validate_genome(genome_from_ros(msg), self.robot, self.cfg.task.max_fitness),
                    self.in_genome, "genome")

    def _on_memome(self, msg: Memome) -> None:
        if self._is_own_echo(msg):
            return
        self._check(msg, lambda: validate_memome(memome_from_ros(msg), self.robot, self.cfg.controller.weight_range,
                                                 self.cfg.task.max_fitness),
                    self.in_memome, "memome")

    def _check(self, msg, validate, pub, kind: str) -> None:
        try:
            validate()
        except (RejectedMessage, ValueError, TypeError, OverflowError) as exc:
            reason = f"{kind}: {str(exc).split(',')[0]}"
            self.rejected[reason] += 1
            self.get_logger().warning(f"rejected {kind} from {msg.sender!r}: {exc}")
            self.rejected_pub.publish(UInt32(data=self.rejected_total))
            self.publish_diagnostics()
            return
        self.accepted += 1
        pub.publish(msg)

    def publish_diagnostics(self) -> None:
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if self.rejected else DiagnosticStatus.OK,
            name=f"{self.get_fully_qualified_name()}",
            message=f"{self.rejected_total} broadcasts rejected, {self.accepted} accepted",
            hardware_id=self.robot,
            values=[KeyValue(key=k, value=str(v)) for k, v in sorted(self.rejected.items())],
        )
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)


def main(args=None) -> int:
    return run_node("social", SocialNode, args)


if __name__ == "__main__":
    sys.exit(main())
