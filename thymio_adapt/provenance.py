"""
Where a result came from: package version, git commit, command line, host, date, ROS distro.

Written into every bag's metadata (rosbag2 ``custom_data``) and into ``summary.json``, so a
reviewer can tell which software made a result and re-run it (``thymio-adapt rerun``).

May import the standard library only.
"""

from __future__ import annotations

import datetime
import os
import platform
import shlex
import socket
import subprocess
import sys
from pathlib import Path

#: the ROS 2 distribution the package and its bags are made for (when ``$ROS_DISTRO`` is unset)
ROS_DISTRO = "jazzy"
#: the commit of the source tree an install was built from (written by setup.py's build_py)
BUILD_COMMIT_FILE = "_build_commit.txt"
#: the user's command, passed by a launcher to the processes it starts
COMMAND_ENV = "THYMIO_ADAPT_COMMAND"
#: key prefix of the provenance entries in a bag's custom_data
PREFIX = "thymio_adapt."


def package_version() -> str:
    from thymio_adapt import __version__

    return __version__


def git_commit(root: Path | None = None) -> str:
    """
    Return the commit of the source tree (``+dirty`` with uncommitted changes).

    An install without a git tree (colcon, pip) gives the commit recorded when it was built;
    '' when neither is known.
    """
    root = root or Path(__file__).resolve().parent.parent
    if not (root / ".git").exists():
        built = Path(__file__).resolve().parent / BUILD_COMMIT_FILE
        try:
            return built.read_text(encoding="utf-8").strip()[:80]
        except OSError:
            return ""
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        if head.returncode != 0:
            return ""
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        )
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return ""


_CACHE: dict[str, str] = {}


def user_command(argv: list[str] | None = None) -> str:
    """
    Return the command the user typed, at most 2000 characters.

    ``argv`` when given; else what a launcher passed on in ``$THYMIO_ADAPT_COMMAND`` (a Ray
    worker's own command line is Ray's); else this process's command line.
    """
    if argv is None:
        passed = os.environ.get(COMMAND_ENV, "")
        if passed:
            return passed[:2000]
        argv = [Path(sys.argv[0]).name, *sys.argv[1:]]
    return shlex.join(argv)[:2000]


def provenance(command: list[str] | None = None) -> dict[str, str]:
    """Return the provenance of this process (strings only; the commit is looked up once)."""
    if "commit" not in _CACHE:
        _CACHE["commit"] = os.environ.get("THYMIO_ADAPT_COMMIT") or git_commit()
    return {
        "package": "thymio_adapt",
        "version": package_version(),
        "commit": _CACHE["commit"],
        "command": user_command(command),
        "host": socket.gethostname(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "ros_distro": os.environ.get("ROS_DISTRO") or ROS_DISTRO,
    }


def to_custom_data(p: dict[str, str]) -> dict[str, str]:
    return {f"{PREFIX}{k}": str(v) for k, v in p.items()}


def from_custom_data(custom: dict[str, str] | None) -> dict[str, str]:
    return {k[len(PREFIX):]: v for k, v in (custom or {}).items() if k.startswith(PREFIX)}
