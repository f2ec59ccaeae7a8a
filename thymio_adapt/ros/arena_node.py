"""
Simulated arena node: owns the one simulated world (``world.backend``) all simulated robots share.

Lock-step: after each tick it publishes ``/clock`` and one ``/arena/tick`` with every robot's
proximity readings, then waits until every live robot's ``sim/wheels`` for that tick is in before
stepping the physics. Results therefore do not depend on CPU load, and the world runs as fast as
the graph answers. Each answer also carries the robot's count of swarm broadcasts sent so far; the
sum goes out with the next tick, so a robot knows how many broadcasts it must have heard before it
takes in an instant's (the delivery barrier of :mod:`.engine_node`). A robot that does not answer
within ``tick_timeout`` wall seconds is declared lost: its wheels stop and the others go on
without it.
"""

from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from thymio_adapt_msgs.msg import ArenaTick, SimWheels

from thymio_adapt.names import ROBOT_PREFIX, robot_names
from thymio_adapt.running.seeding import world_rng
from thymio_adapt.ros import topics
from thymio_adapt.ros.control import RunControl
from thymio_adapt.ros.convert import to_time
from thymio_adapt.ros.executors import run_node
from thymio_adapt.ros.params import config_from_node, declare, declare_config
from thymio_adapt.ros.protocol import report_tick_stats


