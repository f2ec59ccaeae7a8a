"""
What a test run leaves outside its temporary folders: nothing in the home directory.

rcl writes a log file per node process under ``ROS_LOG_DIR`` (``~/.ros/log`` when unset); the
suite sets it to a temporary folder (conftest.py), and processes the tests start inherit it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")


def test_a_node_started_by_a_test_logs_into_the_suite_s_folder_not_the_home(tmp_path):
    logs = Path(os.environ["ROS_LOG_DIR"])
    home_logs = Path.home() / ".ros" / "log"
    assert not str(logs.resolve()).startswith(str(Path.home().resolve()) + os.sep)
    before = set(home_logs.iterdir()) if home_logs.is_dir() else set()
    code = ("import rclpy; rclpy.init(); n = rclpy.create_node('log_probe'); "
            "n.get_logger().info('probe'); n.destroy_node(); rclpy.shutdown()")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60, capture_output=True)
    after = set(home_logs.iterdir()) if home_logs.is_dir() else set()
    assert after == before
    assert any(logs.iterdir())
