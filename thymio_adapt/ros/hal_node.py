"""HAL node: one robot's sensors and motors, simulated or real, behind the same topics.

Publishes ``proximity/<name>`` (``sensor_msgs/Range``, the names of the common ROS 2 Thymio
driver) and ``proximity/raw`` (``thymio_adapt_msgs/Proximity``, the 7 raw values with the control
tick); takes ``wheel_targets`` (``thymio_adapt_msgs/WheelTargets``, Thymio units) and ``cmd_vel``
(``geometry_msgs/Twist``).

Backends (parameter ``backend``):

- ``pybullet``: robot ``robot_name`` of the shared simulated arena (the ``arena`` node). Its row of
  each ``/arena/tick`` is passed on; the answer for that tick is the controller's
  ``wheel_targets``, or — with no controller attached, or when it is lost — the ``cmd_vel``
  command (zero when stale).
- ``thymio``: a real Thymio II through ``thymiodirect``/``tdmclient``
  (:mod:`thymio_adapt.hal.thymio_link`); sensors are read every ``control_period`` of wall time.

Safety: the motors go to zero when the node shuts down or when no command has come for
``controller_timeout`` seconds.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import Twist
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Range
from thymio_adapt_msgs.msg import ArenaTick, Proximity, WheelTargets

from ..records import N_SENSORS, SENSOR_NAMES
from ..world.ir_table import TABLE_DISTANCE, TABLE_VALUE
from . import topics
from .executors import make_executor, spin

#: Thymio speed units per m/s (1 mm/s ≈ 2.93 units, as the common ROS 2 Thymio driver uses)
UNITS_PER_MPS = 2930.0
WHEEL_AXIS = 0.0935  # m
MAX_UNITS = 500.0

# The monotone part of the IR response (≥ 1 cm), for raw value -> distance.
_MONO = slice(int(np.argmax(TABLE_VALUE)), None)
_D = np.asarray(TABLE_DISTANCE, dtype=float)[_MONO]
_V = np.asarray(TABLE_VALUE, dtype=float)[_MONO]


def raw_to_range(value: float) -> float:
    """Distance [m] for a raw reading by inverting the IR table; +inf when nothing is seen."""
    if value <= 0:
        return math.inf
    return float(np.interp(value, _V[::-1], _D[::-1]))


def twist_to_wheels(linear: float, angular: float) -> tuple[float, float]:
    """Differential-drive conversion of a Twist (m/s, rad/s) to Thymio wheel units."""
    left = (linear - angular * WHEEL_AXIS / 2.0) * UNITS_PER_MPS
    right = (linear + angular * WHEEL_AXIS / 2.0) * UNITS_PER_MPS
    return (float(np.clip(left, -MAX_UNITS, MAX_UNITS)), float(np.clip(right, -MAX_UNITS, MAX_UNITS)))


class HalNode(Node):
    def __init__(self, **kwargs):
        super().__init__("hal", **kwargs)
        self.backend = self.declare_parameter("backend", "pybullet").value
        self.control_period = float(self.declare_parameter("timing.control_period", 0.05).value)
        self.controller_timeout = float(self.declare_parameter("controller_timeout", 1.0).value)
        self.frame_prefix = self.declare_parameter("frame_prefix", "").value
        # In the lock-step arena, answer each tick with the controller's command for it (until it
        # is lost); false: answer at once with cmd_vel (driving by hand).
        wait = bool(self.declare_parameter("wait_for_controller", True).value)
        self.raw_pub = self.create_publisher(Proximity, topics.PROXIMITY_RAW, topics.CONTROL_QOS)
        self.range_pubs = [self.create_publisher(Range, topics.PROXIMITY[n], topics.SENSOR_QOS) for n in SENSOR_NAMES]
        self.create_subscription(WheelTargets, topics.WHEEL_TARGETS, self._on_targets, topics.CONTROL_QOS)
        self.create_subscription(Twist, topics.CMD_VEL, self._on_cmd_vel, topics.SENSOR_QOS)
        self._ranges = [self._range_msg(n) for n in SENSOR_NAMES]
        self._last_values: list[float] | None = None
        self.manual = (0.0, 0.0)
        self.manual_time = -math.inf
        self.attached = wait           # a controller answers the ticks and is not lost
        self.last_target_wall = -math.inf
        self.link = None
        if self.backend == "pybullet":
            self.wheels_pub = self.create_publisher(WheelTargets, topics.SIM_WHEELS, topics.CONTROL_QOS)
            index = int(self.declare_parameter("robot_index", 0).value)
            self.robot = self.declare_parameter("robot_name", "").value or f"thymio_{index}"
            self.row: int | None = None
            self.create_subscription(ArenaTick, topics.ARENA_TICK, self._on_sim_tick, topics.CONTROL_QOS)
            self.pending_tick: int | None = None
            self.pending_since = 0.0
            self.answered = WheelTargets(tick=2**64 - 1)  # last answer, re-sent on a repeated tick
            self.create_timer(0.05, self._watchdog_sim, clock=topics.wall_clock())
        elif self.backend == "thymio":
            from ..hal.thymio_link import connect

            kind = self.declare_parameter("link", "thymiodirect-tcp").value
            serial_port = self.declare_parameter("serial_port", "").value or None
            host = self.declare_parameter("host", "127.0.0.1").value
            port = int(self.declare_parameter("port", 0).value)
            timeout = float(self.declare_parameter("connect_timeout", 5.0).value)
            kw = {"serial_port": serial_port, "host": host, "timeout": timeout}
            if port:
                kw["port"] = port
            self.link = connect(kind, **kw)   # raises RobotUnavailable with a clear message
            self.tick = 0
            self.create_timer(self.control_period, self._on_robot_timer, clock=topics.wall_clock())
        else:
            raise ValueError(f"parameter backend: {self.backend!r}; allowed: pybullet, thymio")

    def _range_msg(self, name: str) -> Range:
        m = Range()
        m.header.frame_id = f"{self.frame_prefix}proximity_{name}_link"
        m.radiation_type = Range.INFRARED
        m.field_of_view = 0.3
        m.min_range = 0.0
        m.max_range = float(_D[-1])
        return m

    # -- sensor side -------------------------------------------------------------------------
    def publish_sensors(self, stamp, tick: int, values) -> None:
        msg = Proximity(stamp=stamp, tick=tick, values=list(values))
        self.raw_pub.publish(msg)
        if values != self._last_values:     # Range topics at the sensors' own refresh rate
            self._last_values = list(values)
            for pub, m, v in zip(self.range_pubs, self._ranges, values):
                m.header.stamp = stamp
                m.range = raw_to_range(v)
                pub.publish(m)

    # -- command side ------------------------------------------------------------------------
    def _on_cmd_vel(self, msg: Twist) -> None:
        self.manual = twist_to_wheels(msg.linear.x, msg.angular.z)
        self.manual_time = time.monotonic()
        if self.link is not None and not self.attached:
            self.link.set_wheel_targets(*self.manual)

    def _manual_command(self) -> tuple[float, float]:
        fresh = time.monotonic() - self.manual_time < self.controller_timeout
        return self.manual if fresh else (0.0, 0.0)

    def _on_targets(self, msg: WheelTargets) -> None:
        left, right = float(msg.left), float(msg.right)
        if not (math.isfinite(left) and math.isfinite(right)):
            self.get_logger().warning("non-finite wheel target ignored")
            return
        left, right = float(np.clip(left, -MAX_UNITS, MAX_UNITS)), float(np.clip(right, -MAX_UNITS, MAX_UNITS))
        if not self.attached:
            self.get_logger().info("controller attached")
        self.attached = True
        self.last_target_wall = time.monotonic()
        if self.link is not None:
            self.link.set_wheel_targets(left, right)
        elif self.pending_tick is not None and msg.tick == self.pending_tick:
            self._answer(left, right)

    # -- pybullet backend ----------------------------------------------------------------------
    def _on_sim_tick(self, msg: ArenaTick) -> None:
        if self.row is None:
            if self.robot not in msg.robots:
                self.get_logger().error(f"{self.robot} is not in the arena (robots: {list(msg.robots)})",
                                        throttle_duration_sec=5.0)
                return
            self.row = list(msg.robots).index(self.robot)
        if msg.tick == self.answered.tick:      # the arena repeats a tick whose answer it missed
            self.wheels_pub.publish(self.answered)
            return
        values = msg.proximity[self.row * N_SENSORS:(self.row + 1) * N_SENSORS]
        if len(values) != N_SENSORS:
            self.get_logger().error(f"arena sent {len(msg.proximity)} proximity values for {len(msg.robots)} robots")
            return
        self.pending_tick = msg.tick
        self.pending_since = time.monotonic()
        self.publish_sensors(msg.stamp, msg.tick, list(values))
        if not self.attached:
            self._answer(*self._manual_command())

    def _answer(self, left: float, right: float) -> None:
        self.answered = WheelTargets(tick=self.pending_tick, left=left, right=right)
        self.wheels_pub.publish(self.answered)
        self.pending_tick = None

    def _watchdog_sim(self) -> None:
        if (self.attached and self.pending_tick is not None
                and time.monotonic() - self.pending_since > self.controller_timeout):
            self.get_logger().warning(f"controller lost (no wheel_targets for tick {self.pending_tick}): "
                                      "motors to zero")
            self.attached = False
            self._answer(0.0, 0.0)

    # -- real robot backend ------------------------------------------------------------------
    def _on_robot_timer(self) -> None:
        values = [float(v) for v in self.link.read_proximity()]
        self.publish_sensors(self.get_clock().now().to_msg(), self.tick, values)
        self.tick += 1
        if self.attached and time.monotonic() - self.last_target_wall > self.controller_timeout:
            self.get_logger().warning("controller lost: motors to zero")
            self.attached = False
            self.link.stop()
        elif not self.attached:
            self.link.set_wheel_targets(*self._manual_command())

    def shutdown(self) -> None:
        """Motors to zero: the robot must not drive on without a controller."""
        if self.link is not None:
            self.link.close()
        elif self.pending_tick is not None:
            self._answer(0.0, 0.0)


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = HalNode()
        spin(make_executor(node))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # RobotUnavailable, bad backend: a clear message, no hang
        print(f"hal: {exc}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
