"""
RViz configuration for a swarm of any size, made from the shipped layout ``rviz/swarm.rviz``.

The shipped file shows six robots: a RobotModel and seven Range displays per robot, the arena's
walls and robot markers, TF, a grid. :func:`rviz_config` keeps the shared displays and repeats the
first robot's displays for each robot of the run (its names, TF prefix and topics), so
``ros2 launch thymio_adapt swarm.launch.py robots:=12 rviz:=true`` shows all twelve.

May import yaml and :mod:`thymio_adapt.names`.
"""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

from thymio_adapt.names import robot_name

#: the robot whose displays the shipped layout's are copied from
TEMPLATE_ROBOT = robot_name(0)


def _renamed(value, old: str, new: str):
    """Return ``value`` with ``old`` replaced by ``new`` in every string it holds."""
    if isinstance(value, str):
        return value.replace(f"/{old}/", f"/{new}/").replace(old, new)
    if isinstance(value, dict):
        return {k: _renamed(v, old, new) for k, v in value.items()}
    if isinstance(value, list):
        return [_renamed(v, old, new) for v in value]
    return value


def rviz_config(robots: int, template: str | Path) -> str:
    """Return the RViz YAML of ``template`` (the shipped layout) for ``robots`` robots."""
    data = yaml.safe_load(Path(template).read_text())
    displays = data["Visualization Manager"]["Displays"]
    robot_prefix = robot_name(0).rsplit("_", 1)[0] + "_"
    shared = [d for d in displays if not str(d.get("Name", "")).startswith(robot_prefix)]
    first = [d for d in displays if str(d.get("Name", "")).startswith(f"{TEMPLATE_ROBOT} ")]
    per_robot = [
        _renamed(copy.deepcopy(d), TEMPLATE_ROBOT, robot_name(i))
        for i in range(robots)
        for d in first
    ]
    data["Visualization Manager"]["Displays"] = shared + per_robot
    return yaml.safe_dump(data, sort_keys=False)
