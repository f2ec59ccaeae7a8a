"""
``--record-all``: the supervisor also records what RViz shows.

``/tf``, ``/tf_static``, ``/clock`` and every robot's proximity readings (``proximity/raw`` and the
Range topics).

Raw subscriptions straight into the run's :class:`~thymio_adapt.bags.bagio.BagRecorder` (no
deserialisation but of ``/clock``); every message is stamped with the latest ``/clock`` (run
time), like the records. Subscribing makes the arena and the HALs publish these topics, so a run
that records them is slower than one that does not.
"""

from __future__ import annotations

from rosgraph_msgs.msg import Clock
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Range
from thymio_adapt_msgs.msg import Proximity

from . import topics
from .visuals import STATIC_QOS, TF, TF_QOS, TF_STATIC, tf_message_type

CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
TF_TYPE = "tf2_msgs/msg/TFMessage"
PROXIMITY_TYPE = "thymio_adapt_msgs/msg/Proximity"
RANGE_TYPE = "sensor_msgs/msg/Range"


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
                    STATIC_QOS,
                    raw=True,
                ),
            ]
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
            self.recorder.write_raw(topic, msgtype, raw, self.now_ns)
            self.count += 1
