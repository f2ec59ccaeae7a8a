"""Topic names and QoS profiles of the graph, in one place."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..records import SENSOR_NAMES

# swarm-wide
GENOME = "/swarm/genome"
MEMOME = "/swarm/memome"
START = "/experiment/start"
STOP = "/experiment/stop"
CLOCK = "/clock"

# per robot (relative: resolved in the robot's namespace, e.g. /thymio_0/fitness)
FITNESS = "fitness"
PROXIMITY_RAW = "proximity/raw"
PROXIMITY = {name: f"proximity/{name}" for name in SENSOR_NAMES}
WHEEL_TARGETS = "wheel_targets"
CMD_VEL = "cmd_vel"
ARENA_TICK = "/arena/tick"         # arena -> HAL (pybullet backend): all robots' sensors
SIM_WHEELS = "sim/wheels"          # HAL -> arena
OUTBOX_GENOME = "social/outbox/genome"    # engine -> social node
OUTBOX_MEMOME = "social/outbox/memome"
INBOX_GENOME = "social/inbox/genome"      # social node -> engine (validated)
INBOX_MEMOME = "social/inbox/memome"
REJECTED = "social/rejected"              # running count of rejected broadcasts


def wall_clock():
    """A steady clock for watchdogs: they must fire even when simulated time stands still."""
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def robot_topic(robot: str, rel: str) -> str:
    return f"/{robot}/{rel}"


#: robot control traffic (proximity/raw, wheel_targets): reliable, so any tool can listen
CONTROL_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: the arena's lock-step traffic (/arena/tick, sim/wheels): best effort, ~10 % faster here than
#: reliable; a lost tick or answer is recovered by the arena's resend (a repeated tick is answered
#: again, never stepped twice), so nothing is lost from a run
SIM_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
#: broadcasts and records: bursts must not drop (keep-last drops under bursts)
RECORD_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: fitness records: kept by the publisher, so a tool that subscribes late with TRANSIENT_LOCAL
#: durability still gets the whole history (plain VOLATILE subscribers work too)
FITNESS_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
#: start / stop commands: late joiners still get them
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
#: sensor data for external tools
SENSOR_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
