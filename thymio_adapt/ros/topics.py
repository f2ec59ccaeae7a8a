"""Topic names (from :mod:`thymio_adapt.names`) and the QoS profiles of the graph, in one place."""

from __future__ import annotations

import struct

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# the graph's topic names, re-exported for the nodes
from thymio_adapt.names import (  # noqa: F401
    ARENA_TICK,
    CLOCK,
    CMD_VEL,
    DIAGNOSTICS,
    FITNESS,
    GENOME,
    INBOX_GENOME,
    INBOX_MEMOME,
    LOST_BROADCASTS,
    MEMOME,
    OUTBOX_GENOME,
    OUTBOX_MEMOME,
    PARAM_CHANGES,
    PROXIMITY_RAW,
    REJECTED,
    SIM_WHEELS,
    SOCIAL_PROGRESS,
    SOCIAL_READY,
    START,
    STOP,
    WHEEL_TARGETS,
    proximity_topic,
    robot_topic,
)


def post(node, fn) -> None:
    """
    Run ``fn()`` on the thread of ``node``'s executor, in turn with its callbacks.

    From any thread (``create_task`` wakes the executor; rclpy's EventsExecutor has no guard
    conditions). Before the node is added to an executor there is nobody to run it: dropped.
    """
    executor = node.executor
    if executor is not None:
        executor.create_task(fn)


def wall_clock():
    """
    Return a steady clock for watchdogs.

    They must fire even when simulated time stands still.
    """
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def clocks_from_ticks(nodes):
    """
    Let the sim-time clocks of ``nodes`` follow the arena's ticks instead of ``/clock``.

    A process that sees every tick anyway (a robot's HAL, the arena) sets the time itself: each
    /clock subscription (rclpy's, one per node) cost a delivery and a wake-up of its executor
    thread, ~15 % of a robot process's time per tick with /clock every 10 ticks; and the time is
    now exact at every tick. Nodes without an active sim-time clock keep their clock. Returns
    ``set_time(sec, nanosec)``, or None when no node runs on sim time.
    """
    from rclpy.clock import ClockType
    from rclpy.time import Time

    clocks = []
    for node in nodes:
        clock = node.get_clock()
        if clock.clock_type != ClockType.ROS_TIME or not clock.ros_time_is_active:
            continue
        for sub in list(node.subscriptions):
            if sub.topic_name == CLOCK:
                node.destroy_subscription(sub)
        clocks.append(clock)
    if not clocks:
        return None

    def set_time(sec: int, nanosec: int) -> None:
        now = Time(seconds=sec, nanoseconds=nanosec, clock_type=ClockType.ROS_TIME)
        for clock in clocks:
            clock.set_ros_time_override(now)

    return set_time


#: robot control traffic (proximity/raw, wheel_targets): reliable, so any tool can listen
CONTROL_QOS = QoSProfile(
    depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST
)
#: the arena's lock-step traffic (/arena/tick, sim/wheels): best effort, ~10 % faster here than
#: reliable; a lost tick or answer is recovered by the arena's resend (a repeated tick is answered
#: again, never stepped twice), so nothing is lost from a run
SIM_QOS = QoSProfile(
    depth=50, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST
)
#: broadcasts and records: bursts must not drop (keep-last drops under bursts)
RECORD_QOS = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST
)
#: the swarm topics as a :class:`~.polled_reader.PolledReader` reads them: a short history (the
#: newest 200, 0.1 s at the default polling budget), so a flood's backlog is dropped, not queued
SWARM_HISTORY = 200
SWARM_READER_QOS = QoSProfile(
    depth=SWARM_HISTORY, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST
)
#: fitness records: kept by the publisher, so a tool that subscribes late with TRANSIENT_LOCAL
#: durability still gets the whole history (plain VOLATILE subscribers work too)
FITNESS_QOS = QoSProfile(
    depth=10000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
#: start / stop commands: late joiners still get them
LATCHED_QOS = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
#: sensor data for external tools
SENSOR_QOS = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST
)


