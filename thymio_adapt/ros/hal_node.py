"""
HAL node: one robot's sensors and motors, simulated or real, behind the same topics.

Publishes ``proximity/<name>`` (``sensor_msgs/Range``: the names, field of view and limits of the
common Thymio driver, frames ``<robot>/proximity_<name>_link``) and ``proximity/raw``
(``thymio_adapt_msgs/Proximity``, the raw values with the control tick); takes ``wheel_targets``
(``thymio_adapt_msgs/WheelTargets``, the robot's speed units) and ``cmd_vel``
(``geometry_msgs/Twist``, converted by the robot model). For RViz and Foxglove (:mod:`.visuals`):
the robot's URDF (``robot_description``, latched), its sensor frames on ``/tf_static``, and its
link state on ``/diagnostics`` (once a second).

The node holds what both kinds of robot share (topics, command checks, the manual command, the
safety stops); a backend (parameter ``backend``, :data:`BACKENDS`) connects it to a robot:

- ``sim`` (:mod:`.hal_sim`): robot ``robot_name`` of the simulated arena (the ``arena`` node,
  whatever world it runs); ``pybullet``, its old name, is still accepted;
- ``thymio`` (:mod:`.hal_thymio`): a real Thymio II (:mod:`thymio_adapt.hardware.thymio_link`).

Safety: the motors go to zero when the node shuts down (SIGINT/SIGTERM included) or when no command
has come for ``controller_timeout`` seconds. ``thymio`` backend: no robot at start -> a
one-paragraph message on stderr, exit code 1 within ``connect_timeout``; robot lost while running
-> error logged, publishing stops, motors to zero if the link still works, link closed, the node's
context shut down and (``main``) exit code 2. Every parameter is read once at start (read-only).
"""

from __future__ import annotations

import math
import signal
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Range
from thymio_adapt_msgs.msg import Proximity, WheelTargets

from thymio_adapt.robots import robot_model
from thymio_adapt.robots.model import RobotModel
from thymio_adapt.robots.thymio import THYMIO
from thymio_adapt.ros import topics
from thymio_adapt.ros.callback_lock import LockedCallbacks
from thymio_adapt.ros.executors import ignore_signals, make_executor, spin
from thymio_adapt.ros.lifeline import exit_deadline
from thymio_adapt.ros.params import declare
from thymio_adapt.ros.visuals import RobotFrames, frame_prefix

#: Range limits and field of view of the common Thymio driver (ros-aseba thymio_driver):
#: readings are reported within [RANGE_MIN, RANGE_MAX], +inf when nothing is seen
RANGE_MIN = 0.0215
RANGE_MAX = 0.14
FIELD_OF_VIEW = 0.3

#: wall seconds between two looks at who listens to the sensor topics (a C call per topic: asked
#: every reading, they were a tenth of the robot process's time per lock-step tick)
LISTENERS_REFRESH = 0.05

EXIT_NO_ROBOT = 1  # thymio backend: no robot at start (or a bad parameter)
EXIT_ROBOT_LOST = 2  # thymio backend: the robot stopped answering while running


def _sim(node):
    from thymio_adapt.ros.hal_sim import SimBackend

    return SimBackend(node)


def _thymio(node):
    from thymio_adapt.ros.hal_thymio import ThymioBackend

    return ThymioBackend(node)


#: backends by parameter value
BACKENDS = {"sim": _sim, "thymio": _thymio}
#: old names still accepted
ALIASES = {"pybullet": "sim"}


def raw_to_range(value: float) -> float:
    """
    Distance [m] for a raw Thymio reading by inverting the IR table.

    +inf when nothing is seen.
    """
    return THYMIO.raw_to_range(value)


def twist_to_wheels(linear: float, angular: float) -> tuple[float, float]:
    """Differential-drive conversion of a Twist (m/s, rad/s) to Thymio wheel units."""
    return THYMIO.twist_to_wheels(linear, angular)


