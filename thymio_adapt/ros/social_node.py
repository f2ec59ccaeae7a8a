"""
Social-learning node: this robot's voice on the swarm-wide topics, and its filter.

Publishes the engine's genome and memome broadcasts (``social/outbox/*``) on ``/swarm/genome``
and ``/swarm/memome``, and receives everybody's. Each received message passes the robot's
:class:`~thymio_adapt.adapt.social.SocialFilter` -- the same filter the batch runner's agents use:
sender on the run's roster and not this robot, evaluation within the budget, stamp not ahead of
the run's clock, lengths, finite values, weight and fitness range -- before it may reach the
engine (``social/inbox/*``). The swarm topics are not spun but polled, at most ``swarm_per_poll``
messages per topic every 10 ms (:mod:`.polled_reader`): under a flood the excess is dropped by
DDS, in C++, before any Python runs for it. Cheap checks come first, on the raw bytes: oversized
messages, senders off the roster and senders over their rate (a token bucket each,
:class:`~thymio_adapt.adapt.roster.RateLimit`) are refused before being deserialised, so a flood
costs little. Rejects are counted by reason, published as a running total on ``social/rejected``
(the count the engine's fitness records carry; at most every 0.1 s) and on ``/diagnostics``
(every second); they are never adopted. The node's own broadcasts, which come back on the swarm
topics, are recognised (echo) and skipped; anything else claiming to come from this robot is a
forgery and rejected. The swarm subscriptions have a callback group of their own; the robot
process spins this node on an executor thread of its own (:mod:`.robot`), apart from the
lock-step control, and that thread lowers its own OS priority (``swarm_nice``), so under a
flood the scheduler serves the control threads first. No callback can raise through the executor.

After each timed read that took messages it reports on ``social/progress`` how many it has read
and passed on (its engine's delivery barrier, :mod:`.engine_node`).

Once its broadcasts' way is open -- every robot of the run has a reader on both swarm topics in
this node's view of the graph, matched with its writers, and (engine in a process of its own) the
engine reads ``social/inbox/*`` and ``social/progress`` -- it says so on ``social/ready``
(``std_msgs/Bool``, latched); the supervisor starts the run only when every robot has. A
broadcast sent before a reader matched would never reach it (the topics are volatile).

Composed with its robot's engine in one simulated robot process (:meth:`attach_engine`, the
delivery barrier of :mod:`.engine_node`), the node sends the engine's broadcasts when the engine
calls :meth:`send_now`, and the swarm topics are read only when the engine calls :meth:`drain`,
on the engine's thread: what passes the filter goes straight into the engine's inbox, and no
timer reads the swarm topics any more (the filter, the rate limits and the counts stay the
same). The timers for ``social/rejected`` and ``/diagnostics`` go on.

Rejects are cheap: after the first 50, a reject is logged at most once a second by this node's
own clock check -- rclpy's ``throttle_duration_sec`` inspects the caller's stack frames on
every call, which cost about 0.8 ms per message and was most of a flood's cost.
"""

from __future__ import annotations

import os
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Bool, UInt32
from thymio_adapt_msgs.msg import Genome, Memome, SocialProgress

from thymio_adapt.adapt.engine import make_parts
from thymio_adapt.adapt.roster import MAX_MESSAGE_BYTES, RateLimit, peek_sender
from thymio_adapt.adapt.social import RejectedMessage, SocialFilter, Verdict
from thymio_adapt.names import robot_name, robot_names
from thymio_adapt.ros import topics
from thymio_adapt.ros.convert import genome_from_ros, memome_from_ros
from thymio_adapt.ros.executors import run_node
from thymio_adapt.ros.guarded import Guarded
from thymio_adapt.ros.log_limit import LogLimit
from thymio_adapt.ros.params import config_from_node, declare, declare_config
from thymio_adapt.ros.polled_reader import PER_POLL, PERIOD_S, PolledReader


