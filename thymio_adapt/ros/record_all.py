"""
``--record-all``: the supervisor also records what RViz shows.

``/tf``, ``/tf_static`` (every robot's, as tf2's recorder keeps 100), ``/clock``, the arena's walls
and robot markers, ``/diagnostics``, and of every robot its ``robot_description``,
``joint_states``, ``odom`` and proximity readings (``proximity/raw`` and the Range topics): what a
player needs to show the swarm moving in RViz or Foxglove from the bag alone.

Raw subscriptions straight into the run's :class:`~thymio_adapt.bags.bagio.BagRecorder` (no
deserialisation but of ``/clock``); every message is stamped with the latest ``/clock`` (run
time), like the records. Subscribing makes the arena and the HALs publish these topics, so a run
that records them is slower than one that does not.
"""

from __future__ import annotations

import struct

from rosgraph_msgs.msg import Clock
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Range
from thymio_adapt_msgs.msg import Proximity

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from thymio_adapt.ros import topics
from thymio_adapt.ros.visuals import (
    JOINT_STATES,
    LATCHED,
    ODOM,
    ODOM_QOS,
    ROBOT_DESCRIPTION,
    ROBOTS,
    TF,
    TF_QOS,
    TF_STATIC,
    WALLS,
    tf_message_type,
)

CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
TF_TYPE = "tf2_msgs/msg/TFMessage"
PROXIMITY_TYPE = "thymio_adapt_msgs/msg/Proximity"
RANGE_TYPE = "sensor_msgs/msg/Range"
#: /tf_static as tf2's own recorder takes it: every latched message of every robot (depth 100)
STATIC_RECORD_QOS = QoSProfile(
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)


#: where a message's own stamp is in its CDR bytes: right after the 4-byte encapsulation header
#: (a Header or a Time first), or after a sequence length too (a sequence of stamped elements)
STAMP_AT = {
    RANGE_TYPE: 4,
    PROXIMITY_TYPE: 4,
    "sensor_msgs/msg/JointState": 4,
    "nav_msgs/msg/Odometry": 4,
    "diagnostic_msgs/msg/DiagnosticArray": 4,
    TF_TYPE: 8,
    "visualization_msgs/msg/MarkerArray": 8,
}


def header_ns(msgtype: str, raw: bytes) -> int:
    """
    Return the message's own stamp [ns] from its CDR bytes (0 when it has none to read).

    The bag time of a recorded message is the latest /clock, which arrives every few ticks and
    best effort; a message must not be logged before its own header stamp, so the later of the
    two is used.
    """
    at = STAMP_AT.get(msgtype)
    if at is None or len(raw) < at + 8:
        return 0
    if at == 8 and int.from_bytes(raw[4:8], "little" if raw[1] else "big") == 0:
        return 0  # an empty sequence: no stamp
    sec, nanosec = struct.unpack_from("<iI" if raw[1] else ">iI", raw, at)
    return max(0, sec * 1_000_000_000 + nanosec)


def _type_name(cls) -> str:
    """``sensor_msgs/msg/JointState`` for the rosidl class ``JointState``."""
    package = cls.__module__.split(".")[0]
    return f"{package}/msg/{cls.__name__}"


class ExtraRecorder:
    """Subscriptions of ``--record-all`` on ``node``, written into ``recorder``."""

    def __init__(self, node, recorder, robots: list[str], model):
        self.recorder = recorder
        self.now_ns = 0
        self.count = 0
        self.subs = [
            node.create_subscription(
                Clock, topics.CLOCK, self._on_clock, topics.CONTROL_QOS, raw=True
            )
        ]
        TFMessage = tf_message_type()
        if TFMessage is not None:
            self.subs += [
                node.create_subscription(
                    TFMessage, TF, lambda b: self._write(TF, TF_TYPE, b), TF_QOS, raw=True
                ),
                node.create_subscription(
                    TFMessage,
                    TF_STATIC,
                    lambda b: self._write(TF_STATIC, TF_TYPE, b),
                    STATIC_RECORD_QOS,
                    raw=True,
                ),
            ]
        shared = [
            (MarkerArray, WALLS, LATCHED),
            (MarkerArray, ROBOTS, ODOM_QOS),
            (DiagnosticArray, topics.DIAGNOSTICS, TF_QOS),
        ]
        for r in robots:
            shared += [
                (String, topics.robot_topic(r, ROBOT_DESCRIPTION), LATCHED),
                (JointState, topics.robot_topic(r, JOINT_STATES), TF_QOS),
                (Odometry, topics.robot_topic(r, ODOM), ODOM_QOS),
            ]
        for cls, topic, qos in shared:
            msgtype = _type_name(cls)
            self.subs.append(
                node.create_subscription(
                    cls, topic, lambda b, t=topic, m=msgtype: self._write(t, m, b), qos, raw=True
                )
            )
        for r in robots:
            raw = topics.robot_topic(r, topics.PROXIMITY_RAW)
            self.subs.append(
                node.create_subscription(
                    Proximity,
                    raw,
                    lambda b, t=raw: self._write(t, PROXIMITY_TYPE, b),
                    topics.CONTROL_QOS,
                    raw=True,
                )
            )
            for name in model.sensor_names:
                t = topics.robot_topic(r, topics.proximity_topic(name))
                self.subs.append(
                    node.create_subscription(
                        Range,
                        t,
                        lambda b, t=t: self._write(t, RANGE_TYPE, b),
                        topics.SENSOR_QOS,
                        raw=True,
                    )
                )

    def _on_clock(self, raw: bytes) -> None:
        c = deserialize_message(raw, Clock).clock
        self.now_ns = c.sec * 1_000_000_000 + c.nanosec
        self._write(topics.CLOCK, CLOCK_TYPE, raw)

    def _write(self, topic: str, msgtype: str, raw: bytes) -> None:
        if self.recorder.is_open:
            self.recorder.write_raw(topic, msgtype, raw, max(self.now_ns, header_ns(msgtype, raw)))
            self.count += 1
