"""
The HAL node's ``thymio`` backend as a real process, over DDS, against a FakeThymio.

The fake (the real Aseba protocol on 127.0.0.1) runs in this process; the HAL is started with
``python -m thymio_adapt.ros.hal_node`` and talked to from a probe node of this process: sensors
out (``proximity/raw``, ``proximity/center``), commands in (``wheel_targets``, ``cmd_vel``), the
safety stops (controller lost, SIGINT/SIGTERM) and the failures (no robot at start, robot lost
while running: the process ends, it never hangs).
"""

from __future__ import annotations

# DDS traffic stays on the loopback interface, on the session's own domain (conftest.py); the HAL
# subprocesses get the same environment.
import math  # noqa: E402
import os  # noqa: E402
import re  # noqa: E402
import signal  # noqa: E402
import socket  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import pytest  # noqa: E402

pytest.importorskip(
    "thymiodirect", reason="the robot link needs thymiodirect (pip install thymiodirect)"
)
pytest.importorskip(
    "thymio_adapt_msgs.msg", reason="thymio_adapt_msgs is not installed (pip install ./msg_defs)"
)

import rclpy  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import Range  # noqa: E402
from thymio_adapt_msgs.msg import Proximity, WheelTargets  # noqa: E402

from thymio_adapt.hardware.fake_thymio import FakeThymio  # noqa: E402
from thymio_adapt.ros import topics  # noqa: E402
from thymio_adapt.ros.hal_node import EXIT_ROBOT_LOST, raw_to_range  # noqa: E402

#: every test runs the HAL as a process against the fake robot
pytestmark = pytest.mark.slow

NS = "/thymio_7"
PROX = [0, 120, 2300, 4500, 7, 1000, 3999]
CONTROL_PERIOD = 0.05
CONTROLLER_TIMEOUT = 0.5
STARTUP = 20.0  # s: process start, connect and DDS discovery on a slow machine
LOG_FORMAT = "[{severity}] [{time}] [{name}]: {message}"  # the HAL's log lines (time: wall s)


def free_port() -> int:
    """Return a loopback port with nothing listening (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Hal:
    """A HAL subprocess; its stderr goes to a file (read with :meth:`stderr`)."""

    def __init__(self, port: int, log_path, *params: str):
        cmd = [
            sys.executable,
            "-m",
            "thymio_adapt.ros.hal_node",
            "--ros-args",
            "-r",
            f"__ns:={NS}",
            "-p",
            "backend:=thymio",
            "-p",
            "link:=thymiodirect-tcp",
            "-p",
            f"port:={port}",
            "-p",
            f"timing.control_period:={CONTROL_PERIOD}",
            "-p",
            f"controller_timeout:={CONTROLLER_TIMEOUT}",
            "-p",
            "connect_timeout:=3.0",
        ]
        for p in params:
            cmd += ["-p", p]
        self.log_path = log_path
        self._log = open(log_path, "w")
        env = dict(os.environ, PYTHONUNBUFFERED="1", RCUTILS_CONSOLE_OUTPUT_FORMAT=LOG_FORMAT)
        self.proc = subprocess.Popen(
            cmd,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.started = time.monotonic()

    def stderr(self) -> str:
        self._log.flush()
        return self.log_path.read_text()

    def wait(self, timeout: float) -> int | None:
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)
        self._log.close()


@pytest.fixture
def hals(tmp_path):
    """Start HAL processes: the fixture takes a port and params; all are killed at teardown."""
    started: list[Hal] = []

    def start(port: int, *params: str) -> Hal:
        hal = Hal(port, tmp_path / f"hal{len(started)}.log", *params)
        started.append(hal)
        return hal

    try:
        yield start
    finally:
        for hal in started:
            hal.kill()


@pytest.fixture
def fake():
    f = FakeThymio(proximity=PROX).start()
    try:
        yield f
    finally:
        f.stop()


class Probe:
    """This process's side of the graph: subscribes to the HAL's sensors, publishes commands."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node("hal_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.raw: list[tuple[float, Proximity]] = []
        self.center: list[Range] = []
        self.node.create_subscription(
            Proximity,
            f"{NS}/{topics.PROXIMITY_RAW}",
            lambda m: self.raw.append((time.monotonic(), m)),
            topics.CONTROL_QOS,
        )
        self.node.create_subscription(
            Range,
            f"{NS}/{topics.proximity_topic('center')}",
            self.center.append,
            topics.SENSOR_QOS,
        )
        self.targets_pub = self.node.create_publisher(
            WheelTargets, f"{NS}/{topics.WHEEL_TARGETS}", topics.CONTROL_QOS
        )
        self.cmd_pub = self.node.create_publisher(
            Twist, f"{NS}/{topics.CMD_VEL}", topics.SENSOR_QOS
        )
        self.last_command = -math.inf

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def spin_until(self, predicate, timeout: float, publish=None, period: float = 0.05) -> bool:
        """
        Spin until ``predicate()`` (False after ``timeout`` s).

        Calling ``publish()`` every ``period`` s meanwhile (a controller's command stream).
        """
        deadline = time.monotonic() + timeout
        next_pub = 0.0
        while time.monotonic() < deadline:
            now = time.monotonic()
            if publish is not None and now >= next_pub:
                publish()
                self.last_command = now
                next_pub = now + period
            self.executor.spin_once(timeout_sec=0.01)
            if predicate():
                return True
        return bool(predicate())

    def send_targets(self, left: float, right: float):
        return lambda: self.targets_pub.publish(WheelTargets(left=float(left), right=float(right)))

    def send_twist(self, linear: float, angular: float):
        msg = Twist()
        msg.linear.x = float(linear)
        msg.angular.z = float(angular)
        return lambda: self.cmd_pub.publish(msg)

    def latest_raw(self) -> list[float] | None:
        return list(self.raw[-1][1].values) if self.raw else None

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def probe():
    p = Probe()
    try:
        yield p
    finally:
        p.close()