# -- the lock-step messages on the wire ------------------------------------------------------
# /arena/tick and sim/wheels carry one message per robot and tick; building and reading them as
# rosidl Python objects (strings, checked setters) cost more than DDS itself, so the arena and the
# HAL write and read their CDR bytes directly (the same bytes rclpy's serialisation gives:
# test/ros/test_graph_speed_wire.py). Little-endian CDR: 4 bytes encapsulation, then the fields
# with each aligned to its size, counted from the end of the encapsulation.
_CDR_HEADER = b"\x00\x01\x00\x00"
#: ArenaTick's builtin_interfaces/Time stamp, uint64 tick, uint64 broadcasts (bytes 4..28)
_STAMP_TICK = struct.Struct("<iIQQ")
_NAMES_AT = 4 + _STAMP_TICK.size
#: SimWheels: encapsulation, stamp, tick, left, right, broadcasts
_WHEELS = struct.Struct("<4siIQddQ")


def pack_wheels(
    sec: int, nanosec: int, tick: int, left: float, right: float, broadcasts: int = 0
) -> bytes:
    """Return the serialised ``SimWheels`` of one answer."""
    return _WHEELS.pack(_CDR_HEADER, sec, nanosec, tick, left, right, broadcasts)


def unpack_wheels(raw: bytes) -> tuple[int, float, float, int] | None:
    """Return (tick, left, right, broadcasts) of a serialised ``SimWheels``; None if not one."""
    if len(raw) != _WHEELS.size or raw[:4] != _CDR_HEADER:
        return None
    _, _, _, tick, left, right, broadcasts = _WHEELS.unpack(raw)
    return tick, left, right, broadcasts


class ArenaTickWire:
    """
    Serialised ``ArenaTick`` of one arena: a template whose stamp, tick and readings change.

    The robot names (a constant of the run) are serialised once, by rclpy.
    """

    def __init__(self, robots, sensors: int):
        from rclpy.serialization import serialize_message
        from thymio_adapt_msgs.msg import ArenaTick

        self.count = len(robots) * sensors
        self.template = bytearray(
            serialize_message(ArenaTick(robots=list(robots), proximity=[0.0] * self.count))
        )
        self.offset = len(self.template) - 8 * self.count  # where the readings start

    def pack(self, sec: int, nanosec: int, tick: int, proximity, broadcasts: int = 0) -> bytes:
        """
        Return the bytes of one tick.

        ``proximity``: the float64 readings, row-major; ``broadcasts``: the swarm's sent count.
        """
        data = memoryview(proximity).cast("B")
        if data.nbytes != 8 * self.count:
            raise ValueError(f"{data.nbytes // 8} readings for a tick of {self.count}")
        buf = self.template
        _STAMP_TICK.pack_into(buf, 4, sec, nanosec, tick, broadcasts)
        buf[self.offset:] = data
        return bytes(buf)


class ArenaTickReader:
    """
    One robot's view of serialised ``ArenaTick`` messages: its row of readings, by offset.

    The layout (names, sizes) is learned from a message deserialised by rclpy (:meth:`learn`) if
    it holds this robot and ``sensors`` readings per robot in little-endian CDR; a message whose
    names or size differ is not read by offset (:meth:`read` returns None).
    """

    def __init__(self, robot: str, sensors: int):
        self.robot = robot
        self.sensors = sensors
        self.names = b""  # serialised robot names of the known layout
        self.size = -1

    def learn(self, raw: bytes):
        """Deserialise ``raw`` in full and learn its layout; return the ``ArenaTick``."""
        from rclpy.serialization import deserialize_message
        from thymio_adapt_msgs.msg import ArenaTick

        msg = deserialize_message(raw, ArenaTick)
        self.size = -1
        robots = list(msg.robots)
        k = self.sensors
        fits = self.robot in robots and len(msg.proximity) == k * len(robots)
        if fits and raw[:4] == _CDR_HEADER:
            first = len(raw) - 8 * len(msg.proximity)
            self.names = raw[_NAMES_AT:first]
            self.start = first + 8 * k * robots.index(self.robot)
            self.row = struct.Struct(f"<{k}d")
            self.size = len(raw)
        return msg

    def read(self, raw: bytes):
        """
        Return (sec, nanosec, tick, readings, broadcasts) of this robot; None for a new layout.

        Then :meth:`learn` tells what the message holds.
        """
        if len(raw) != self.size or raw[_NAMES_AT:_NAMES_AT + len(self.names)] != self.names:
            return None
        sec, nanosec, tick, broadcasts = _STAMP_TICK.unpack_from(raw, 4)
        return sec, nanosec, tick, self.row.unpack_from(raw, self.start), broadcasts
