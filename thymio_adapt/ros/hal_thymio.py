"""
HAL backend ``thymio``.

A real Thymio II through ``thymiodirect``/``tdmclient`` (:mod:`thymio_adapt.hardware.thymio_link`).

Sensors are read every ``timing.control_period`` of wall time (``proximity/raw`` every period
with a counter as tick; the Range topics when the values change, and at least once a second for
late subscribers). ``wheel_targets`` drive the motors; ``cmd_vel`` does when no ``wheel_targets``
came for ``controller_timeout`` s. Parameters: ``link`` (a
:data:`~thymio_adapt.hardware.thymio_link.KINDS` entry; default ``thymiodirect``: the robot on
USB, serial port auto-detected unless ``serial_port`` is set, or TCP when ``port`` is set),
``serial_port``, ``host``, ``port`` (0: the link's default), ``connect_timeout`` (s).
Odometry (``odom`` and TF ``<robot>/odom → <robot>/base_link``) is integrated from the wheel
speeds sent to the robot (the link reads no motor speeds); the link state goes to ``/diagnostics``.
Both links load the robot-side watchdog at connect (thymiodirect: its assembly; ``tdm``: its
Aseba source, compiled by the TDM): the robot zeroes its own motors 0.5 s after the last command,
so a killed HAL, a dropped link or a dead computer stops it.

No robot at start -> RobotUnavailable with a one-paragraph message; robot lost while running ->
error logged, publishing stops, motors to zero if the link still works, link closed, the node's
context shut down (``main`` exits with code 2).
"""

from __future__ import annotations

import math
import sys
import time

from thymio_adapt.ros import topics
from thymio_adapt.ros.params import declare

_RESEND = 0.2  # s: the current manual/zero command is re-sent this often (< the robot-side
# watchdog of 0.5 s, hardware.aseba_vm, which each command resets)


