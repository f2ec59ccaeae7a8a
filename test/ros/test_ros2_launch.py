"""
The package driven by the real Jazzy tools: `ros2 launch`, `ros2 run`, `ros2 param`, `ros2 topic`.

``tools/setup-venv`` builds ros2cli, launch and launch_ros from their unmodified Jazzy sources into
.venv when ``../shared/vendor/ros2-jazzy`` holds them, and makes .venv an ament prefix holding
thymio_adapt; ``tools/ros-env`` is the environment a user sources. Without those tools the tests
skip and say why. Each launch runs in a ROS domain of its own, discovery on this host, logs in a
temporary folder (nothing in the home directory).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

VENV = Path(sys.prefix)
ROS2 = VENV / "bin" / "ros2"

pytestmark = [
    pytest.mark.slow,  # every test drives the real Jazzy tools over a swarm of processes
    pytest.mark.skipif(
        not ROS2.exists(),
        reason="no ros2 CLI in the venv: tools/setup-venv builds it from ../shared/vendor/"
        "ros2-jazzy when that folder is there",
    ),
]

#: the swarm launcher's protocol lines (thymio_adapt.ros.protocol), for it alone
PROTOCOL = re.compile(r"^\[[\w-]+\] (?:PROGRESS|RESULT|TICKSTATS) .*$", re.M)

#: what must never appear in a launch's output: a traceback, an abort, a process killed
BAD = re.compile(
    r".*(Traceback|KeyboardInterrupt|terminate called|Fatal Python error|Aborted|has died).*"
)


def _env(tmp_path: Path, domain: int) -> dict:
    env = dict(os.environ)
    env.update(
        AMENT_PREFIX_PATH=str(VENV),
        PATH=f"{VENV / 'bin'}:{env.get('PATH', '/usr/bin:/bin')}",
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_LOG_DIR=str(tmp_path / "ros_log"),
        ROS_HOME=str(tmp_path / "ros_home"),
    )
    return env


def _launch(tmp_path: Path, domain: int, evaluations: int, bag: str = "bag", robots: int = 3,
            extra: tuple[str, ...] = ()):
    return subprocess.Popen(
        [str(ROS2), "launch", "thymio_adapt", "swarm.launch.py", f"robots:={robots}",
         f"evaluations:={evaluations}", f"bag:={tmp_path / bag}", *extra],
        env=_env(tmp_path, domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )


def _until_progress(proc, timeout: float = 120.0) -> list[str]:
    """Read the launch's output until the supervisor's first progress log (the run is going)."""
    lines, deadline = [], time.monotonic() + timeout
    for line in proc.stdout:
        lines.append(line)
        if "progress: " in line or time.monotonic() > deadline:
            break
    assert any("progress: " in line for line in lines), "".join(lines)[-3000:]
    return lines


def _records(bag: Path) -> int:
    from thymio_adapt.bags.bagio import read_run

    return len(read_run(bag).fitness)


def _ros2(tmp_path, domain, *args, timeout=60.0, tries=5) -> str:
    """
    Run ``ros2 ARGS`` and return its output.

    Without the daemon each call discovers the graph anew; a node not yet discovered ("Node not
    found") is asked again.
    """
    for _ in range(tries):
        out = subprocess.run([str(ROS2), *args], env=_env(tmp_path, domain), capture_output=True,
                             text=True, timeout=timeout)
        if "Node not found" not in out.stderr:
            break
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


def test_the_package_s_executables_and_launch_file_are_found_by_ros2(tmp_path, ros_domain):
    exes = _ros2(tmp_path, ros_domain, "pkg", "executables", "thymio_adapt")
    for exe in ("arena", "robot", "supervisor", "engine", "hal", "social"):
        assert f"thymio_adapt {exe}" in exes
    args = _ros2(tmp_path, ros_domain, "launch", "thymio_adapt", "swarm.launch.py", "--show-args")
    for name in ("robots", "evaluations", "params_file", "bag", "rviz", "record_all"):
        assert f"'{name}':" in args
    assert "evaluations per robot" in args


def test_a_launch_runs_the_swarm_and_ends_by_itself(tmp_path, ros_domain):
    proc = _launch(tmp_path, ros_domain, evaluations=10)
    out, _ = proc.communicate(timeout=240)
    assert proc.returncode == 0, out[-3000:]
    assert "experiment over: 30 evaluations recorded, 3 of 3 robots finished" in out
    assert not BAD.findall(out), BAD.findall(out)
    assert out.count("process has finished cleanly") == 5  # arena, 3 robots, supervisor
    assert _records(tmp_path / "bag") == 30
    # the launcher's protocol lines stay off the console; a few log lines say the same
    assert not PROTOCOL.findall(out), PROTOCOL.findall(out)
    assert 1 <= out.count("progress: ") <= 10 and "progress: 30/30 evaluations" in out
    assert "run finished: ok" in out and "TICKSTATS ticks=" in out


@pytest.mark.moment
@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_stops_every_process_cleanly_and_keeps_the_bag(tmp_path, ros_domain, presses):
    # 400 evaluations each: far more than can pass before the interrupt at any machine speed
    proc = _launch(tmp_path, ros_domain, evaluations=400)
    lines = _until_progress(proc)
    for k in range(presses):  # the terminal sends SIGINT to the whole foreground group
        os.killpg(proc.pid, signal.SIGINT)
        if k + 1 < presses:
            time.sleep(0.2)
    rest, _ = proc.communicate(timeout=90)
    out = "".join(lines) + rest
    assert proc.returncode == 0, out[-3000:]
    # launch itself may print an "Exception ignored" traceback of its own weakref callbacks on
    # a Ctrl-C; no such line may come from a process of the package ("[robot-2] ...") or be
    # launch's report of one ("[ERROR] [robot-2]: process has died ...")
    ours = [line for line in out.splitlines() if line.startswith("[") and BAD.match(line)]
    assert not ours, ours
    assert "interrupted: closing the bag" in out
    assert out.count("process has finished cleanly") == 5
    assert 0 < _records(tmp_path / "bag") < 1200


def test_ros2_topic_and_param_reach_the_running_nodes(tmp_path, ros_domain):
    proc = _launch(tmp_path, ros_domain, evaluations=400, robots=2)
    try:
        lines = _until_progress(proc)
        topics = _ros2(tmp_path, ros_domain, "topic", "list", "--no-daemon", "--spin-time", "3")
        for topic in ("/thymio_0/fitness", "/thymio_1/proximity/center", "/swarm/memome",
                      "/experiment/roster", "/tf_static"):
            assert topic in topics.split()
        got = _ros2(tmp_path, ros_domain, "param", "get", "--no-daemon", "/thymio_0/engine",
                    "social.threshold")
        assert got.strip() == "Double value is: 0.75"
        done = _ros2(tmp_path, ros_domain, "param", "set", "--no-daemon", "/thymio_0/engine",
                     "social.threshold", "0.5")
        assert "Set parameter successful" in done
        for _ in range(5):
            refused = subprocess.run(
                [str(ROS2), "param", "set", "--no-daemon", "/thymio_0/engine", "robots", "4"],
                env=_env(tmp_path, ros_domain), capture_output=True, text=True, timeout=60,
            )
            if "Node not found" not in refused.stderr:
                break
        assert "Trying to set a read-only parameter: robots" in refused.stderr
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        rest, _ = proc.communicate(timeout=90)
    out = "".join(lines) + rest
    assert "live parameters set, from the next evaluation on: social.threshold=0.5" in out


@pytest.mark.slow
def test_twenty_launches_in_a_row_start_run_and_end(tmp_path, ros_domain):
    for k in range(20):
        proc = _launch(tmp_path, ros_domain, evaluations=4, bag=f"bag{k}", robots=3)
        try:
            out, _ = proc.communicate(timeout=180)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate()
            pytest.fail(f"launch {k} hung:\n{out[-3000:]}")
        assert proc.returncode == 0, out[-3000:]
        assert "3 of 3 robots finished" in out, out[-3000:]
        # the whole end of the output: a process that hung shows its stacks there (stop_deadline)
        assert not BAD.findall(out), f"launch {k}: {BAD.findall(out)}\n{out[-8000:]}"


def test_range_topics_come_once_per_sensor_period_changed_or_not(tmp_path, ros_domain):
    from rosbags.highlevel import AnyReader

    proc = _launch(tmp_path, ros_domain, evaluations=3, robots=2, extra=("record_all:=true",))
    out, _ = proc.communicate(timeout=240)
    assert proc.returncode == 0, out[-3000:]
    ticks = int(re.search(r"TICKSTATS ticks=(\d+)", out).group(1))
    stamps: dict[str, list[float]] = {}
    with AnyReader([tmp_path / "bag"]) as reader:
        ranges = [c for c in reader.connections if "/proximity/" in c.topic
                  and c.msgtype == "sensor_msgs/msg/Range"]
        for conn, _, raw in reader.messages(connections=ranges):
            h = reader.deserialize(raw, conn.msgtype).header.stamp
            stamps.setdefault(conn.topic, []).append(h.sec + h.nanosec * 1e-9)
    # 20 Hz ticks, sensors refreshed at 10 Hz: one Range message per sensor every second tick,
    # stamped on the 0.1 s grid; the recorder's best-effort reader may miss a few under load
    for robot in ("thymio_0", "thymio_1"):
        for sensor in ("center", "rear_left"):  # rear_left: mostly nothing seen, a constant
            got = stamps.get(f"/{robot}/proximity/{sensor}", [])
            assert 0.8 * ticks / 2 <= len(got) <= ticks / 2 + 2, (robot, sensor, len(got), ticks)
            assert all(abs(t / 0.1 - round(t / 0.1)) < 1e-6 for t in got)
            assert len(set(got)) == len(got)  # none twice


def test_a_domain_id_fast_dds_cannot_use_is_refused_by_name(tmp_path, ros_domain):
    env = _env(tmp_path, ros_domain)
    env["ROS_DOMAIN_ID"] = "250"
    out = subprocess.run(
        [str(ROS2), "launch", "thymio_adapt", "swarm.launch.py", "robots:=2", "evaluations:=2",
         f"bag:={tmp_path / 'bag'}"], env=env, capture_output=True, text=True, timeout=120,
    )
    assert out.returncode != 0
    assert "ROS_DOMAIN_ID='250' is not a ROS domain id Fast DDS can use (0..232" in (
        out.stdout + out.stderr)
    assert not (tmp_path / "bag").exists()


@pytest.mark.moment
def test_a_run_with_a_live_parameter_set_re_runs_identically(tmp_path, ros_domain):
    import psutil

    from thymio_adapt.bags.bagio import read_run
    from thymio_adapt.running.rerun import rerun

    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    proc = _launch(tmp_path, ros_domain, evaluations=60, robots=2)
    lines = _until_progress(proc)
    arena = [c for c in psutil.Process(proc.pid).children(recursive=True)
             if any(part.endswith("thymio_adapt/arena") for part in c.cmdline())]
    assert len(arena) == 1
    # what `ros2 param set /thymio_1/engine social.threshold 0.9` sends, from a client found
    # before the run is held (a hold must stay well under the arena's 5 s tick timeout)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = rclpy.create_node("param_tool", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        client = node.create_client(SetParameters, "/thymio_1/engine/set_parameters")
        assert client.wait_for_service(timeout_sec=30.0)
        request = SetParameters.Request(
            parameters=[Parameter("social.threshold", value=0.9).to_parameter_msg()]
        )
        arena[0].suspend()  # no tick while the parameter is set: the run cannot end meanwhile
        try:
            future = client.call_async(request)
            executor.spin_until_future_complete(future, timeout_sec=3.0)
        finally:
            arena[0].resume()
        if not future.done():  # a loaded machine: the answer may come after the hold
            executor.spin_until_future_complete(future, timeout_sec=60.0)
        assert future.done() and future.result().results[0].successful
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    rest, _ = proc.communicate(timeout=240)
    out = "".join(lines) + rest
    assert proc.returncode == 0, out[-3000:]
    assert "live parameter change recorded: thymio_1 social.threshold 0.75 -> 0.9" in out
    (change,) = read_run(tmp_path / "bag").param_changes
    assert (change.robot, change.name, change.old, change.new) == (
        "thymio_1", "social.threshold", 0.75, 0.9)
    assert 0 <= change.evaluation < 60
    report = rerun(tmp_path / "bag")
    assert report.live_changes == 1
    assert report.ok, (report.mismatches[:5], out[-3000:])


def test_every_link_of_every_robot_has_a_transform_in_a_recorded_bag(tmp_path, ros_domain):
    from rosbags.highlevel import AnyReader

    from thymio_adapt.bags.bagio import typestore
    from thymio_adapt.robots import robot_model
    from thymio_adapt.robots.urdf import joints, robot_urdf

    proc = _launch(tmp_path, ros_domain, evaluations=2, robots=2, extra=("record_all:=true",))
    out, _ = proc.communicate(timeout=240)
    assert proc.returncode == 0, out[-3000:]
    from thymio_adapt.ros.record_all import STAMP_AT, header_ns

    edges, counts, early = set(), {}, []
    with AnyReader([tmp_path / "bag"], default_typestore=typestore()) as reader:
        for c in reader.connections:
            counts[c.topic] = c.msgcount
        config = [c for c in reader.connections if c.topic == "/experiment/config"]
        origin = next(t for _, t, _ in reader.messages(connections=config))  # the run's start
        stamped = [c for c in reader.connections if c.msgtype in STAMP_AT]
        for conn, t, raw in reader.messages(connections=stamped):
            if t - origin < header_ns(conn.msgtype, raw):
                early.append((conn.topic, t - origin, header_ns(conn.msgtype, raw)))
        tf = [c for c in reader.connections if c.topic in ("/tf", "/tf_static")]
        for conn, _, raw in reader.messages(connections=tf):
            for t in reader.deserialize(raw, conn.msgtype).transforms:
                edges.add((t.header.frame_id, t.child_frame_id))
    urdf = joints(robot_urdf(robot_model("thymio")))
    for robot in ("thymio_0", "thymio_1"):
        assert {("world", f"{robot}/odom"), (f"{robot}/odom", f"{robot}/base_link")} <= edges
        for j in urdf:  # body, wheels (from joint_states' angles), every sensor
            assert (f"{robot}/{j.parent}", f"{robot}/{j.child}") in edges, (robot, j.name)
        for topic in ("robot_description", "joint_states", "odom"):
            assert counts.get(f"/{robot}/{topic}", 0) >= 1, topic
    assert counts["/tf_static"] == 3  # one latched message per robot and the arena's, all kept
    assert not early, early[:5]  # no message logged before its own header stamp
    assert counts.get("/arena/walls", 0) >= 1 and counts.get("/arena/robots", 0) >= 1