def wait_ready(probe: Probe, hal: Hal) -> None:
    ok = probe.spin_until(lambda: probe.raw or hal.proc.poll() is not None, STARTUP)
    assert ok and hal.proc.poll() is None, f"the HAL published no proximity/raw:\n{hal.stderr()}"


def expected_units(linear: float, angular: float) -> tuple[int, int]:
    """Differential drive, computed here independently: 1 mm/s = 2.93 units, axis 0.0935 m."""
    left = (linear - angular * 0.0935 / 2) * 1000 * 2.93
    right = (linear + angular * 0.0935 / 2) * 1000 * 2.93
    return round(left), round(right)


# ------------------------------------------------------------------------------------------------


@pytest.mark.moment
def test_sensors_commands_safety_stops_and_sigint(fake, probe, hals):
    fake.set_variable("motor.left.target", 250)  # a robot left driving by a previous program
    fake.set_variable("motor.right.target", -250)
    hal = hals(fake.port)
    wait_ready(probe, hal)
    assert fake.wait_for(
        lambda f: f.motor_targets == (0, 0), 5.0
    ), "the HAL must stop the robot on connect"

    # -- sensors: the fake's values, every control period, Range on the center sensor
    assert probe.spin_until(lambda: probe.center, 10.0), "no proximity/center (Range) within 10 s"
    assert probe.latest_raw() == [float(v) for v in PROX]
    assert probe.center[-1].range == pytest.approx(raw_to_range(PROX[2]))
    assert 0.0 < probe.center[-1].range < probe.center[-1].max_range
    assert probe.center[-1].radiation_type == Range.INFRARED
    n0 = len(probe.raw)
    probe.spin_for(1.0)
    window = probe.raw[n0:]
    ticks = [m.tick for _, m in window]
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks))), "ticks must count up by one"
    rate = (len(window) - 1) / (window[-1][0] - window[0][0])
    assert 0.5 / CONTROL_PERIOD < rate < 1.5 / CONTROL_PERIOD, f"proximity/raw at {rate:.1f} Hz"

    new = [4000, 3000, 3500, 1000, 500, 250, 1]
    fake.set_proximity(new)
    assert probe.spin_until(lambda: probe.latest_raw() == [float(v) for v in new], 2.0)
    assert probe.spin_until(
        lambda: probe.center[-1].range == pytest.approx(raw_to_range(3500)), 2.0
    )
    assert probe.center[-1].range < raw_to_range(PROX[2]), "a higher reading is a nearer obstacle"

    # -- wheel_targets drive the motors, clipped at +-500
    assert probe.spin_until(
        lambda: fake.motor_targets == (120, -80), 5.0, probe.send_targets(120, -80)
    ), f"motors {fake.motor_targets}\n{hal.stderr()}"
    assert probe.spin_until(
        lambda: fake.motor_targets == (500, -500), 2.0, probe.send_targets(900, -1e4)
    )
    assert all(-500 <= w.values[0] <= 500 for w in fake.writes)

    # -- the controller stops: motors to zero after controller_timeout, not at once (timed from
    # the last command sent: the HAL got it no sooner)
    stopped = probe.last_command
    assert probe.spin_until(
        lambda: fake.motor_targets == (0, 0), CONTROLLER_TIMEOUT + 1.0
    ), (
        f"motors still {fake.motor_targets} {CONTROLLER_TIMEOUT + 1.0} s after the last "
        "wheel_targets"
    )
    assert (
        time.monotonic() - stopped > 0.6 * CONTROLLER_TIMEOUT
    ), "zeroed before the controller timed out"

    # -- cmd_vel (no wheel_targets recently): differential drive
    expected = expected_units(0.05, 0.5)
    assert expected == (78, 215)
    assert probe.spin_until(
        lambda: fake.motor_targets == expected, 3.0, probe.send_twist(0.05, 0.5)
    ), f"motors {fake.motor_targets}, expected {expected}"
    spin = expected_units(0.0, -1.2)
    assert spin[0] == -spin[1] > 100
    assert probe.spin_until(lambda: fake.motor_targets == spin, 2.0, probe.send_twist(0.0, -1.2))
    assert probe.spin_until(
        lambda: fake.motor_targets == (500, 500), 2.0, probe.send_twist(0.5, 0.0)
    ), "cmd_vel must be clipped at 500 units"
    stopped = probe.last_command
    assert probe.spin_until(
        lambda: fake.motor_targets == (0, 0), CONTROLLER_TIMEOUT + 1.0
    ), "cmd_vel went stale but the motors kept turning"
    assert time.monotonic() - stopped > 0.6 * CONTROLLER_TIMEOUT

    # -- wheel_targets take precedence over cmd_vel
    both = lambda: (probe.send_targets(-60, 60)(), probe.send_twist(0.1, 0.0)())  # noqa: E731
    assert probe.spin_until(lambda: fake.motor_targets == (-60, 60), 3.0, both)
    probe.spin_until(lambda: False, 0.3, both)
    assert fake.motor_targets == (-60, 60)

    # -- SIGINT while the controller still drives: exit 0, motors 0, link closed
    assert probe.spin_until(
        lambda: fake.motor_targets == (300, 310), 2.0, probe.send_targets(300, 310)
    )
    hal.proc.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    probe.spin_until(lambda: hal.proc.poll() is not None, 5.0, probe.send_targets(300, 310))
    code = hal.wait(0.1)
    assert code == 0, f"exit code {code} after SIGINT:\n{hal.stderr()}"
    assert time.monotonic() - t0 < 5.0
    assert fake.motor_targets == (0, 0), f"motors {fake.motor_targets} after SIGINT"
    assert fake.writes[-1].values[-1] == 0
    assert fake.wait_for(
        lambda f: f.connection_count == 0, 2.0
    ), "the HAL left its connection open"
    assert "Traceback" not in hal.stderr()