class SocialNode(Guarded, Node):

    def __init__(self, **kwargs):
        super().__init__("social", **kwargs)
        declare_config(self)
        index = int(declare(self, "robot_index", 0, "index of this robot in the swarm"))
        self.robot = declare(
            self, "robot_name", "", "robot name (default: thymio_<robot_index>)"
        ) or robot_name(index)
        rate = float(
            declare(
                self, "sender_rate", 50.0, "broadcasts per second a sender may send on average"
            )
        )
        burst = float(
            declare(self, "sender_burst", 100.0, "broadcasts a sender may send in one burst")
        )
        #: niceness the thread running the swarm callbacks gives itself (0: unchanged)
        self.swarm_nice = int(
            declare(
                self,
                "swarm_nice",
                10,
                "OS niceness (0..19) of the thread that "
                "handles swarm broadcasts, so control runs first under a flood",
            )
        )
        if not 0 <= self.swarm_nice <= 19:
            raise ValueError(f"parameter swarm_nice: {self.swarm_nice}; allowed 0..19")
        self._niced_thread: int | None = None
        self.cfg = config_from_node(self)
        self.filter = SocialFilter.for_config(self.cfg, self.robot, make_parts(self.cfg).space)
        self.rate = RateLimit(rate, burst)
        self.errors = 0
        self._log_limit = LogLimit(first=50, period=1.0)
        self._rejects_sent_at = 0.0
        self._rejects_dirty = False
        #: the engine's inbox when composed with it (:meth:`attach_engine`); None: the inbox topics
        self._deliver = None
        self.swarm_group = MutuallyExclusiveCallbackGroup()
        self.swarm_genome = self.create_publisher(Genome, topics.GENOME, topics.RECORD_QOS)
        self.swarm_memome = self.create_publisher(Memome, topics.MEMOME, topics.RECORD_QOS)
        self.in_genome = self.create_publisher(Genome, topics.INBOX_GENOME, topics.RECORD_QOS)
        self.in_memome = self.create_publisher(Memome, topics.INBOX_MEMOME, topics.RECORD_QOS)
        self.rejected_pub = self.create_publisher(UInt32, topics.REJECTED, topics.RECORD_QOS)
        #: after each read that took messages: how far (the engine's delivery barrier)
        self.progress_pub = self.create_publisher(
            SocialProgress, topics.SOCIAL_PROGRESS, topics.RECORD_QOS
        )
        self.forwarded = 0  # broadcasts passed to the engine on social/inbox/*
        #: swarm messages that passed the filter (accepted ones and own echoes): the barrier's
        #: count; rejects and junk are not broadcasts the arena counted
        self.passed = 0
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_subscription(
            Genome,
            topics.OUTBOX_GENOME,
            lambda m: self._guard(self._send, m, genome_from_ros, self.swarm_genome),
            topics.RECORD_QOS,
        )
        self.create_subscription(
            Memome,
            topics.OUTBOX_MEMOME,
            lambda m: self._guard(self._send, m, memome_from_ros, self.swarm_memome),
            topics.RECORD_QOS,
        )
        # the swarm topics are polled at a bounded rate (:mod:`.polled_reader`): under a flood
        # DDS sheds what exceeds the budget, and the executor runs no Python per message
        self.swarm_reader = PolledReader(
            self,
            "social_swarm",
            per_poll=int(
                declare(
                    self,
                    "swarm_per_poll",
                    PER_POLL,
                    f"swarm broadcasts taken per topic every {PERIOD_S * 1000:g} ms at most "
                    "(the rest wait in the reader's history; the oldest are dropped)",
                )
            ),
            callback_group=self.swarm_group,
            on_poll=lambda _n: self._guard(self._publish_progress),
        )
        self.swarm_reader.add(
            Genome,
            topics.GENOME,
            topics.SWARM_READER_QOS,
            lambda b: self._guard(
                self._check, b, Genome, genome_from_ros, self.in_genome, "genome"
            ),
        )
        self.swarm_reader.add(
            Memome,
            topics.MEMOME,
            topics.SWARM_READER_QOS,
            lambda b: self._guard(
                self._check, b, Memome, memome_from_ros, self.in_memome, "memome"
            ),
        )
        self.create_timer(
            1.0, lambda: self._guard(self.publish_diagnostics), clock=topics.wall_clock()
        )
        self.create_timer(0.1, lambda: self._guard(self._flush_rejects), clock=topics.wall_clock())
        self.ready_pub = self.create_publisher(Bool, topics.SOCIAL_READY, topics.LATCHED_QOS)
        self._swarm = {f"/{r}" for r in robot_names(self.cfg.robots)} | {self.get_namespace()}
        self._waiting_since = time.monotonic()
        self._ready_timer = self.create_timer(
            0.05, lambda: self._guard(self._check_ready), clock=topics.wall_clock()
        )

    def destroy_node(self):
        self.swarm_reader.destroy()
        return super().destroy_node()

    @property
    def rejected(self):
        return self.filter.rejected

    @property
    def rejected_total(self) -> int:
        return self.filter.rejected_total

    def _send(self, msg, convert, pub) -> None:
        # the echo is recognised by the record as it comes back (stamps rounded to nanoseconds)
        self.filter.sent(convert(msg))
        pub.publish(msg)

    # -- composed with the engine (one simulated robot process) --------------------------------
    def attach_engine(self, deliver) -> None:
        """
        Hand broadcasts that pass the filter to ``deliver(record)`` when :meth:`drain` is called.

        The swarm topics are no longer read by a timer; the caller reads them (:meth:`drain`) on
        its own thread, and that thread keeps its priority.
        """
        self._deliver = deliver
        self.swarm_reader.stop_polling()

    def send_now(self, msg) -> None:
        """Put one of this robot's broadcasts (a ROS ``Genome`` or ``Memome``) on the swarm."""
        if isinstance(msg, Genome):
            self._send(msg, genome_from_ros, self.swarm_genome)
        else:
            self._send(msg, memome_from_ros, self.swarm_memome)

    def drain(self, limit: int = 2 * topics.SWARM_HISTORY) -> int:
        """Read what the swarm topics hold (at most ``limit`` per topic); return how many."""
        return self.swarm_reader.poll(limit)

    @property
    def heard(self) -> int:
        """
        Return the swarm messages that passed the filter so far: accepted, or own echoes.

        What the delivery barrier compares with the arena's count of the broadcasts sent, so
        rejected and junk traffic cannot stand in for a genuine broadcast not yet delivered.
        """
        return self.passed

    def missing_readers(self) -> list[str]:
        """Return who cannot yet get this robot's broadcasts (empty: the way is open)."""
        missing = []
        for topic, pub in ((topics.GENOME, self.swarm_genome), (topics.MEMOME, self.swarm_memome)):
            seen = {i.node_namespace for i in self.get_subscriptions_info_by_topic(topic)}
            missing += [f"{ns}: {topic}" for ns in sorted(self._swarm - seen)]
            if not missing and pub.get_subscription_count() < len(self._swarm):
                missing.append(f"{topic}: readers not yet matched")
        if self._deliver is None:  # the engine in a process of its own
            for pub in (self.in_genome, self.in_memome, self.progress_pub):
                if pub.get_subscription_count() == 0:
                    missing.append(f"engine: {pub.topic_name}")
        return missing

    def _check_ready(self) -> None:
        missing = self.missing_readers()
        if not missing:
            self.destroy_timer(self._ready_timer)
            self.ready_pub.publish(Bool(data=True))
            self.get_logger().info("every robot reads this robot's broadcasts: ready")
        elif time.monotonic() - self._waiting_since > 5.0:
            self._waiting_since = time.monotonic()
            self.get_logger().warning(
                f"waiting until every robot reads this robot's broadcasts: {', '.join(missing)}"
            )

    def _publish_progress(self) -> None:
        self.progress_pub.publish(
            SocialProgress(
                heard=self.heard,
                forwarded=self.forwarded,
                rejected=min(self.rejected_total, 2**32 - 1),
            )
        )

    def _lower_priority(self) -> None:
        """Give the thread running the swarm callbacks the niceness ``swarm_nice`` (once each)."""
        tid = threading.get_native_id()
        if self._niced_thread == tid:
            return
        self._niced_thread = tid
        if self.swarm_nice and hasattr(os, "setpriority"):
            try:
                os.setpriority(
                    os.PRIO_PROCESS,
                    tid,
                    max(os.getpriority(os.PRIO_PROCESS, tid), self.swarm_nice),
                )
            except OSError as exc:
                self.get_logger().warning(f"cannot lower the swarm thread's priority: {exc}")

    def _check(self, raw: bytes, cls, convert, pub, kind: str) -> None:
        if self._deliver is None:  # not on the engine's thread
            self._lower_priority()
        if len(raw) > MAX_MESSAGE_BYTES:
            self._rejected(
                kind,
                "?",
                self.filter.count_reject(kind, RejectedMessage(f"oversized, {len(raw)} bytes")),
            )
            return
        sender = peek_sender(raw)
        if sender is not None and sender != self.robot and not self.rate.allow(sender):
            self._rejected(
                kind,
                sender,
                self.filter.count_reject(kind, RejectedMessage("rate limit exceeded")),
            )
            return
        try:
            msg = deserialize_message(raw, cls)
            record = convert(msg)
        except (ValueError, TypeError, OverflowError, RuntimeError) as exc:  # not even readable
            self._rejected(kind, sender or "?", self.filter.count_reject(kind, exc))
            return
        verdict = self.filter.check(record, self.get_clock().now().nanoseconds / 1e9)
        if verdict is not Verdict.REJECTED:
            self.passed += 1
        if verdict is Verdict.ACCEPTED:
            if self._deliver is not None:
                self._deliver(record)
            else:
                pub.publish(msg)
                self.forwarded += 1
        elif verdict is Verdict.REJECTED:
            self._rejected(kind, msg.sender, "see the counts on /diagnostics")

    def _rejected(self, kind: str, sender: str, reason: str) -> None:
        log, suppressed = self._log_limit.allow()  # the first ones, then one a second
        if log:
            more = f" ({suppressed} more since the last one logged)" if suppressed else ""
            self.get_logger().warning(
                f"rejected {kind} from {sender[:64]!r}: "
                f"{(self._last_reason(kind) or reason)[:300]}{more}"
            )
        self._rejects_dirty = True
        if time.monotonic() - self._rejects_sent_at > 0.1:
            self._flush_rejects()

    def _flush_rejects(self) -> None:
        if self._rejects_dirty:
            self._rejects_dirty = False
            self._rejects_sent_at = time.monotonic()
            self.rejected_pub.publish(UInt32(data=min(self.rejected_total, 2**32 - 1)))

    def _last_reason(self, kind: str) -> str | None:
        return getattr(self.filter, "last_reason", None)

    def publish_diagnostics(self) -> None:
        top = sorted(dict(self.rejected).items(), key=lambda kv: -kv[1])[
            :20
        ]  # bounded, whatever was sent
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if self.rejected else DiagnosticStatus.OK,
            name=f"{self.get_fully_qualified_name()}",
            message=f"{self.rejected_total} broadcasts rejected, {self.filter.accepted} accepted, "
            f"{self.rate.dropped} over the rate limit, {self.swarm_reader.saturated} polls at "
            f"the budget (the history may have dropped some), {self.errors} unexpected errors",
            hardware_id=self.robot,
            values=[KeyValue(key=k[:100], value=str(v)) for k, v in top],
        )
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)


def main(args=None) -> int:
    return run_node("social", SocialNode, args)


if __name__ == "__main__":
    sys.exit(main())