class ArenaNode(Node):

    def __init__(self, **kwargs):
        super().__init__("arena", **kwargs)
        declare_config(self)
        prefix = declare(self, "robot_prefix", ROBOT_PREFIX, "robots are <robot_prefix><index>")
        self.tick_timeout = float(
            declare(
                self,
                "tick_timeout",
                5.0,
                "wall seconds without a robot's wheel " "command before it is declared lost",
            )
        )
        self.resend_after = float(
            declare(
                self,
                "resend_after",
                0.5,
                "wall seconds before a tick whose " "answers are late is sent again",
            )
        )
        # /clock: every control tick while an outside tool (RViz, Foxglove, a recorder) listens;
        # the graph's own nodes (their sim-time clocks) need it only every clock_every ticks, and a
        # /clock per tick to all of them costs ~20 % of the graph's speed; the arena and the robot
        # processes set their clocks from the ticks (topics.clocks_from_ticks), so this is for the
        # supervisor and nodes run one per process
        self.clock_every = max(
            1,
            int(
                declare(
                    self,
                    "clock_every",
                    10,
                    "publish /clock at least every this "
                    "many control ticks (every tick while outside tools listen)",
                )
            ),
        )
        self.own_clock_subscribers = int(
            declare(
                self,
                "own_clock_subscribers",
                -1,
                "subscribers of /clock that belong to the graph (its nodes' "
                "sim-time clocks); more means an outside tool listens (-1: by node, at most one "
                "for each node of the graph)",
            )
        )
        self.cfg = config_from_node(self)
        from thymio_adapt.world import make_world

        self.robots = robot_names(self.cfg.robots, prefix)
        #: (namespace, name) of the graph's nodes: their own /clock subscription is no listener
        self.own_nodes = {("/", "arena"), ("/", "supervisor")} | {
            (f"/{r}", kind) for r in self.robots for kind in ("hal", "engine", "social")
        }
        self.world = make_world(
            self.cfg.world,
            self.cfg.robots,
            self.cfg.timing.control_period,
            world_rng(self.cfg.seed),
            self.cfg.robot_model(),
        )
        self.tick = 0
        self.alive = [True] * self.cfg.robots
        self.n_alive = self.cfg.robots
        self.commands: dict[int, tuple[float, float]] = {}
        #: each robot's count of swarm broadcasts sent, from its answers; their sum goes out with
        #: every tick, so each robot knows how many it must have heard (the delivery barrier)
        self.broadcasts = [0] * self.cfg.robots
        self.started = False  # start command received
        self.running = False  # ticking
        self.stopped = False
        self.done = False
        self.sent = self.resent = 0.0
        self.physics_seconds = 0.0
        self.clock_msgs = 0  # /clock messages published
        self.first_tick_wall: float | None = None
        self.last_tick_wall = 0.0
        self.start_deadline = float("inf")
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, topics.CONTROL_QOS)
        self.tick_pub = self.create_publisher(ArenaTick, topics.ARENA_TICK, topics.SIM_QOS)
        # both lock-step topics as bytes (topics.ArenaTickWire, topics.unpack_wheels): building and
        # reading rosidl objects cost more per tick than DDS does
        self.wheel_subs = [
            self.create_subscription(
                SimWheels,
                topics.robot_topic(r, topics.SIM_WHEELS),
                lambda raw, i=i: self._on_wheels(i, raw),
                topics.SIM_QOS,
                raw=True,
            )
            for i, r in enumerate(self.robots)
        ]
        # the lock-step through shared memory and pipes when the launcher made its directory
        # (lockstep_shm): same host, same determinism, a fraction of DDS's cost per tick
        self.lockstep_dir = str(
            declare(
                self,
                "lockstep_dir",
                "",
                "directory of the shared-memory lock-step made by the swarm launcher "
                "(empty: ticks and answers over DDS)",
            )
        )
        self.shm = None
        self._lock = threading.RLock()
        if self.lockstep_dir:
            from thymio_adapt.ros.lockstep_shm import ArenaSide

            # the waiter thread steps the world itself (one thread hop less per tick than
            # handing over to the executor); the lock keeps the watchdog out meanwhile
            # alive: this node's own list, so a robot declared lost is not awaited
            self.shm = ArenaSide(
                self.lockstep_dir,
                self.cfg.robots,
                self.world.read_proximity().shape[1],
                self._on_shm_answers,
                alive=self.alive,
            )
        # only commands with the run's id count (thymio_adapt.ros.control)
        self.control = RunControl(self, on_start=self._on_start, on_stop=self._on_stop)
        self._wire = topics.ArenaTickWire(self.robots, self.world.read_proximity().shape[1])
        # TF, odometry, markers for RViz/Foxglove (when watched)
        from thymio_adapt.ros.visuals import ArenaVisuals

        self._visuals_on = False
        self.visuals = ArenaVisuals(
            self, self.world, self.robots, self.cfg.robot_model(), self.cfg.timing.control_period
        )
        self.create_timer(0.1, self._on_watchdog, clock=topics.wall_clock())
        # this node's sim time from its own ticks, not from its /clock (topics.clocks_from_ticks)
        self._set_time = topics.clocks_from_ticks([self])
        how = "shared-memory lock-step" if self.shm is not None else "lock-step over DDS"
        self.get_logger().info(
            f"arena with {self.cfg.robots} robots ({how}), waiting for {topics.START}"
        )

    # -- callbacks ---------------------------------------------------------------------------
    def _on_start(self, detail: str) -> None:
        if not self.started:
            self.get_logger().info(f"start: {detail[:200]}")
        self.started = True

    def _on_stop(self, detail: str) -> None:
        self.get_logger().info(f"stop: {detail[:200]}")
        self.stopped = True

    def _on_wheels(self, i: int, raw: bytes) -> None:
        self._take(i, topics.unpack_wheels(raw))

    def _on_shm_answers(self) -> None:
        """
        Every live robot answered this tick through shared memory: take the answers.

        On the lock-step's waiter thread, under the lock the watchdog also takes.
        """
        with self._lock:
            try:
                self._take_shm_answers()
            except Exception as exc:  # the waiter thread must live on; the watchdog sees a stall
                self.get_logger().error(
                    f"lock-step error at tick {self.tick}: {type(exc).__name__}: {exc}",
                    throttle_duration_sec=2.0,
                )

    def _take_shm_answers(self) -> None:
        """Take the shared-memory answers of the live robots not yet in (the last one steps)."""
        for i in range(self.cfg.robots):
            if self.alive[i] and i not in self.commands:
                self._take(i, self.shm.answer(i))

    def _take(self, i: int, answer) -> None:
        """Robot i's (tick, left, right, broadcasts); the last answer of a tick steps the world."""
        if answer is None or not self.running or answer[0] != self.tick or not self.alive[i]:
            return
        _, left, right, sent = answer
        if sent > self.broadcasts[i]:
            self.broadcasts[i] = sent
        if math.isfinite(left) and math.isfinite(right):
            self.commands[i] = (left, right)
        if len(self.commands) >= self.n_alive and not self.waiting_for():
            try:
                self.advance()
            except Exception as exc:  # the world must not take the arena down silently
                self.get_logger().error(
                    f"physics step failed at tick {self.tick}: {type(exc).__name__}: {exc}"
                )
                self.done = True
                return
            self.publish_tick()

    def _on_watchdog(self) -> None:
        """
        Wall-clock housekeeping.

        Start, resend a tick whose answer is late, declare robots lost.
        """
        with self._lock:
            self._watchdog()

    def _watchdog(self) -> None:
        now = time.monotonic()
        if self.stopped or not any(self.alive):
            self.done = True
            return
        if not self.running:
            if self.shm is not None:
                connected = all(self.shm.ready())
            else:
                connected = self.tick_pub.get_subscription_count() >= len(
                    self.robots
                ) and all(s.get_publisher_count() > 0 for s in self.wheel_subs)
            if self.started and (connected or now > self.start_deadline):
                self.running = True
                self.publish_tick()
            elif not self.started:
                self.start_deadline = now + 10.0
            return
        if self.shm is not None:  # the answers that did come (the waiter posts only a full set)
            self._take_shm_answers()
        missing = self.waiting_for()
        if not missing:
            return
        if now - self.sent > self.tick_timeout:
            for i in missing:
                self.alive[i] = False
                self.n_alive -= 1
                self.get_logger().warning(
                    f"{self.robots[i]} sent no wheel command for tick {self.tick} within "
                    f"{self.tick_timeout} s: "
                    "declared lost, its wheels stop"
                )
            if any(self.alive):
                self.advance()
                self.publish_tick()
        elif now - self.resent > self.resend_after:  # a message may have been lost: ask again
            self.publish_tick(again=True)

    # -- lock-step -----------------------------------------------------------------------------
    def publish_tick(self, again: bool = False) -> None:
        """Every robot's sensors for the current tick (``again``: the same tick, re-sent)."""
        stamp = to_time(self.world.time)
        if not again and self._set_time is not None:
            self._set_time(stamp.sec, stamp.nanosec)
        if not again and (self._watched() or self.tick % self.clock_every == 0):
            self.clock_pub.publish(Clock(clock=stamp))
            self.clock_msgs += 1
        readings = np.ascontiguousarray(self.world.read_proximity(), dtype=np.float64)
        if self.shm is not None:
            if again:
                self.shm.renotify()
            self.shm.publish(self.tick, stamp.sec, stamp.nanosec, readings, sum(self.broadcasts))
        else:
            self.tick_pub.publish(
                self._wire.pack(
                    stamp.sec, stamp.nanosec, self.tick, readings, sum(self.broadcasts)
                )
            )
        # TF, odometry, markers: who listens is asked every 20 ticks (8 C calls; every tick they
        # were a tenth of the arena's time), and on those ticks publish() also forgets old poses
        if not again and self.tick % 20 == 0:
            self._visuals_on = self.visuals.wanted()
            self.visuals.publish(stamp)
        elif not again and self._visuals_on:
            self.visuals.publish(stamp)
        self.last_tick_wall = time.perf_counter()
        if self.first_tick_wall is None:
            self.first_tick_wall = self.last_tick_wall
        self.resent = time.monotonic()
        if not again:
            self.sent = self.resent

    def _watched(self) -> bool:
        """
        Tell whether an outside tool subscribes to /clock (checked every 20 ticks).

        Outside: a node not of the graph, or a second subscription of a graph node (the
        supervisor's ``record_all``).
        """
        if self.tick % 20 == 0:
            if self.own_clock_subscribers >= 0:
                count = self.clock_pub.get_subscription_count()
                self._outside = count > self.own_clock_subscribers
            else:
                seen = set()
                self._outside = False
                for info in self.get_subscriptions_info_by_topic(topics.CLOCK):
                    node = (info.node_namespace, info.node_name)
                    if node not in self.own_nodes or node in seen:
                        self._outside = True
                        break
                    seen.add(node)
        return getattr(self, "_outside", False)

    def waiting_for(self) -> list[int]:
        return [i for i, a in enumerate(self.alive) if a and i not in self.commands]

    def advance(self) -> None:
        t0 = time.perf_counter()
        speeds = np.zeros((self.cfg.robots, 2))
        for i, (left, right) in self.commands.items():
            speeds[i] = (left, right)
        self.world.set_wheel_speeds(speeds)
        self.world.step()
        self.commands.clear()
        self.tick += 1
        self.physics_seconds += time.perf_counter() - t0

    def tick_stats(self) -> str:
        """How the wall time of a tick splits into physics and the rest (DDS and the nodes)."""
        wall = (self.last_tick_wall - self.first_tick_wall) if self.tick > 0 else 0.0
        if self.tick == 0 or wall <= 0:
            return "TICKSTATS ticks=0"
        per_tick = wall / self.tick
        physics = self.physics_seconds / self.tick
        return (
            f"TICKSTATS ticks={self.tick} wall={wall:.3f} ms_per_tick={per_tick * 1e3:.3f} "
            f"physics_ms={physics * 1e3:.3f} physics_share={physics / per_tick:.3f} "
            f"rtf={self.world.time / wall:.1f} clock_msgs={self.clock_msgs}"
        )

    def destroy_node(self):
        if self.shm is not None:
            self.shm.close()
        self.world.close()
        return super().destroy_node()


def _report(node: ArenaNode) -> None:
    print(
        f"arena stopped at tick {node.tick} ({node.world.time:.1f} simulated s)", file=sys.stderr
    )
    report_tick_stats(node.get_logger(), node.tick_stats())


def main(args=None) -> int:
    return run_node("arena", ArenaNode, args, until=lambda node: node.done, on_exit=_report)


if __name__ == "__main__":
    sys.exit(main())
