"""
Names shared by bags, the batch runner and the ROS graph: robots and topics, in one place.

A robot is called ``thymio_<index>`` (:func:`robot_name`); names sort naturally
(:func:`natural_key`: ``thymio_2`` before ``thymio_10``). Topic names are the graph's; per-robot
ones are relative (resolved in the robot's namespace, e.g. ``/thymio_0/fitness``).

May import the standard library only.
"""

from __future__ import annotations

import re

#: robots are ``<ROBOT_PREFIX><index>``
ROBOT_PREFIX = "thymio_"
_ROBOT_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def robot_name(index: int, prefix: str = ROBOT_PREFIX) -> str:
    return f"{prefix}{index}"


def robot_names(n: int, prefix: str = ROBOT_PREFIX) -> list[str]:
    return [robot_name(i, prefix) for i in range(n)]


def natural_key(text: str) -> tuple:
    """'thymio_2' sorts before 'thymio_10'."""
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in re.split(r"(\d+)", text))


def check_robot_name(robot: str) -> str:
    """``robot`` if it is a valid ROS name token (e.g. ``thymio_0``), else ValueError."""
    if not isinstance(robot, str) or not _ROBOT_RE.match(robot):
        raise ValueError(
            f"robot name {robot!r} is not a valid ROS name token ([A-Za-z_][A-Za-z0-9_]*)"
        )
    return robot


# -- swarm-wide topics ------------------------------------------------------------------------
GENOME = "/swarm/genome"
MEMOME = "/swarm/memome"
CONFIG = "/experiment/config"
START = "/experiment/start"
STOP = "/experiment/stop"
PARAM_CHANGES = "/experiment/param_changes"  # live parameter sets (JSON, adapt/live.py)
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"
ARENA_TICK = "/arena/tick"  # arena -> HAL (sim backend): all robots' sensors

# -- per robot (relative) ---------------------------------------------------------------------
FITNESS = "fitness"
PROXIMITY_RAW = "proximity/raw"
WHEEL_TARGETS = "wheel_targets"
CMD_VEL = "cmd_vel"
SIM_WHEELS = "sim/wheels"  # HAL -> arena
OUTBOX_GENOME = "social/outbox/genome"  # engine -> social node
OUTBOX_MEMOME = "social/outbox/memome"
INBOX_GENOME = "social/inbox/genome"  # social node -> engine (validated)
INBOX_MEMOME = "social/inbox/memome"
REJECTED = "social/rejected"  # running count of rejected broadcasts
SOCIAL_PROGRESS = "social/progress"  # how far the social node has read the swarm (barrier)
SOCIAL_READY = "social/ready"  # latched: this robot's broadcasts reach every robot (the start)
LOST_BROADCASTS = "social/lost"  # latched: broadcasts the engine's delivery barrier gave up on


def proximity_topic(sensor: str) -> str:
    return f"proximity/{sensor}"


def robot_topic(robot: str, rel: str) -> str:
    """Return the absolute name of a robot's relative topic: ``/<robot>/<rel>``."""
    return f"/{check_robot_name(robot)}/{rel}"


def fitness_topic(robot: str) -> str:
    """``/<robot>/fitness``; ``robot`` must be a valid ROS name token (e.g. ``thymio_0``)."""
    return robot_topic(robot, FITNESS)
