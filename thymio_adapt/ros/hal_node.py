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
  (:mod:`thymio_adapt.hal.thymio_link`); sensors are read every ``timing.control_period`` of wall
  time (``proximity/raw`` every period with a counter as tick; the Range topics when the values
  change, and at least once a second for late subscribers). ``wheel_targets`` drive the motors;
  ``cmd_vel`` does when no ``wheel_targets`` came for ``controller_timeout`` s. Parameters:
  ``link`` (a :data:`~thymio_adapt.hal.thymio_link.KINDS` entry; default ``thymiodirect``: the
  robot on USB, serial port auto-detected unless ``serial_port`` is set, or TCP when ``port`` is
  set), ``serial_port``, ``host``, ``port`` (0: the link's default), ``connect_timeout`` (s).

Safety: the motors go to zero when the node shuts down (SIGINT/SIGTERM included) or when no command
has come for ``controller_timeout`` seconds. ``thymio`` backend: no robot at start -> a one-paragraph
message on stderr, exit code 1 within ``connect_timeout``; robot lost while running -> error logged,
publishing stops, motors to zero if the link still works, link closed, the node's context shut down
and (``main``) exit code 2.
"""

from __future__ import annotations

import math
import signal
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import Twist
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Range
from thymio_adapt_msgs.msg import ArenaTick, Proximity, WheelTargets

from ..records import N_SENSORS, SENSOR_NAMES
from ..world.ir_table import TABLE_DISTANCE, TABLE_VALUE
from . import topics
from .executors import make_executor, spin

EXIT_NO_ROBOT = 1     # thymio backend: no robot at start (or a bad parameter)
EXIT_ROBOT_LOST = 2   # thymio backend: the robot stopped answering while running
_RANGE_REFRESH = 1.0  # s (thymio backend): Range topics are re-sent at least this often
_RESEND = 0.5         # s (thymio backend): the current manual/zero command is re-sent this often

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


_ANY_NUMBER = ParameterDescriptor(dynamic_typing=True)  # "-p connect_timeout:=2" must not fail as an int


class HalNode(Node):
    def __init__(self, **kwargs):
        super().__init__("hal", **kwargs)
        self.link = None
        #: set by EngineNode.attach_local when the engine runs in this process: called with each
        #: proximity/raw message (its answer comes back through on_wheel_targets)
        self.local_controller = None
        self.failure: str | None = None  # thymio backend: why the robot was lost
        try:
            self._setup()
        except BaseException:
            self.shutdown()
            self.destroy_node()
            raise

    def _number(self, name: str, default: float, *, positive: bool = True) -> float:
        value = self.declare_parameter(name, default, _ANY_NUMBER).value
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {name}: {value!r} is not a number") from None
        if positive and not (math.isfinite(value) and value > 0):
            raise ValueError(f"parameter {name}: must be a positive number of seconds, not {value!r}")
        return value

    def _setup(self) -> None:
        self.backend = self.declare_parameter("backend", "pybullet").value
        self.control_period = self._number("timing.control_period", 0.05)
        self.controller_timeout = self._number("controller_timeout", 1.0)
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
        if self.backend == "pybullet":
            self.wheels_pub = self.create_publisher(WheelTargets, topics.SIM_WHEELS, topics.SIM_QOS)
            index = int(self.declare_parameter("robot_index", 0).value)
            self.robot = self.declare_parameter("robot_name", "").value or f"thymio_{index}"
            self.row: int | None = None
            self.create_subscription(ArenaTick, topics.ARENA_TICK, self._on_sim_tick, topics.SIM_QOS)
            self.pending_tick: int | None = None
            self.pending_since = 0.0
            self.answered = WheelTargets(tick=2**64 - 1)  # last answer, re-sent on a repeated tick
            self.create_timer(0.05, self._watchdog_sim, clock=topics.wall_clock())
        elif self.backend == "thymio":
            self._setup_robot()
        else:
            raise ValueError(f"parameter backend: {self.backend!r}; allowed: pybullet, thymio")

    def _setup_robot(self) -> None:
        from ..hal.thymio_link import KINDS, RobotUnavailable, connect

        kind = self.declare_parameter("link", "thymiodirect").value
        serial_port = self.declare_parameter("serial_port", "").value or None
        host = self.declare_parameter("host", "127.0.0.1").value or "127.0.0.1"
        port = int(self.declare_parameter("port", 0).value)
        timeout = self._number("connect_timeout", 5.0)
        if kind not in KINDS:
            raise ValueError(f"parameter link: {kind!r}; allowed: {', '.join(KINDS)}")
        if not 0 <= port <= 65535:
            raise ValueError(f"parameter port: {port} is not a TCP port (0: the link's default)")
        self.attached = False   # no controller yet: cmd_vel (zero when stale) drives
        self.tick = 0
        self._range_time = -math.inf
        self._sent_time = -math.inf
        self._manual_stale = True
        kw = {"serial_port": serial_port, "host": host, "timeout": timeout}
        if port:
            kw["port"] = port
        try:
            self.link = connect(kind, **kw)   # within ~timeout: a link or RobotUnavailable
        except RobotUnavailable as exc:
            used = [f"link:={kind}"]
            if serial_port:
                used.append(f"serial_port:={serial_port}")
            if kind != "thymiodirect-serial" and (port or kind != "thymiodirect"):
                used.append(f"host:={host}")
            if port:
                used.append(f"port:={port}")
            used.append(f"connect_timeout:={timeout:g}")
            raise RobotUnavailable(
                f"{self.get_fully_qualified_name()}: no Thymio II answered ({', '.join(used)}): {exc} "
                "The HAL node exits without driving anything."
            ) from None
        self._robot_unavailable = RobotUnavailable
        self.get_logger().info(f"connected to {self.link.description}")
        self._drive(0.0, 0.0)   # whatever ran before, the robot starts standing still
        self.robot_timer = self.create_timer(self.control_period, self._on_robot_timer, clock=topics.wall_clock())

    def _range_msg(self, name: str) -> Range:
        m = Range()
        m.header.frame_id = f"{self.frame_prefix}proximity_{name}_link"
        m.radiation_type = Range.INFRARED
        m.field_of_view = 0.3
        m.min_range = 0.0
        m.max_range = float(_D[-1])
        return m

    # -- sensor side -------------------------------------------------------------------------
    def publish_sensors(self, stamp, tick: int, values, refresh: bool = False) -> bool:
        """Publish ``proximity/raw``, and the Range topics if the values changed (or ``refresh``).
        Returns whether the Range topics were published."""
        msg = Proximity(stamp=stamp, tick=tick, values=list(values))
        if self.local_controller is None or self.raw_pub.get_subscription_count():
            self.raw_pub.publish(msg)
        if self.local_controller is not None:   # an engine composed in this process
            self.local_controller(msg)
        if refresh or values != self._last_values:     # Range topics at the sensors' own refresh rate
            self._last_values = list(values)
            for pub, m, v in zip(self.range_pubs, self._ranges, values):
                if pub.get_subscription_count():        # nobody listening: no message to build
                    m.header.stamp = stamp
                    m.range = raw_to_range(v)
                    pub.publish(m)
            return True
        return False

    # -- command side ------------------------------------------------------------------------
    def _on_cmd_vel(self, msg: Twist) -> None:
        if not (math.isfinite(msg.linear.x) and math.isfinite(msg.angular.z)):
            self.get_logger().warning("non-finite cmd_vel ignored")
            return
        self.manual = twist_to_wheels(msg.linear.x, msg.angular.z)
        self.manual_time = time.monotonic()
        if self.backend == "thymio":
            self._manual_stale = False
            if not self.attached:
                self._drive(*self.manual)

    def _manual_command(self) -> tuple[float, float]:
        fresh = time.monotonic() - self.manual_time < self.controller_timeout
        return self.manual if fresh else (0.0, 0.0)

    def on_wheel_targets(self, msg: WheelTargets) -> None:
        """A wheel command, from the ``wheel_targets`` topic or from a composed engine."""
        self._on_targets(msg)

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
        if self.backend == "thymio":
            self._drive(left, right)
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
    def _drive(self, left: float, right: float) -> None:
        """Send wheel targets to the robot; a lost robot ends the node (:meth:`_robot_lost`)."""
        if self.failure is not None or self.link is None:
            return
        try:
            self.link.set_wheel_targets(left, right)
        except self._robot_unavailable as exc:
            self._robot_lost(exc)
            return
        self._sent_time = time.monotonic()

    def _on_robot_timer(self) -> None:
        if self.failure is not None:
            return
        try:
            values = [float(v) for v in self.link.read_proximity()]
        except self._robot_unavailable as exc:
            self._robot_lost(exc)
            return
        now = time.monotonic()
        if self.publish_sensors(self.get_clock().now().to_msg(), self.tick, values,
                                refresh=now - self._range_time >= _RANGE_REFRESH):
            self._range_time = now
        self.tick += 1
        if self.attached and now - self.last_target_wall > self.controller_timeout:
            self.get_logger().warning(f"controller lost (no wheel_targets for {self.controller_timeout:g} s): "
                                      "motors to zero unless cmd_vel drives")
            self.attached = False
            self._sent_time = -math.inf     # the manual command (zero when stale) goes out now
        if not self.attached:
            command = self._manual_command()
            stale = command == (0.0, 0.0) and now - self.manual_time >= self.controller_timeout
            if stale and not self._manual_stale and math.isfinite(self.manual_time):
                self.get_logger().warning(f"no cmd_vel for {self.controller_timeout:g} s: motors to zero")
                self._sent_time = -math.inf
            self._manual_stale = stale
            targets = tuple(float(np.clip(v, -MAX_UNITS, MAX_UNITS)) for v in command)
            if (tuple(round(v) for v in targets) != tuple(self.link.last_targets)
                    or now - self._sent_time >= _RESEND):
                self._drive(*targets)

    def _robot_lost(self, exc: BaseException) -> None:
        """The robot stopped answering: stop publishing, motors to zero if the link still works,
        close the link and shut the node's context down (``main`` exits with EXIT_ROBOT_LOST)."""
        if self.failure is not None:
            return
        self.failure = str(exc)
        self.get_logger().error(f"robot lost, the HAL node stops: {exc}")
        timer = getattr(self, "robot_timer", None)
        if timer is not None:
            timer.cancel()
        self._close_link()
        try:
            self.context.try_shutdown()     # ends spin() here and in a robot process
        except Exception as e:  # pragma: no cover - context already shut down
            self.get_logger().debug(f"context shutdown: {e}")

    def _close_link(self) -> None:
        link, self.link = self.link, None
        if link is None:
            return
        try:
            link.close()    # stops the motors if the robot still answers; releases the link anyway
        except Exception as e:
            print(f"hal: closing the robot link failed: {e}", file=sys.stderr)

    def shutdown(self) -> None:
        """Motors to zero: the robot must not drive on without a controller. Safe to call more than
        once, and on a node whose construction failed."""
        if getattr(self, "backend", None) == "thymio":
            self._close_link()
        elif getattr(self, "pending_tick", None) is not None:
            try:
                self._answer(0.0, 0.0)
            except Exception as e:  # context already shut down: the arena stops on its own
                print(f"hal: could not send the final zero command: {e}", file=sys.stderr)


def main(args=None) -> int:
    """Run one HAL node. Exit code 0 on SIGINT/SIGTERM, EXIT_NO_ROBOT (1) when no robot answers at
    start or a parameter is bad, EXIT_ROBOT_LOST (2) when the robot is lost while running."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = HalNode()
        spin(make_executor(node), until=lambda: node.failure is not None)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # RobotUnavailable, bad parameter: a clear message, no hang
        print(f"hal: {exc}", file=sys.stderr)
        code = EXIT_NO_ROBOT
    finally:
        # a second Ctrl-C must not interrupt stopping the motors (close() is bounded)
        previous = _ignore_signals()
        try:
            if node is not None:
                node.shutdown()
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            _restore_signals(previous)
    if node is not None and node.failure is not None:
        print(f"hal: robot lost: {node.failure}", file=sys.stderr)
        code = EXIT_ROBOT_LOST
    return code


def _ignore_signals() -> dict:
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):  # not the main thread
            pass
    return previous


def _restore_signals(previous: dict) -> None:
    # None: the handler was rclpy's (C), uninstalled by rclpy.try_shutdown; back to Python's own
    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    for sig, handler in previous.items():
        try:
            signal.signal(sig, handler if handler is not None else defaults[sig])
        except (ValueError, OSError, TypeError):
            pass


if __name__ == "__main__":
    sys.exit(main())