@pytest.mark.moment
def test_sigterm_stops_the_motors(fake, probe, hals):
    hal = hals(fake.port, "controller_timeout:=30.0")
    wait_ready(probe, hal)
    assert probe.spin_until(
        lambda: fake.motor_targets == (-333, 444), 5.0, probe.send_targets(-333, 444)
    )
    probe.spin_for(0.2)  # no command for a while: the long controller_timeout keeps them turning
    assert fake.motor_targets == (-333, 444)
    hal.proc.send_signal(signal.SIGTERM)
    code = hal.wait(5.0)
    assert code == 0, f"exit code {code} after SIGTERM:\n{hal.stderr()}"
    assert fake.motor_targets == (0, 0)


def test_nothing_listening_exits_quickly_with_a_clear_message(hals, tmp_path):
    port = free_port()
    hal = hals(port, "connect_timeout:=1.0")
    code = hal.wait(5.0)
    elapsed = time.monotonic() - hal.started
    out = hal.stderr()
    assert code is not None, f"the HAL still runs {elapsed:.1f} s after start without a robot"
    assert code != 0
    assert f"127.0.0.1:{port}" in out and "refused" in out, out
    assert "link:=thymiodirect-tcp" in out, out
    assert "Traceback" not in out, out
    message = [line for line in out.splitlines() if line.startswith("hal: ")]
    assert len(message) == 1, out


@pytest.mark.moment
@pytest.mark.parametrize("how", ["closed", "hung"])
def test_robot_lost_mid_run_ends_the_process(fake, probe, hals, how):
    # a hung robot is noticed when no prox.horizontal came for connect_timeout (the link's
    # stale_after)
    hal = hals(fake.port, "connect_timeout:=1.0")
    wait_ready(probe, hal)
    assert probe.spin_until(
        lambda: fake.motor_targets == (100, 100), 5.0, probe.send_targets(100, 100)
    )
    t0 = time.monotonic()
    if how == "closed":
        fake.stop()
    else:
        fake.responsive = False
    probe.spin_until(lambda: hal.proc.poll() is not None, 6.0, probe.send_targets(100, 100))
    code = hal.wait(0.1)
    out = hal.stderr()
    assert (
        code is not None
    ), f"the HAL still runs {time.monotonic() - t0:.1f} s after the robot was lost:\n{out}"
    assert code == EXIT_ROBOT_LOST, out
    assert "robot lost" in out
    assert "Traceback" not in out, out
    # proximity/raw stops with the robot: nothing stamped after the HAL noticed the loss (what
    # was still on its way once the process ended is taken in first, and checked too)
    lost = re.search(r"^\[ERROR\] \[(\d+\.\d+)\] \[[^]]*\]: robot lost", out, re.MULTILINE)
    assert lost, f"no 'robot lost' error line:\n{out}"
    probe.spin_for(0.3)
    last = max(m.stamp.sec + m.stamp.nanosec * 1e-9 for _, m in probe.raw)
    assert last <= float(lost.group(1)), (
        f"proximity/raw stamped {last - float(lost.group(1)):.3f} s after the robot was lost"
    )
