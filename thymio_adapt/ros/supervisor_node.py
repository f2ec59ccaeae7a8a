"""
Supervisor node: starts the experiment, records what is genuine into a bag, ends it.

- Publishes the run's roster (robots, budget, fitness range, run id; ``/experiment/roster``,
  latched, JSON) and, once every robot's ``engine``, ``social`` and ``hal`` nodes (and the arena,
  when simulated) are in the graph and every robot's social node said on ``social/ready`` that
  every robot reads its broadcasts, the start command (``/experiment/start``, latched) carrying
  the run's id -- nodes of the run act only on commands with it.
- Records ``/swarm/genome``, ``/swarm/memome`` and every ``/<robot>/fitness`` through raw
  subscriptions into an MCAP bag (plus the configuration). Only what passes the run's
  :class:`~thymio_adapt.adapt.roster.RecordFilter` is recorded (sender on the roster and, for
  fitness, the topic's robot; evaluation counters within the budget, strictly increasing for
  broadcasts and each robot's next one for fitness -- a second, different record of one
  evaluation fails the run;
  finite numbers, fitness within [-max, max]; short strings; stamps not ahead of the run's
  clock); oversized messages and senders off the roster are refused before being deserialised,
  and every roster sender is rate-limited. Rejects are counted, logged (throttled) and reported
  on ``/experiment/rejected`` (capped). No callback can raise through the executor.
- The bag is flushed (a closed MCAP chunk, fsync) every ``flush_period`` wall seconds and, so
  that a fast simulation loses no more on a SIGKILL, as soon as ``flush_records`` fitness records
  (default: one per robot) are unflushed -- before their ``PROGRESS`` line: at any moment fewer
  than ``flush_records`` reported evaluations, and at most ``flush_period`` s of broadcasts, are
  not yet durable. Both checks also run on the write path, so a starved timer cannot stretch the
  period. A write error (full disk) stops the run with the reason, and what was flushed stays
  readable (``thymio-adapt analyze`` recovers it).
- A robot is lost when its engine or HAL leaves the graph for ``lost_after`` s or it makes no
  progress for ``stall_factor`` times the expected evaluation time (at least ``stall_min`` s); the
  arena leaving the graph, another graph sharing the domain (a second node under a run node's
  name writing on the run's topics; one that writes nothing is reported and the run goes on),
  every robot lost or the ``deadline`` end the run as a failure with its reason. The run ends
  when every robot has finished or is lost.
- Any other writer on the run's topics taints the run (:mod:`.writer_audit`): logged, in the
  ``RESULT`` line and in the bag's provenance.

stdout, under the swarm launcher: ``PROGRESS <done> <total>`` lines and a final ``RESULT
ok|failed <reason>`` line (the launcher reads them); elsewhere (``ros2 launch``) the progress,
throttled, and the verdict go to the log (:mod:`.protocol`). Exit code 0 (finished), 3 (failed,
reason printed), 130 (interrupted).
"""

from __future__ import annotations

import statistics
import sys
import time
from collections import deque
from pathlib import Path

from rclpy.serialization import deserialize_message
from std_msgs.msg import Bool, String, UInt32
from thymio_adapt_msgs.msg import FitnessRecord as FitnessMsg
from thymio_adapt_msgs.msg import Genome, Memome

from thymio_adapt.adapt.roster import (
    MAX_MESSAGE_BYTES,
    REJECTS_TOPIC,
    ROSTER_TOPIC,
    RateLimit,
    RecordConflict,
    RecordFilter,
    RejectedRecord,
    control_message,
    new_run_id,
    public_roster,
    peek_sender,
    roster_for,
)
from thymio_adapt.bags.bagio import FITNESS_TYPE, GENOME_TYPE, MEMOME_TYPE, BagError, BagRecorder
from thymio_adapt.names import ROBOT_PREFIX
from thymio_adapt.records import ParamChange
from thymio_adapt.ros import topics
from thymio_adapt.ros.log_limit import LogLimit
from thymio_adapt.ros.params import config_from_node, declare, declare_config
from thymio_adapt.ros.polled_reader import PolledReader
from thymio_adapt.ros.protocol import ProgressReport
from thymio_adapt.ros.supervisor_base import run_supervisor, SupervisorBase
from thymio_adapt.ros.writer_audit import WriterAudit, seed000_entitled

OWN_NODES = ("engine", "social", "hal", "robot")


