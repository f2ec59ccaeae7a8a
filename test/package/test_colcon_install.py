"""
A ROS user's install.

Colcon builds both packages (thymio_adapt, msg_defs/ = thymio_adapt_msgs) into a fresh workspace;
``thymio-adapt run`` (no argument) and a node run from ``install/`` with ``install/setup.bash``
sourced, no source tree on the path, configs found in the ament share.

Needs colcon (colcon-core, colcon-ros, colcon-bash, ...) and the ament_cmake / rosidl build wheels
in the venv (``tools/build_msgs.sh --no-build-isolation`` installs those); skipped otherwise.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VENV = Path(sys.prefix)


def _have(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not (_have("colcon_core") and _have("colcon_ros") and _have("colcon_bash")),
        reason="colcon (colcon-core, colcon-ros, colcon-bash) not installed",
    ),
    pytest.mark.skipif(
        shutil.which("cmake") is None or not (VENV / "share" / "ament_cmake").is_dir(),
        reason="cmake / ament_cmake (the msg_defs build wheels) not installed",
    ),
]


def _env():
    """Return a clean environment: the venv's interpreter, nothing of the source tree."""
    return {
        "HOME": os.environ.get("HOME", "/tmp"),
        # node logs in the suite's temporary folders (conftest), not in ~/.ros
        "ROS_LOG_DIR": os.environ["ROS_LOG_DIR"],
        "ROS_HOME": os.environ["ROS_HOME"],
        "PATH": f"{VENV / 'bin'}:/usr/bin:/bin",
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"],
        "MPLBACKEND": "Agg",
        "OMP_NUM_THREADS": "1",
    }


def _in_workspace(ws: Path, script: str, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["bash", "-c", f"source {ws}/install/setup.bash && cd {ws.parent} && {script}"],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _parameter_names(node: str, alive, timeout: float = 60.0) -> list[str]:
    """
    Return the parameter names ``node`` lists (``ros2 param list``), from a node of this process.

    A request sent before DDS matched the reply path is lost: asked again, until ``timeout`` s or
    ``alive()`` is false.
    """
    import rclpy
    from rcl_interfaces.srv import ListParameters
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    try:
        tool = rclpy.create_node("param_list", context=context)
        client = tool.create_client(ListParameters, f"{node}/list_parameters")
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(tool)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and alive():
            if not client.service_is_ready():
                executor.spin_once(timeout_sec=0.05)
                continue
            future = client.call_async(ListParameters.Request())
            asked = time.monotonic()
            while not future.done() and time.monotonic() - asked < 2.0 and alive():
                executor.spin_once(timeout_sec=0.05)
            if future.done():
                return list(future.result().result.names)
            client.remove_pending_request(future)
        raise AssertionError(f"{node} never answered list_parameters (alive: {alive()})")
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.moment
def test_colcon_build_then_run_from_install(tmp_path):
    ws = tmp_path / "ws"
    (ws / "src").mkdir(parents=True)
    (ws / "src" / "thymio_adapt").symlink_to(ROOT)
    (ws / "src" / "thymio_adapt_msgs").symlink_to(ROOT / "msg_defs")
    env = dict(_env(), AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV))
    build = subprocess.run(
        [
            "colcon",
            "build",
            "--cmake-args",
            "-DBUILD_TESTING=OFF",
            f"-DPython3_EXECUTABLE={sys.executable}",
        ],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    share = ws / "install" / "thymio_adapt" / "share" / "thymio_adapt"
    for f in (
        "launch/swarm.launch.py",
        "urdf/thymio.urdf",
        "rviz/swarm.rviz",
        "foxglove/swarm_layout.json",
        "config/studies/seed000_learning.yaml",
        "package.xml",
    ):
        assert (share / f).is_file(), f

    # the installed package, not the source tree; shipped names from the ament share directory
    probe = _in_workspace(
        ws,
        "python -c 'import thymio_adapt, thymio_adapt_msgs; "
        "from thymio_adapt.running.study import config_dirs, find_config; "
        "print(thymio_adapt.__file__); print(thymio_adapt_msgs.__file__); "
        'print(config_dirs()[0]); print(find_config("seed000_learning_sl75"))\'',
        120,
    )
    assert probe.returncode == 0, probe.stderr
    lines = probe.stdout.split()
    assert all(str(ws / "install") in line for line in lines), lines
    assert lines[2] == str(share / "config")

    exe = ws / "install" / "thymio_adapt" / "lib" / "thymio_adapt"
    out = tmp_path / "run"
    run = _in_workspace(
        ws, f"{exe}/thymio-adapt run --set evaluations=2 --reps 1 --quiet --out {out}", 600
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert "seed000_learning_sl75" in run.stdout and (out / "summary.json").is_file()
    listing = _in_workspace(ws, f"{exe}/thymio-adapt list", 120)
    assert listing.returncode == 0 and "seed000_learning_il" in listing.stdout

    # one node from install/: the engine starts, declares its parameters, stops cleanly on SIGINT
    proc = subprocess.Popen(
        ["bash", "-c", f"source {ws}/install/setup.bash && exec {exe}/engine"],
        env=_env(),
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        seen = ""
        while "engine ready" not in seen and time.monotonic() < deadline and proc.poll() is None:
            seen += proc.stdout.readline()
        assert "engine ready" in seen, seen
        # "ready" is logged in the constructor: it spins once it answers on its parameter service
        names = _parameter_names("/engine", lambda: proc.poll() is None)
        assert {"delivery_timeout", "evaluations", "wait_for_start"} <= set(names), names
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
