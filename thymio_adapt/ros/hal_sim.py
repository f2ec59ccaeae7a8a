"""
HAL backend ``sim``: the robot is one robot of the simulated arena (the ``arena`` node).

Whatever world backend the arena runs (``world.backend``: pybullet today), this robot's row of each
``/arena/tick`` is passed on as its sensors; the answer for that tick (``sim/wheels``) is the
controller's ``wheel_targets``, or -- with no controller attached, or when it is lost -- the
``cmd_vel`` command (zero when stale). A repeated tick is answered again, never stepped twice.

The delivery barrier (:mod:`.engine_node`): each tick's count of the swarm's broadcasts sent is
passed on to the controller in ``proximity/raw`` (``Proximity.broadcasts``), and the controller's
own count (``WheelTargets.broadcasts``) goes back to the arena in the answer.
"""

from __future__ import annotations

import time

from builtin_interfaces.msg import Time
from thymio_adapt_msgs.msg import ArenaTick, SimWheels

from thymio_adapt.names import robot_name
from thymio_adapt.ros import topics
from thymio_adapt.ros.params import declare


class SimBackend:
    name = "sim"

    def __init__(self, node):
        self.node = node
        self.wheels_pub = node.create_publisher(SimWheels, topics.SIM_WHEELS, topics.SIM_QOS)
        index = int(declare(node, "robot_index", 0, "index of this robot in the arena"))
        self.robot = declare(
            node, "robot_name", "", "robot name in the arena (default: thymio_<robot_index>)"
        ) or robot_name(index)
        self.row: int | None = None
        #: ticks per sensor refresh: the world refreshes the readings at ticks 0, k, 2k, ...
        self.refresh_ticks = max(1, round(node.sensor_period / node.control_period))
        # the lock-step topics as bytes: this robot's row read by offset (topics.ArenaTickReader)
        # and the answer written by topics.pack_wheels -- rosidl objects cost more than DDS here
        self.reader = topics.ArenaTickReader(self.robot, node.n_sensors)
        lockstep_dir = str(
            declare(
                node,
                "lockstep_dir",
                "",
                "directory of the shared-memory lock-step made by the swarm launcher (empty: "
                "ticks and answers over DDS)",
            )
        )
        #: the shared-memory lock-step (:mod:`.lockstep_shm`): this robot's row is its index
        self.shm = None
        if lockstep_dir:
            from thymio_adapt.ros.lockstep_shm import RobotSide

            self.shm = RobotSide(lockstep_dir, index, node.n_sensors, self._on_shm_wake)
            self.row = index
        else:
            node.create_subscription(
                ArenaTick, topics.ARENA_TICK, self._on_tick, topics.SIM_QOS, raw=True
            )
        #: the swarm's broadcasts sent before the current tick (the arena's sum of the answers)
        self.swarm_broadcasts = 0
        #: this robot's broadcasts sent so far, as its controller last reported them
        self.sent = 0
        self.pending_tick: int | None = None
        self.pending_stamp = (0, 0)
        self.pending_since = 0.0
        self.answered_tick = 2**64 - 1  # last answer, re-sent on a repeated tick
        self.answered: tuple = ()
        #: set_time(sec, nanosec) of this process's sim-time clocks (topics.clocks_from_ticks)
        self.on_time = None
        node.create_timer(0.05, self._watchdog, clock=topics.wall_clock())

    def _on_tick(self, raw: bytes) -> None:
        node = self.node
        got = self.reader.read(raw)
        if got is None:  # the first tick, or one of another layout: read it in full
            msg = self.reader.learn(raw)
            if self.robot not in msg.robots:
                node.get_logger().error(
                    f"{self.robot} is not in the arena (robots: {list(msg.robots)})",
                    throttle_duration_sec=5.0,
                )
                return
            self.row = list(msg.robots).index(self.robot)
            k = node.n_sensors
            if len(msg.proximity) != k * len(msg.robots):
                node.get_logger().error(
                    f"arena sent {len(msg.proximity)} proximity values for {len(msg.robots)} "
                    f"robots; this robot has {node.n_sensors} sensors"
                )
                return
            row = msg.proximity[self.row * k:(self.row + 1) * k]
            got = msg.stamp.sec, msg.stamp.nanosec, msg.tick, row, msg.broadcasts
        self._tick(*got)

    def _on_shm_wake(self) -> None:
        """
        Handle a tick signalled through shared memory (called on the lock-step's waiter thread).

        With the process's callback lock (:mod:`.callback_lock`, the robot process) it is handled
        right here, holding the lock; else it is handed to the node's executor.
        """
        node = self.node
        lock = node.callback_lock
        if lock is None:
            topics.post(node, self._on_shm_tick)
            return
        with lock:
            try:
                self._on_shm_tick()
            except Exception as exc:  # the waiter thread must live on (the arena resends)
                node.get_logger().error(
                    f"lock-step tick failed: {type(exc).__name__}: {str(exc)[:300]}",
                    throttle_duration_sec=2.0,
                )

    def _on_shm_tick(self) -> None:
        self._tick(*self.shm.read())

    def ready(self) -> None:
        """Tell the arena the controller is attached: the shared-memory lock-step may start."""
        if self.shm is not None:
            self.shm.set_ready()

    def _tick(self, sec: int, nanosec: int, tick: int, values, broadcasts: int = 0) -> None:
        node = self.node
        if tick == self.answered_tick:  # the arena repeats a tick whose answer it missed
            self._send(*self.answered)
            return
        if tick == self.pending_tick:  # re-sent while its answer is still awaited: a controller
            if node.local_controller is None:  # of its own process may have missed it
                self._sensors(sec, nanosec, tick, values)
            return
        if self.on_time is not None:
            self.on_time(sec, nanosec)
        self.pending_tick = tick
        self.pending_stamp = (sec, nanosec)
        if broadcasts > self.swarm_broadcasts:
            self.swarm_broadcasts = broadcasts
        self.pending_since = time.monotonic()
        self._sensors(sec, nanosec, tick, values)
        if not node.attached:
            self._answer(*node.manual_command())

    def _sensors(self, sec: int, nanosec: int, tick: int, values) -> None:
        """Pass the tick on as ``proximity/raw`` (to the controller), with the swarm's count."""
        self.node.publish_sensors(
            Time(sec=sec, nanosec=nanosec),
            tick,
            list(values),
            refresh=tick % self.refresh_ticks == 0,
            broadcasts=self.swarm_broadcasts,
        )

    def link_state(self):
        """/diagnostics: whether the arena's ticks reach this robot and the controller answers."""
        from diagnostic_msgs.msg import DiagnosticStatus

        values = {
            "robot": self.robot,
            "last_tick": str(self.answered_tick if self.answered else "none"),
            "lockstep": "shared memory" if self.shm is not None else "DDS",
        }
        if self.row is None:
            return (
                DiagnosticStatus.WARN,
                f"sim: waiting for the arena's ticks ({self.robot})",
                values,
            )
        if not self.node.attached:
            return (
                DiagnosticStatus.WARN,
                f"sim: {self.robot}, no controller (cmd_vel drives)",
                values,
            )
        return DiagnosticStatus.OK, f"sim: {self.robot} of the arena", values

    def on_targets(self, left: float, right: float, msg) -> None:
        if self.pending_tick is not None and msg.tick == self.pending_tick:
            if msg.broadcasts > self.sent:
                self.sent = int(msg.broadcasts)
            self._answer(left, right)

    def on_cmd_vel(self) -> None:
        pass  # taken at the next tick

    def _answer(self, left: float, right: float) -> None:
        self.answered_tick = self.pending_tick
        self.answered = (self.pending_stamp, self.pending_tick, left, right, self.sent)
        self._send(*self.answered)
        frames = self.node.frames
        frames.wheels_turned(left, right, self.node.control_period)
        if self.pending_tick is not None and self.pending_tick % self.refresh_ticks == 0:
            frames.publish_wheels(Time(sec=self.pending_stamp[0], nanosec=self.pending_stamp[1]))
        self.pending_tick = None

    def _send(self, stamp, tick: int, left: float, right: float, sent: int) -> None:
        if self.shm is not None:
            self.shm.answer(tick, left, right, sent)
        else:
            self.wheels_pub.publish(topics.pack_wheels(*stamp, tick, left, right, sent))

    def _watchdog(self) -> None:
        node = self.node
        if (
            node.attached
            and self.pending_tick is not None
            and time.monotonic() - self.pending_since > node.controller_timeout
        ):
            node.get_logger().warning(
                f"controller lost (no wheel_targets for tick {self.pending_tick}): "
                "motors to zero"
            )
            node.attached = False
            self._answer(0.0, 0.0)

    def shutdown(self) -> None:
        if self.pending_tick is not None:
            try:
                self._answer(0.0, 0.0)
            except Exception as e:  # context already shut down: the arena stops on its own
                import sys

                print(f"hal: could not send the final zero command: {e}", file=sys.stderr)
        if self.shm is not None:
            self.shm.close()
