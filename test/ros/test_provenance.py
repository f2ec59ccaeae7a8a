"""
Provenance of a result: the user's command, the build's commit, the ROS distribution.

A supervisor started by a launcher records what the user typed (``THYMIO_ADAPT_COMMAND``), not its
own arguments; an install without a git tree records the commit it was built from; the ROS
distribution comes from ``$ROS_DISTRO`` when a ROS environment is sourced.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from thymio_adapt import provenance
from thymio_adapt.ros.launcher import ros_env

ROOT = Path(__file__).resolve().parents[2]


def test_the_user_s_command_wins_over_the_process_s_own(monkeypatch):
    typed = "thymio-adapt swarm seed000_learning_sl0 --robots 3"
    monkeypatch.setenv(provenance.COMMAND_ENV, typed)
    assert provenance.provenance()["command"] == typed
    assert provenance.provenance(["analyze", "x"])["command"] == "analyze x"  # given explicitly
    monkeypatch.delenv(provenance.COMMAND_ENV)
    assert provenance.provenance()["command"].startswith(Path(sys.argv[0]).name)


def test_the_launcher_passes_the_user_s_command_to_its_processes(monkeypatch):
    monkeypatch.delenv(provenance.COMMAND_ENV, raising=False)
    monkeypatch.setattr(sys, "argv", ["/usr/bin/thymio-adapt", "swarm", "my config.yaml"])
    assert ros_env(150)[provenance.COMMAND_ENV] == "thymio-adapt swarm 'my config.yaml'"


def test_ros_distro_is_the_sourced_one_else_the_one_built_for(monkeypatch):
    monkeypatch.setenv("ROS_DISTRO", "rolling")
    assert provenance.provenance()["ros_distro"] == "rolling"
    monkeypatch.delenv("ROS_DISTRO")
    assert provenance.provenance()["ros_distro"] == "jazzy"


def test_an_install_without_git_records_the_commit_it_was_built_from(tmp_path):
    if shutil.which("git") is None:
        import pytest

        pytest.skip("no git")
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    build = tmp_path / "build"
    subprocess.run([sys.executable, "setup.py", "-q", "build_py", "--build-lib", str(build)],
                   cwd=ROOT, check=True, capture_output=True)
    recorded = (build / "thymio_adapt" / provenance.BUILD_COMMIT_FILE).read_text().strip()
    assert recorded.split("+")[0] == head
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from thymio_adapt import provenance; "
            "print(provenance.git_commit())")
    out = subprocess.run([sys.executable, "-c", code, str(build)], capture_output=True, text=True,
                         cwd=tmp_path)
    assert out.stdout.strip() == recorded, out.stderr[-2000:]
