"""
Adaptation-engine node: one robot's :class:`~thymio_adapt.adapt.agent.RobotAgent` on ROS topics.

Each ``proximity/raw`` tick is one controller step of the agent's current evaluation; the answer
goes out on ``wheel_targets`` for the same tick. At the end of an evaluation the agent applies
the evaluation-boundary rule (the same code the batch runner drives), and the node publishes the
``fitness`` record and hands the broadcasts to the social-learning node (``social/outbox/*``).
Broadcasts of other robots arrive already filtered (``social/inbox/*``) and wait in the agent's
inbox; the social node's reject count (``social/rejected``) is the count the records carry.

The robot stays idle (zero wheels) until the supervisor's start command, and after its budget.

The delivery barrier (simulated robots): each answer carries the count of broadcasts this engine
has sent (``WheelTargets.broadcasts``, passed on by the HAL in ``SimWheels``); the arena sums the
counts into the next tick, which the HAL passes on (``Proximity.broadcasts``). An evaluation
boundary takes in the inbox only once this robot's social node has read at least that many swarm
messages that passed its filter (its own echoes included; rejects and junk are not counted, so
they cannot stand in for a broadcast not yet delivered) -- so every broadcast of an earlier
instant is in, whatever the load, the scheduling and the traffic of others, and the run is the
batch runner's:

- composed in one robot process (:meth:`EngineNode.attach_social`), the engine sends through its
  social node and reads the swarm through it (its filter) on its own thread, at the boundary;
- with a social node in a process of its own, that node reports after each read how many
  messages it has read and passed on (``social/progress``); a boundary tick is answered once
  the report reaches the count and the passed-on broadcasts are in.

It waits at most ``delivery_timeout`` wall seconds (a broadcast lost with a killed robot), warns,
and counts that broadcast as lost. Before its first step a simulated engine with a social node of
its own process waits until their topics are matched; every robot's swarm readers are the social
nodes' to wait for (``social/ready``, before the start).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from rcl_interfaces.msg import FloatingPointRange
from rclpy.node import Node
from std_msgs.msg import String, UInt32
from thymio_adapt_msgs.msg import FitnessRecord as FitnessMsg
from thymio_adapt_msgs.msg import Genome, Memome, Proximity, SocialProgress, WheelTargets

from thymio_adapt.adapt.clocks import require_lockstep
from thymio_adapt.adapt.engine import make_parts
from thymio_adapt.adapt.live import LIVE, ParamChange, apply_live, field_value
from thymio_adapt.adapt.social import SocialFilter, Verdict
from thymio_adapt.config.safe_yaml import short_repr
from thymio_adapt.names import robot_name
from thymio_adapt.records import GenomeBroadcast
from thymio_adapt.running.agents import make_agent
from thymio_adapt.ros import topics
from thymio_adapt.ros.callback_lock import LockedCallbacks
from thymio_adapt.ros.control import RunControl
from thymio_adapt.ros.convert import genome_from_ros, memome_from_ros, to_ros
from thymio_adapt.ros.executors import run_node
from thymio_adapt.ros.params import LiveConfig, config_from_node, declare, declare_config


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
        require_lockstep(self.cfg)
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
        #: every accepted live parameter set, for the bag (thymio_adapt.adapt.live)
        self.param_changes_pub = self.create_publisher(
            String, topics.PARAM_CHANGES, topics.FITNESS_QOS
        )
        #: how many broadcasts the delivery barrier took as lost (latched; the supervisor marks
        #: the run as not reproducible when any robot reports one)
        self.lost_pub = self.create_publisher(UInt32, topics.LOST_BROADCASTS, topics.LATCHED_QOS)
        self.out_genome = self.create_publisher(Genome, topics.OUTBOX_GENOME, topics.RECORD_QOS)
        self.out_memome = self.create_publisher(Memome, topics.OUTBOX_MEMOME, topics.RECORD_QOS)
        self.prox_sub = self.create_subscription(
            Proximity, topics.PROXIMITY_RAW, self._on_proximity, topics.CONTROL_QOS
        )
        self.send_wheels = self.wheels.publish
        # what the social node passes is checked again: its inbox topics are open to any writer
        self.inbox_filter = SocialFilter.for_config(
            self.cfg, self.robot, make_parts(self.cfg).space
        )
        self.inbox_subs = [
            self.create_subscription(
                Genome,
                topics.INBOX_GENOME,
                lambda m: self._on_inbox(genome_from_ros, m, "genome"),
                topics.RECORD_QOS,
            ),
            self.create_subscription(
                Memome,
                topics.INBOX_MEMOME,
                lambda m: self._on_inbox(memome_from_ros, m, "memome"),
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
        self.sent = 0  # broadcasts sent (WheelTargets.broadcasts)
        self.lost_broadcasts = 0  # broadcasts the barrier gave up waiting for
        self._swarm_count = 0  # the swarm's sent count of the current tick (Proximity.broadcasts)
        # a social node of its own process reports how far it has read (social/progress)
        self.progress_sub = self.create_subscription(
            SocialProgress, topics.SOCIAL_PROGRESS, self._on_progress, topics.RECORD_QOS
        )
        self.heard = self.forwarded = self.progress_rejected = 0
        self._progress_seen = False
        self.inbox_received = 0  # broadcasts received on social/inbox/*
        self._deferred: Proximity | None = None  # a tick that waits for the swarm's broadcasts
        self._deferred_since = 0.0
        self.resume_timer = self.create_timer(0.02, self._try_resume, clock=topics.wall_clock())
        self.control = RunControl(self, on_start=self._on_start)  # only with the run's id
        self._raw = np.zeros((1, self.n_sensors))
        self._cmd = WheelTargets()
        self._stepped = False
        self._swarm_seen = False
        self.live = LiveConfig(self, self.cfg, self._apply_live)
        self.get_logger().info(f"{self.robot}: engine ready, {self.cfg.evaluations} evaluations")

    def _apply_live(self, cfg) -> None:
        """
        Apply a validated ``ros2 param set`` of a LIVE field, and publish what changed.

        The engine reads these sections at evaluation boundaries only, so they act from the end
        of the evaluation in progress, whose index each published change carries (a re-run makes
        the change again there: :class:`thymio_adapt.adapt.live.LiveSchedule`).
        """
        now = self.get_clock().now().nanoseconds * 1e-9
        for name in LIVE:
            old, new = field_value(self.cfg, name), field_value(cfg, name)
            if old != new:
                change = ParamChange(self.robot, self.engine.evaluations, name, old, new, now)
                self.param_changes_pub.publish(String(data=change.to_json()))
        apply_live(self.engine, cfg)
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
        if not self._progress_seen:  # else the count comes with the progress, at the boundary
            self.agent.remote_rejected = int(msg.data)

    def _on_inbox(self, convert, msg, kind: str) -> None:
        """
        Take in a broadcast from ``social/inbox/*`` if it passes the swarm's checks again.

        A malformed or out-of-range one (NaN fitness, wrong sizes, a stale counter) is counted
        in ``inbox_filter.rejected`` and dropped: it neither enters the inbox nor counts as
        delivered for the barrier, so it cannot raise at an evaluation boundary.
        """
        try:
            record = convert(msg)
            verdict = self.inbox_filter.check(record)
        except (ValueError, TypeError, OverflowError) as exc:
            self.inbox_filter.count_reject(kind, exc)
            verdict = Verdict.REJECTED
        if verdict is not Verdict.ACCEPTED:
            self.get_logger().warning(
                f"refused a broadcast on its social inbox ({self.inbox_filter.rejected_total} so "
                f"far): {short_repr(self.inbox_filter.last_reason, 200)}",
                throttle_duration_sec=2.0,
            )
            return
        self.inbox_received += 1
        self._accept(record)
        self._try_resume()

    def _on_progress(self, msg: SocialProgress) -> None:
        self._progress_seen = True
        if msg.heard >= self.heard:
            self.heard, self.forwarded = int(msg.heard), int(msg.forwarded)
            self.progress_rejected = int(msg.rejected)
        self._try_resume()

    def _ends_evaluation(self) -> bool:
        """Tell whether the next step ends an evaluation (its boundary takes in the inbox)."""
        cycle = self.agent.cycle
        return (0 if cycle.finished else cycle.steps) + 1 >= cycle.total_steps

    def _heard_all(self, count: int) -> bool:
        return self.heard >= count - self.lost_broadcasts and self.inbox_received >= self.forwarded

    def _must_wait(self, msg: Proximity) -> bool:
        """
        Tell whether this tick waits for the swarm (a social node in a process of its own).

        It waits when it ends an evaluation and that social node has not yet reported reading
        ``msg.broadcasts`` messages, or the engine has not yet received what it passed on.
        """
        if self.social is not None or msg.broadcasts == 0 or not self._ends_evaluation():
            return False
        if not self._progress_seen and self.progress_sub.get_publisher_count() == 0:
            return False  # no social node reports its reading: nothing to wait for
        return not self._heard_all(msg.broadcasts)

    def _try_resume(self) -> None:
        """Step a waiting tick once the swarm's broadcasts are in (or after delivery_timeout)."""
        msg = self._deferred
        if msg is None:
            return
        if not self._heard_all(msg.broadcasts):
            if time.monotonic() - self._deferred_since < self.delivery_timeout:
                return
            missing = max(msg.broadcasts - self.lost_broadcasts - self.heard, 0)
            self.inbox_received = max(self.inbox_received, self.forwarded)
            self._give_up(missing)
        self._deferred = None
        self._on_proximity(msg)

    def _give_up(self, missing: int) -> None:
        self.lost_broadcasts += missing
        self.lost_pub.publish(UInt32(data=min(self.lost_broadcasts, 2**32 - 1)))
        self.get_logger().warning(
            f"{missing} swarm broadcast(s) not heard within {self.delivery_timeout:g} s "
            f"({self.lost_broadcasts} so far): taken as lost; this run may differ from "
            "another with the same seed"
        )

    def _on_proximity(self, msg: Proximity) -> None:
        cmd = self._cmd
        if msg.tick == cmd.tick and self._stepped:  # a repeated tick: answer again, do not step
            self.send_wheels(cmd)
            return
        active = self.started and not self.agent.done and len(msg.values) == self.n_sensors
        if active and self._must_wait(msg):  # answered once the broadcasts are in
            if self._deferred is None or self._deferred.tick != msg.tick:
                self._deferred, self._deferred_since = msg, time.monotonic()
            return
        self._stepped = True
        cmd.stamp, cmd.tick = msg.stamp, msg.tick
        cmd.left = cmd.right = 0.0
        if active:
            if not self._swarm_seen and self.social is None and self._simulated():
                self._wait_for_social_node()
            self._swarm_seen = True
            self._swarm_count = msg.broadcasts
            if self._progress_seen:  # the social node's count as of the reading waited for
                self.agent.remote_rejected = self.progress_rejected
            self._raw[0] = msg.values
            motors, outcome = self.agent.step(self._raw, (msg.tick + 1) * self.T)
            cmd.left, cmd.right = float(motors[0, 0]), float(motors[0, 1])
            if outcome is not None:
                self._publish(outcome)
        cmd.broadcasts = self.sent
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

    def attach_social(self, social) -> None:
        """
        Composed with its social node (and a sim HAL) in one process: the delivery barrier.

        Broadcasts go out through ``social.send_now`` and come in through ``social.drain`` on this
        node's thread, straight into the inbox (see the module docstring); the inbox, rejects and
        progress topics are no longer read, and no tick waits to be resumed.
        """
        for sub in (*self.inbox_subs, self.rejected_sub, self.progress_sub):
            self.destroy_subscription(sub)
        self.destroy_timer(self.resume_timer)
        self.social = social
        social.attach_engine(self._accept)
        self.agent.before_take_in = self._delivery_barrier

    def _delivery_barrier(self) -> None:
        """Read the swarm until every broadcast the arena counted before this tick is heard."""
        social = self.social
        social.drain()
        want = self._swarm_count - self.lost_broadcasts
        if social.heard < want:
            deadline = time.monotonic() + self.delivery_timeout
            while social.heard < want and time.monotonic() < deadline:
                time.sleep(0.0002)
                social.drain()
            if social.heard < want:
                self._give_up(want - social.heard)
        self.agent.remote_rejected = social.rejected_total

    def _simulated(self) -> bool:
        """Tell whether this engine runs in the simulated arena (its composed HAL or sim time)."""
        return self.social is not None or self.get_clock().ros_time_is_active

    def _wait_for_social_node(self) -> None:
        """
        Before the first step: wait until the links with a social node of its own process match.

        The outbox, inbox and progress topics: a broadcast sent before would reach nobody, and
        the barrier would wait for it in vain. The swarm's own links are the social nodes' to
        check (``social/ready``, which the supervisor's start waits for).
        """
        deadline = time.monotonic() + max(self.delivery_timeout, 1.0)
        while time.monotonic() < deadline:
            if all(
                p.get_subscription_count() > 0 for p in (self.out_genome, self.out_memome)
            ) and all(s.get_publisher_count() > 0 for s in (*self.inbox_subs, self.progress_sub)):
                return
            time.sleep(0.01)
        self.get_logger().warning("the social node's topics are not all matched: starting anyway")

    def _publish(self, outcome) -> None:
        if (
            outcome.record is not None
        ):  # None: an individual's first evaluation outside its lifetime
            self.fitness_pub.publish(to_ros(outcome.record))
        social = self.social
        for b in outcome.broadcasts:
            msg = to_ros(b)
            if social is not None:
                social.send_now(msg)
            else:
                (self.out_genome if isinstance(b, GenomeBroadcast) else self.out_memome).publish(
                    msg
                )
            self.sent += 1
        if self.agent.done:
            self.get_logger().info(f"{self.robot}: all {self.cfg.evaluations} evaluations done")


def main(args=None) -> int:
    return run_node("engine", EngineNode, args)


if __name__ == "__main__":
    sys.exit(main())
