"""
The RViz layout made for a swarm of any size from the shipped one (``rviz/swarm.rviz``).

Each robot gets its RobotModel (TF prefix and description topic of its own) and its seven Range
displays; the shared displays (grid, TF, walls, robot markers, shown by default) stay once.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from thymio_adapt.ros.rviz_config import rviz_config

SHIPPED = Path(__file__).resolve().parents[2] / "rviz" / "swarm.rviz"


@pytest.mark.parametrize("robots", [1, 3, 12])
def test_each_robot_gets_its_own_model_and_ranges(robots):
    displays = yaml.safe_load(rviz_config(robots, SHIPPED))["Visualization Manager"]["Displays"]
    names = [d["Name"] for d in displays]
    assert names[:4] == ["Grid", "TF", "Arena walls", "Robot bodies"]
    assert all(d["Enabled"] for d in displays)  # the robot markers too
    for i in range(robots):
        model = next(d for d in displays if d["Name"] == f"thymio_{i} model")
        assert model["TF Prefix"] == f"thymio_{i}"
        assert model["Description Topic"]["Value"] == f"/thymio_{i}/robot_description"
        ranges = [d for d in displays if d["Name"].startswith(f"thymio_{i} ")
                  and d["Class"].endswith("/Range")]
        assert len(ranges) == 7
        assert all(d["Topic"]["Value"].startswith(f"/thymio_{i}/proximity/") for d in ranges)
    assert len(displays) == 4 + 8 * robots
    assert f"thymio_{robots}" not in rviz_config(robots, SHIPPED)
