"""Topic names (from :mod:`thymio_adapt.names`) and the QoS profiles of the graph, in one place."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..names import (  # noqa: F401  (the graph's topic names, re-exported for the nodes)
    ARENA_TICK,
    CLOCK,
    CMD_VEL,
    DIAGNOSTICS,
    FITNESS,
    GENOME,
    INBOX_GENOME,
    INBOX_MEMOME,
    MEMOME,
    OUTBOX_GENOME,
    OUTBOX_MEMOME,
    PROXIMITY_RAW,
    REJECTED,
    SIM_WHEELS,
    START,
    STOP,
    WHEEL_TARGETS,
    proximity_topic,
    robot_topic,
)


def wall_clock():
    """
    Return a steady clock for watchdogs.

    They must fire even when simulated time stands still.
    """
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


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