class HalNode(LockedCallbacks, Node):

    def __init__(self, **kwargs):
        super().__init__("hal", **kwargs)
        self.impl = None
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

    def number(
        self, name: str, default: float, description: str, *, positive: bool = True
    ) -> float:
        """
        Declare a read-only number parameter.

        "-p connect_timeout:=2" must not fail as an int.
        """
        value = declare(self, name, default, description, dynamic=True)
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {name}: {value!r} is not a number") from None
        if positive and not (math.isfinite(value) and value > 0):
            raise ValueError(
                f"parameter {name}: must be a positive number of seconds, not {value!r}"
            )
        return value

    def _setup(self) -> None:
        backend = declare(
            self,
            "backend",
            "sim",
            "sim: a robot of the simulated arena node; thymio: a real "
            "Thymio II (pybullet: old name of sim)",
        )
        if ALIASES.get(backend, backend) not in BACKENDS:
            raise ValueError(f"parameter backend: {backend!r}; allowed: {', '.join(BACKENDS)}")
        self.backend = ALIASES.get(backend, backend)
        self.model = robot_model(
            declare(self, "robot", "thymio", "robot model (thymio_adapt.robots)")
        )
        self.n_sensors = self.model.n_sensors
        # the model's bounds by min/max: its clip_speed (np.clip on a scalar) costs more than the
        # rest of a wheel command; a model with a clip_speed of its own keeps it
        self.max_speed = (
            float(self.model.max_speed_units)
            if type(self.model).clip_speed is RobotModel.clip_speed
            else None
        )
        self.control_period = self.number(
            "timing.control_period", 0.05, "sensor read period of a real robot [s]"
        )
        self.sensor_period = self.number(
            "world.sensor_period",
            0.1,
            "how often the proximity sensors refresh [s] (Thymio firmware: 0.1): the period of "
            "the Range topics",
        )
        self.controller_timeout = self.number(
            "controller_timeout",
            1.0,
            "seconds without wheel_targets "
            "before the controller counts as lost (motors to zero)",
        )
        self.frame_prefix = declare(
            self,
            "frame_prefix",
            frame_prefix(self.get_namespace()),
            "prefix of the robot's frame ids (default: the namespace, e.g. "
            "'thymio_0/' for /thymio_0)",
        )
        # In the lock-step arena, answer each tick with the controller's command for it (until it
        # is lost); false: answer at once with cmd_vel (driving by hand).
        wait = bool(
            declare(
                self,
                "wait_for_controller",
                True,
                "sim: answer each tick with the controller's "
                "command (false: with cmd_vel, driving by hand)",
            )
        )
        self.raw_pub = self.create_publisher(Proximity, topics.PROXIMITY_RAW, topics.CONTROL_QOS)
        self.range_pubs = [
            self.create_publisher(Range, topics.proximity_topic(n), topics.SENSOR_QOS)
            for n in self.model.sensor_names
        ]
        self.create_subscription(
            WheelTargets, topics.WHEEL_TARGETS, self._on_targets, topics.CONTROL_QOS
        )
        self.create_subscription(Twist, topics.CMD_VEL, self._on_cmd_vel, topics.SENSOR_QOS)
        self._ranges = [self._range_msg(n) for n in self.model.sensor_names]
        self._listeners_until = -math.inf  # when to look again who listens (LISTENERS_REFRESH)
        self._raw_heard = True
        self._range_heard = [True] * len(self.range_pubs)
        self.manual = (0.0, 0.0)
        self.manual_time = -math.inf
        self.attached = wait  # a controller answers the ticks and is not lost
        self.last_target_wall = -math.inf
        self.frames = RobotFrames(self, self.model, self.frame_prefix)
        self.ticks = 0  # sensor readings published
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.impl = BACKENDS[self.backend](self)
        self.create_timer(1.0, self.publish_diagnostics, clock=topics.wall_clock())

    def _range_msg(self, name: str) -> Range:
        m = Range()
        m.header.frame_id = f"{self.frame_prefix}proximity_{name}_link"
        m.radiation_type = Range.INFRARED
        m.field_of_view = FIELD_OF_VIEW
        m.min_range = RANGE_MIN
        m.max_range = max(RANGE_MAX, self.model.ir_max_range)
        return m

    def to_range(self, value: float) -> float:
        """Range [m] of a raw reading within the message's limits (+inf: nothing seen)."""
        d = self.model.raw_to_range(value)
        return d if math.isinf(d) else min(max(d, RANGE_MIN), self._ranges[0].max_range)

    # -- link state ----------------------------------------------------------------------------
    def link_state(self) -> tuple[int, str, dict[str, str]]:
        """(level, message, values) of the HAL's link, for ``/diagnostics``."""
        values = {
            "backend": self.backend,
            "controller_attached": str(self.attached).lower(),
            "readings": str(self.ticks),
        }
        if self.failure is not None:
            return DiagnosticStatus.ERROR, f"robot lost: {self.failure}", values
        state = getattr(self.impl, "link_state", None)
        if state is not None:
            level, message, extra = state()
            values.update(extra)
            return level, message, values
        return DiagnosticStatus.OK, "running", values

    def publish_diagnostics(self) -> None:
        level, message, values = self.link_state()
        status = DiagnosticStatus(
            level=level,
            name=f"{self.get_fully_qualified_name()}: link",
            message=message,
            hardware_id=self.frame_prefix.rstrip("/") or "robot",
            values=[KeyValue(key=k, value=v) for k, v in sorted(values.items())],
        )
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)

    # -- sensor side -------------------------------------------------------------------------
    def publish_sensors(
        self, stamp, tick: int, values, refresh: bool = False, broadcasts: int = 0
    ) -> bool:
        """
        Publish ``proximity/raw``, and with ``refresh`` the Range topics.

        The backend passes ``refresh`` once every sensor period (``world.sensor_period``), so the
        Range topics come at the sensors' own rate whether or not a value changed, as the Thymio
        driver publishes at every sensor event. ``broadcasts``: the arena's swarm count of the
        tick. Returns whether the Range topics were published.
        """
        msg = Proximity(stamp=stamp, tick=tick, values=list(values), broadcasts=broadcasts)
        self.ticks += 1
        now = time.monotonic()
        if now >= self._listeners_until:
            self._listeners_until = now + LISTENERS_REFRESH
            self._raw_heard = self.raw_pub.get_subscription_count() > 0
            self._range_heard = [p.get_subscription_count() > 0 for p in self.range_pubs]
        if self.local_controller is None or self._raw_heard:
            self.raw_pub.publish(msg)
        if self.local_controller is not None:  # an engine composed in this process
            self.local_controller(msg)
        if refresh:
            for pub, m, v, heard in zip(self.range_pubs, self._ranges, values, self._range_heard):
                if heard:  # nobody listening: no message to build
                    m.header.stamp = stamp
                    m.range = self.to_range(v)
                    pub.publish(m)
            return True
        return False

    # -- command side ------------------------------------------------------------------------
    def _on_cmd_vel(self, msg: Twist) -> None:
        if not (math.isfinite(msg.linear.x) and math.isfinite(msg.angular.z)):
            self.get_logger().warning("non-finite cmd_vel ignored")
            return
        self.manual = self.model.twist_to_wheels(msg.linear.x, msg.angular.z)
        self.manual_time = time.monotonic()
        self.impl.on_cmd_vel()

    def manual_command(self) -> tuple[float, float]:
        fresh = time.monotonic() - self.manual_time < self.controller_timeout
        return self.manual if fresh else (0.0, 0.0)

    def on_wheel_targets(self, msg: WheelTargets) -> None:
        """Take a wheel command, from the ``wheel_targets`` topic or from a composed engine."""
        self._on_targets(msg)

    def _on_targets(self, msg: WheelTargets) -> None:
        left, right = float(msg.left), float(msg.right)
        if not (math.isfinite(left) and math.isfinite(right)):
            self.get_logger().warning("non-finite wheel target ignored")
            return
        limit = self.max_speed
        if limit is None:
            left, right = self.model.clip_speed(left), self.model.clip_speed(right)
        else:
            left, right = min(max(left, -limit), limit), min(max(right, -limit), limit)
        if not self.attached:
            self.get_logger().info("controller attached")
        self.attached = True
        self.last_target_wall = time.monotonic()
        self.impl.on_targets(left, right, msg)

    def shutdown(self) -> None:
        """
        Motors to zero: the robot must not drive on without a controller.

        Safe to call more than once, and on a node whose construction failed.
        """
        if getattr(self, "impl", None) is not None:
            self.impl.shutdown()


def main(args=None) -> int:
    """
    Run one HAL node.

    Exit code 0 on SIGINT/SIGTERM, EXIT_NO_ROBOT (1) when no robot answers at start or a parameter
    is bad, EXIT_ROBOT_LOST (2) when the robot is lost while running.
    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = HalNode()
        executor = make_executor(node)
        if hasattr(node.impl, "ready"):
            node.impl.ready()  # no engine composed: cmd_vel or wheel_targets answer the ticks
        spin(executor, until=lambda: node.failure is not None)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # RobotUnavailable, bad parameter: a clear message, no hang
        print(f"hal: {exc}", file=sys.stderr)
        code = EXIT_NO_ROBOT
    finally:
        # a second Ctrl-C must not interrupt stopping the motors (close() is bounded)
        previous = ignore_signals()
        try:
            if node is not None:
                node.shutdown()
                lost = node.failure is not None
                exit_deadline(code=EXIT_ROBOT_LOST if lost else code)  # teardown can deadlock
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            _restore_signals(previous)
    if node is not None and node.failure is not None:
        print(f"hal: robot lost: {node.failure}", file=sys.stderr)
        code = EXIT_ROBOT_LOST
    return code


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