class ThymioBackend:
    name = "thymio"

    def __init__(self, node):
        from thymio_adapt.hardware.thymio_link import KINDS, RobotUnavailable, connect

        self.node = node
        self.link = None
        kind = declare(node, "link", "thymiodirect", "robot link: " + ", ".join(KINDS))
        serial_port = (
            declare(node, "serial_port", "", "serial port of the robot (empty: auto-detect)")
            or None
        )
        host = declare(node, "host", "127.0.0.1", "host of a TCP link") or "127.0.0.1"
        port = int(declare(node, "port", 0, "TCP port of the link (0: the link's default)"))
        timeout = node.number("connect_timeout", 5.0, "seconds to wait for the robot at start")
        if kind not in KINDS:
            raise ValueError(f"parameter link: {kind!r}; allowed: {', '.join(KINDS)}")
        if not 0 <= port <= 65535:
            raise ValueError(f"parameter port: {port} is not a TCP port (0: the link's default)")
        node.attached = False  # no controller yet: cmd_vel (zero when stale) drives
        self.tick = 0
        self._range_time = -math.inf
        self._sent_time = -math.inf
        self._manual_stale = True
        kw = {"serial_port": serial_port, "host": host, "timeout": timeout}
        if port:
            kw["port"] = port
        try:
            self.link = connect(kind, **kw)  # within ~timeout: a link or RobotUnavailable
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
                f"{node.get_fully_qualified_name()}: no Thymio II answered ({', '.join(used)}): "
                f"{exc} The HAL node exits without driving anything."
            ) from None
        self._robot_unavailable = RobotUnavailable
        node.get_logger().info(f"connected to {self.link.description}")
        self._drive(0.0, 0.0)  # whatever ran before, the robot starts standing still
        from thymio_adapt.ros.visuals import WheelOdometry

        self.odometry = WheelOdometry(node, node.model, node.frame_prefix)
        self.timer = node.create_timer(
            node.control_period, self._on_timer, clock=topics.wall_clock()
        )

    # -- commands ----------------------------------------------------------------------------
    def on_targets(self, left: float, right: float, msg) -> None:
        self._drive(left, right)

    def on_cmd_vel(self) -> None:
        self._manual_stale = False
        if not self.node.attached:
            self._drive(*self.node.manual)

    def _drive(self, left: float, right: float) -> None:
        """Send wheel targets to the robot; a lost robot ends the node (:meth:`_robot_lost`)."""
        if self.node.failure is not None or self.link is None:
            return
        try:
            self.link.set_wheel_targets(left, right)
        except self._robot_unavailable as exc:
            self._robot_lost(exc)
            return
        self._sent_time = time.monotonic()

    # -- sensors -----------------------------------------------------------------------------
    def _on_timer(self) -> None:
        node = self.node
        if node.failure is not None:
            return
        try:
            values = [float(v) for v in self.link.read_proximity()]
        except self._robot_unavailable as exc:
            self._robot_lost(exc)
            return
        now = time.monotonic()
        stamp = node.get_clock().now().to_msg()
        self.odometry.update(*self.link.last_targets, dt=node.control_period)
        self.odometry.publish(stamp)
        node.frames.wheels_turned(*self.link.last_targets, dt=node.control_period)
        if node.publish_sensors(
            stamp, self.tick, values, refresh=now - self._range_time >= node.sensor_period - 1e-3
        ):
            self._range_time = now
            node.frames.publish_wheels(stamp)
        self.tick += 1
        if node.attached and now - node.last_target_wall > node.controller_timeout:
            node.get_logger().warning(
                f"controller lost (no wheel_targets for {node.controller_timeout:g} s): "
                "motors to zero unless cmd_vel drives"
            )
            node.attached = False
            self._sent_time = -math.inf  # the manual command (zero when stale) goes out now
        if not node.attached:
            command = node.manual_command()
            stale = command == (0.0, 0.0) and now - node.manual_time >= node.controller_timeout
            if stale and not self._manual_stale and math.isfinite(node.manual_time):
                node.get_logger().warning(
                    f"no cmd_vel for {node.controller_timeout:g} s: motors to zero"
                )
                self._sent_time = -math.inf
            self._manual_stale = stale
            targets = tuple(node.model.clip_speed(v) for v in command)
            if (
                tuple(round(v) for v in targets) != tuple(self.link.last_targets)
                or now - self._sent_time >= _RESEND
            ):
                self._drive(*targets)

    def link_state(self):
        """/diagnostics: the link and whether a controller drives."""
        from diagnostic_msgs.msg import DiagnosticStatus

        link = self.link
        values = {"link": link.description if link is not None else "closed"}
        if link is None:
            return DiagnosticStatus.ERROR, "no link to the robot", values
        values["wheel_targets"] = " ".join(str(v) for v in link.last_targets)
        if not self.node.attached:
            return DiagnosticStatus.WARN, f"connected to {link.description}; no controller", values
        return DiagnosticStatus.OK, f"connected to {link.description}", values

    # -- failure and shutdown ------------------------------------------------------------------
    def _robot_lost(self, exc: BaseException) -> None:
        """
        Handle a robot that stopped answering.

        Stop publishing, motors to zero if the link still works, close the link and shut the node's
        context down (``main`` exits with EXIT_ROBOT_LOST).
        """
        node = self.node
        if node.failure is not None:
            return
        node.failure = str(exc)
        node.get_logger().error(f"robot lost, the HAL node stops: {exc}")
        timer = getattr(self, "timer", None)
        if timer is not None:
            timer.cancel()
        self._close_link()
        try:
            node.context.try_shutdown()  # ends spin() here and in a robot process
        except Exception as e:  # pragma: no cover - context already shut down
            node.get_logger().debug(f"context shutdown: {e}")

    def _close_link(self) -> None:
        link, self.link = self.link, None
        if link is None:
            return
        try:
            link.close()  # stops the motors if the robot still answers; releases the link anyway
        except Exception as e:
            print(f"hal: closing the robot link failed: {e}", file=sys.stderr)

    def shutdown(self) -> None:
        self._close_link()