class SupervisorNode(SupervisorBase):

    def __init__(self, **kwargs):
        super().__init__("supervisor", **kwargs)
        declare_config(self)
        self.bag_path = Path(
            declare(self, "bag", "swarm_bag", "directory of the bag to record (must not exist)")
        )
        prefix = declare(self, "robot_prefix", ROBOT_PREFIX, "robots are <robot_prefix><index>")
        self.simulated = bool(
            declare(self, "simulated", True, "wait for the arena node before starting")
        )
        self.lost_after = float(
            declare(
                self,
                "lost_after",
                3.0,
                "wall seconds a robot's engine may be "
                "missing from the graph before it is declared lost",
            )
        )
        self.quiet_period = float(
            declare(
                self,
                "quiet_period",
                0.5,
                "wall seconds of quiet swarm topics "
                "after the last evaluation before the bag is closed",
            )
        )
        self.start_timeout = float(
            declare(
                self,
                "start_timeout",
                120.0,
                "wall seconds to wait for every " "robot before giving up",
            )
        )
        self.stall_factor = float(
            declare(
                self,
                "stall_factor",
                6.0,
                "a robot without an evaluation for this " "many expected evaluation times is lost",
            )
        )
        self.stall_min = float(
            declare(
                self,
                "stall_min",
                30.0,
                "wall seconds a robot may go without an " "evaluation in any case",
            )
        )
        self.flush_period = float(
            declare(
                self,
                "flush_period",
                1.0,
                "wall seconds between bag flushes " "(what a killed supervisor may lose)",
            )
        )
        self.flush_records = int(
            declare(
                self,
                "flush_records",
                0,
                "flush the bag once this many fitness "
                "records are unflushed (0: one per robot); bounds the evaluations "
                "a killed supervisor may lose however fast the simulation runs",
            )
        )
        self.deadline = float(
            declare(
                self,
                "deadline",
                0.0,
                "wall seconds after which the run ends as " "failed (0: none)",
            )
        )
        run_id = str(
            declare(self, "run_id", "", "the run's id (token on start/stop; empty: a new one)")
        )
        self.cfg = config_from_node(self)
        self.run_id = run_id or new_run_id()
        self.roster = roster_for(self.cfg, self.run_id, prefix)
        self.robots = list(self.roster.robots)
        if self.flush_records <= 0:
            self.flush_records = len(self.robots)
        self.unflushed_records = 0
        n_sensors = self.cfg.robot_model().n_sensors
        from thymio_adapt.adapt.engine import make_parts
        from thymio_adapt.adapt.social import clock_tolerance

        space = make_parts(self.cfg).space
        self.filter = RecordFilter(
            self.roster,
            stamp_tolerance=clock_tolerance(self.cfg),
            n_sensors=n_sensors,
            n_weights=space.n_weights,
            weight_range=space.weight_range,
        )
        # a genuine robot sends at most two broadcasts per evaluation (>= hundreds of ticks)
        self.rate = RateLimit(rate=100.0, burst=200.0)
        self.errors = 0
        self.counts = dict.fromkeys(self.robots, 0)
        self.lost: dict[str, str] = {}
        self.missing_since: dict[str, float] = {}
        self.arena_missing_since: float | None = None
        self.failure: str | None = None
        self.last_message = time.monotonic()
        self._all_done_at: float | None = None
        # one bag = one run: it says repetitions 1 (its seed is this run's), so it re-runs alone
        self.recorder = BagRecorder(
            self.bag_path, self.cfg.model_copy(update={"repetitions": 1}).to_yaml()
        ).open()
        self.started = False
        self.finished = False
        self.started_at = 0.0
        self.last_progress: dict[str, float] = {}
        self.intervals: deque[float] = deque(maxlen=30)
        self.start_pub = self.create_publisher(String, topics.START, topics.LATCHED_QOS)
        self.stop_pub = self.create_publisher(String, topics.STOP, topics.LATCHED_QOS)
        self.roster_pub = self.create_publisher(String, ROSTER_TOPIC, topics.LATCHED_QOS)
        self.rejects_pub = self.create_publisher(String, REJECTS_TOPIC, 10)
        self._reject_log = LogLimit(first=50, period=2.0)
        self.roster_pub.publish(String(data=public_roster(self.roster, given=bool(run_id))))
        n = len(self.robots)
        # the swarm topics polled at a bounded rate (:mod:`.polled_reader`): a flood is shed by
        # DDS instead of costing the recorder Python work per message
        self.swarm_reader = PolledReader(self, "supervisor_swarm")
        for topic, msgtype, cls in (
            (topics.GENOME, GENOME_TYPE, Genome),
            (topics.MEMOME, MEMOME_TYPE, Memome),
        ):
            self.swarm_reader.add(
                cls,
                topic,
                topics.SWARM_READER_QOS,
                lambda b, t=topic, m=msgtype, c=cls: self._guard(self._on_broadcast, t, m, c, b),
            )
        self.subs = [(e.sub, n) for e in self.swarm_reader.entries]
        for r in self.robots:
            topic = topics.robot_topic(r, topics.FITNESS)
            self.subs.append(
                (
                    self.create_subscription(
                        FitnessMsg,
                        topic,
                        lambda b, r=r, t=topic: self._guard(self._on_fitness, r, t, b),
                        topics.FITNESS_QOS,
                        raw=True,
                    ),
                    1,
                )
            )
        # live parameter sets of the engines (JSON), checked and recorded (rerun replays them)
        self.create_subscription(
            String,
            topics.PARAM_CHANGES,
            lambda m: self._guard(self._on_param_change, m),
            topics.FITNESS_QOS,
        )
        #: broadcasts each robot's delivery barrier took as lost (social/lost, latched)
        self.lost_broadcasts: dict[str, int] = {}
        for r in self.robots:
            self.create_subscription(
                UInt32,
                topics.robot_topic(r, topics.LOST_BROADCASTS),
                lambda m, r=r: self.lost_broadcasts.__setitem__(r, int(m.data)),
                topics.LATCHED_QOS,
            )
        #: robots whose social node said every robot reads its broadcasts (social/ready)
        self.ready_robots: set[str] = set()
        for r in self.robots:
            self.create_subscription(
                Bool,
                topics.robot_topic(r, topics.SOCIAL_READY),
                lambda m, r=r: self.ready_robots.add(r) if m.data else None,
                topics.LATCHED_QOS,
            )
        if declare(
            self,
            "record_all",
            False,
            "also record /tf, /tf_static, /clock and the robots' "
            "proximity topics (slower: the arena and HALs then publish them)",
        ):
            from thymio_adapt.ros.record_all import ExtraRecorder

            self.extra = ExtraRecorder(self, self.recorder, self.robots, self.cfg.robot_model())
        self.created = time.monotonic()
        self.last_flush = self.created
        self.audit = WriterAudit(seed000_entitled(self.robots))
        self.squatters: set[str] = set()  # nodes of the run's names seen twice, reported
        self.create_timer(0.25, lambda: self._guard(self._check_graph), clock=topics.wall_clock())
        self.total = self.cfg.robots * self.cfg.evaluations
        self.progress = ProgressReport(self.get_logger(), self.total)
        self.get_logger().info(
            f"recording to {self.bag_path}; waiting for {len(self.robots)} robots"
        )

    def destroy_node(self):
        self.swarm_reader.destroy()
        return super().destroy_node()

    def now(self) -> float:
        return self.get_clock().now().nanoseconds / 1e9

    # -- recording -----------------------------------------------------------------------------
    def _reject(self, kind: str, exc, who: str = "") -> None:
        line = self.filter.count(kind, exc, who)
        log, suppressed = self._reject_log.allow()  # the first ones, then one per 2 s
        if log:
            more = f" ({suppressed} more since the last one logged)" if suppressed else ""
            self.get_logger().warning(f"rejected {line}{more}")
        if self.filter.should_report():
            self.rejects_pub.publish(String(data=line[:400]))

    def _screen(self, kind: str, raw: bytes) -> str | None:
        """
        Cheap checks before deserialising: size, sender on the roster, rate.

        The sender, or None (rejected).
        """
        if len(raw) > MAX_MESSAGE_BYTES:
            self._reject(kind, RejectedRecord(f"oversized: {len(raw)} bytes"))
            return None
        sender = peek_sender(raw)
        if sender is None or sender not in self.roster:
            self._reject(kind, RejectedRecord("sender is not on the roster"), sender or "?")
            return None
        if not self.rate.allow(f"{kind}:{sender}"):
            self._reject(kind, RejectedRecord("rate limit exceeded"), sender)
            return None
        return sender

    def _on_broadcast(self, topic: str, msgtype: str, cls, raw: bytes) -> None:
        if self.finished:
            return
        kind = topic.rsplit("/", 1)[-1]
        sender = self._screen(kind, raw)
        if sender is None:
            return
        try:
            msg = deserialize_message(raw, cls)
            stamp = msg.stamp.sec + msg.stamp.nanosec * 1e-9
            self.filter.check_broadcast(msg, stamp, self.now(), kind)
        except (RejectedRecord, ValueError, TypeError, OverflowError) as exc:
            self._reject(kind, exc, sender)
            return
        self._write(topic, msgtype, raw, msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec)

    def _on_param_change(self, msg) -> None:
        if self.finished:
            return
        try:
            change = ParamChange.from_json(
                msg.data, robots=set(self.robots), budget=self.cfg.evaluations
            )
        except (ValueError, TypeError) as exc:  # JSONDecodeError is a ValueError
            self._reject("param_change", exc)
            return
        try:
            self.recorder.write_param_change(change)
        except (OSError, BagError, ValueError) as exc:
            self.fail(f"cannot write the bag {self.bag_path}: {exc}")
            return
        self.get_logger().info(
            f"live parameter change recorded: {change.robot} {change.name} {change.old} -> "
            f"{change.new} from the end of evaluation {change.evaluation}"
        )

    def _on_fitness(self, robot: str, topic: str, raw: bytes) -> None:
        if self.finished:
            return
        if self._screen("fitness", raw) is None:
            return
        try:
            msg = deserialize_message(raw, FitnessMsg)
            stamp = msg.stamp.sec + msg.stamp.nanosec * 1e-9
            self.filter.check_fitness(robot, msg, stamp, self.now())
        except RecordConflict as exc:
            self._reject("fitness", exc, robot)
            self.fail(f"{exc} (a writer other than {robot}'s engine sends its records)")
            return
        except (RejectedRecord, ValueError, TypeError, OverflowError) as exc:
            self._reject("fitness", exc, robot)
            return
        if not self._write(
            topic, FITNESS_TYPE, raw, msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec
        ):
            return
        self.unflushed_records += 1
        if self.unflushed_records >= self.flush_records:  # durable before it is reported
            self.flush()
            if self.finished:
                return
        self.counts[robot] = int(msg.evaluation) + 1
        t = time.monotonic()
        if robot in self.last_progress:
            self.intervals.append(t - self.last_progress[robot])
        self.last_progress[robot] = t
        self.progress(self.done_evaluations)

    def _write(self, topic: str, msgtype: str, raw: bytes, t_ns: int) -> bool:
        try:
            self.recorder.write_raw(topic, msgtype, raw, t_ns)
        except OSError as exc:
            self.fail(
                f"cannot write the bag {self.bag_path} ({exc.strerror or exc}); the part flushed "
                "before stays readable"
            )
            return False
        except (BagError, ValueError) as exc:
            self.errors += 1
            self.get_logger().error(f"not recorded: {exc}", throttle_duration_sec=2.0)
            return False
        self.filter.accepted += 1
        self.last_message = time.monotonic()
        if (
            self.last_message - self.last_flush >= self.flush_period
        ):  # also when the timer is starved
            self.flush()
            return not self.finished
        return True

    def flush(self) -> None:
        self.last_flush = time.monotonic()
        self.unflushed_records = 0
        try:
            self.recorder.flush()
        except OSError as exc:
            self.fail(
                f"cannot write the bag {self.bag_path} ({exc.strerror or exc}); the part flushed "
                "before stays readable"
            )

    @property
    def done_evaluations(self) -> int:
        return sum(self.counts.values())

    # -- graph watching ------------------------------------------------------------------------
    def _present(self) -> tuple[dict[str, set[str]], list[str]]:
        """Nodes by namespace, and the names of the run's nodes present more than once."""
        nodes: dict[str, set[str]] = {}
        seen: dict[tuple[str, str], int] = {}
        for name, ns in self.get_node_names_and_namespaces():
            nodes.setdefault(ns, set()).add(name)
            seen[(ns, name)] = seen.get((ns, name), 0) + 1
        ours = {("/", "supervisor"), ("/", "arena")} | {
            (f"/{r}", k) for r in self.robots for k in OWN_NODES
        }
        twice = [
            f"{ns.rstrip('/')}/{name}"
            for (ns, name), c in seen.items()
            if c > 1 and (ns, name) in ours
        ]
        return nodes, twice

    def _check_graph(self) -> None:
        if self.finished:
            return
        self._audit_writers()
        now = time.monotonic()
        if now - self.last_flush >= self.flush_period:
            self.flush()
            if self.finished:
                return
        if self.deadline > 0 and now - self.created > self.deadline:
            self.fail(
                f"deadline of {self.deadline:g} s reached after {self.done_evaluations} of "
                f"{self.total} evaluations"
            )
            return
        present, twice = self._present()
        twins = sorted(self.audit.twins) if self.audit is not None else []
        if twins:
            self.fail(
                "another graph shares this ROS domain (a second node writes on this run's "
                f"topics under the name of {', '.join(twins)}); its messages would mix with "
                "this run's"
            )
            return
        for name in sorted(set(twice) - self.squatters):  # harmless while it writes nothing
            self.squatters.add(name)
            self.get_logger().warning(
                f"a second node named {name} joined the ROS domain; it writes on none of this "
                "run's topics, so the run goes on (it ends if it does)"
            )
        if not self.started:
            ready = all(
                {"engine", "social", "hal"} <= present.get(f"/{r}", set()) for r in self.robots
            )
            # and every robot's publishers matched with the recorder's subscriptions
            ready = ready and all(s.get_publisher_count() >= n for s, n in self.subs)
            ready = ready and self.ready_robots >= set(self.robots)
            if self.simulated:
                ready = ready and "arena" in present.get("/", set())
            if ready:
                self.started = True
                self.started_at = now
                self.last_progress = {r: now for r in self.robots}
                self.start_pub.publish(
                    String(
                        data=control_message(
                            "start", self.run_id, f"{self.cfg.name} seed {self.cfg.seed}"
                        )
                    )
                )
                self.get_logger().info("all robots present: start")
            elif now - self.created > self.start_timeout:
                waiting = ", ".join(r for r in self.robots if r not in self.ready_robots)
                self.fail(
                    f"the robots did not all appear within {self.start_timeout:g} s"
                    + (f" (not ready: {waiting}, see their social nodes' logs)" if waiting else "")
                )
            return
        if self.simulated:
            if "arena" in present.get("/", set()):
                self.arena_missing_since = None
            else:
                if self.arena_missing_since is None:
                    self.arena_missing_since = now
                if now - self.arena_missing_since > self.lost_after:
                    self.fail(
                        f"the arena left the graph after {self.done_evaluations} of {self.total} "
                        "evaluations"
                    )
                    return
        limit = self.stall_limit()
        for r in self.robots:
            if self._settled(r):
                continue
            here = present.get(f"/{r}", set())
            if {"engine", "hal"} <= here:
                self.missing_since.pop(r, None)
            elif now - self.missing_since.setdefault(r, now) > self.lost_after:
                gone = " and ".join(k for k in ("engine", "hal") if k not in here)
                self._lose(r, f"its {gone} left the graph for {self.lost_after:g} s")
                continue
            if now - self.last_progress.get(r, now) > limit:
                self._lose(r, f"no evaluation for {limit:.1f} s (stalled)")
        if all(self._settled(r) for r in self.robots):
            if len(self.lost) == len(self.robots):
                self.fail(
                    "every robot was lost: "
                    + "; ".join(f"{r}: {why}" for r, why in self.lost.items())
                )
                return
            # the last broadcasts travel one hop more (engine -> social node -> swarm) than the
            # fitness records: record until the swarm topics have been quiet for a moment
            if self._all_done_at is None:
                self._all_done_at = now
            if now - self.last_message > self.quiet_period or now - self._all_done_at > 10.0:
                self.finish()

    def stall_limit(self) -> float:
        """Wall seconds without an evaluation after which a robot counts as stalled."""
        if len(self.intervals) >= 3:
            expected = statistics.median(self.intervals)
        else:  # before any measurement: two simulated evaluations (the first is unrecorded)
            expected = 2 * self.cfg.evaluation_seconds
        return max(self.stall_min, self.stall_factor * expected)

    def _lose(self, robot: str, why: str) -> None:
        self.lost[robot] = why
        self.get_logger().warning(f"{robot} lost after {self.counts[robot]} evaluations: {why}")

    def _settled(self, robot: str) -> bool:
        """Tell whether the robot has done all its evaluations, or is lost."""
        return robot in self.lost or self.counts[robot] >= self.cfg.evaluations

    # -- the end of the run (:meth:`SupervisorBase.finish`) -------------------------------------
    def _bag_recorder(self) -> BagRecorder:
        return self.recorder

    def _not_reproducible(self) -> str:
        lost = {r: n for r, n in sorted(self.lost_broadcasts.items()) if n > 0}
        if not lost:
            return ""
        return "broadcasts never delivered, taken as lost by " + ", ".join(
            f"{r} ({n})" for r, n in lost.items()
        )

    def _close_bag(self) -> None:
        try:
            self.recorder.close()
        except OSError as exc:
            self.recorder.abort()
            if self.failure is None:
                self.failure = f"cannot finish the bag {self.bag_path} ({exc.strerror or exc})"

    def _summary(self) -> str:
        complete = [r for r in self.robots if self.counts[r] >= self.cfg.evaluations]
        return (
            f"experiment over: {self.done_evaluations} evaluations recorded, "
            f"{len(complete)} of {len(self.robots)} robots finished; messages: "
            f"{self.filter.summary()}; {self.errors} unexpected errors; bag {self.bag_path}"
        )


def main(args=None) -> int:
    return run_supervisor(SupervisorNode, args)


if __name__ == "__main__":
    sys.exit(main())
