"""
Live parameter changes recorded and replayed: a run with `ros2 param set` re-runs record by record.

A change is kept with the robot, the evaluation during which it was made, the field and both
values (:class:`thymio_adapt.records.ParamChange`); the batch runner makes it again before the end
of that evaluation, writes it into its bag (topic and metadata), and ``rerun`` replays what a bag
records. A change read from the graph is checked like any other message. Without ROS (the graph
run with ``ros2 param set`` is in test_ros2_launch.py).
"""

from __future__ import annotations

import json
import math

import pytest

from thymio_adapt.adapt.live import LiveSchedule, ParamChange
from thymio_adapt.bags.bagio import read_run
from thymio_adapt.config import ConfigError
from thymio_adapt.running.rerun import rerun
from thymio_adapt.running.runner import run_swarm

from conftest import small_config

CHANGES = [
    ParamChange("thymio_1", 4, "social.threshold", 0.0, 0.9, 40.0),
    ParamChange("thymio_0", 2, "learning.reevaluation_rate", 0.2, 1.0, 20.0),
]


def _cfg():
    return small_config(evaluations=12, evolution={"enabled": False})


def test_changes_act_from_the_end_of_their_evaluation_and_are_recorded(tmp_path):
    plain = run_swarm(_cfg(), tmp_path / "plain")
    live = run_swarm(_cfg(), tmp_path / "live", live_changes=CHANGES)
    by = lambda res: {(r.robot, r.evaluation): r for r in res.records}  # noqa: E731
    a, b = by(plain), by(live)
    # everything up to thymio_0's evaluation 2 and thymio_1's evaluation 4 is untouched
    assert all(a[k] == b[k] for k in a if k[1] < 2)
    assert a[("thymio_1", 3)] == b[("thymio_1", 3)]
    # thymio_0 re-evaluates at every step after its change (rate 1.0)
    kinds = [b[("thymio_0", e)].step_kind.name for e in range(3, 12)]
    assert kinds == ["REEVALUATION"] * 9
    assert sum(a[k] != b[k] for k in a) > 5
    run = read_run(tmp_path / "live")
    assert run.param_changes == sorted(CHANGES, key=lambda c: c.robot)
    meta = json.loads(_custom(tmp_path / "live")["thymio_adapt.param_changes"])
    # in the order they were made: thymio_0's during evaluation 2, then thymio_1's during 4
    assert [ParamChange(**m) for m in meta] == [CHANGES[1], CHANGES[0]]
    assert read_run(tmp_path / "plain").param_changes == []


def _custom(bag):
    import yaml

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return info["custom_data"]


def test_a_bag_with_live_changes_re_runs_identically(tmp_path):
    run_swarm(_cfg(), tmp_path / "live", live_changes=CHANGES)
    report = rerun(tmp_path / "live")
    assert report.ok and report.live_changes == 2 and report.matched == report.records == 36
    with pytest.raises(ConfigError, match="records 2 live parameter change"):
        rerun(tmp_path / "live", graph=True)


def test_a_schedule_applies_each_change_once_at_its_robot_and_evaluation():
    schedule = LiveSchedule(CHANGES)

    class Engine:
        evaluations = 4
        parts = None

    applied = []
    import thymio_adapt.adapt.live as live

    original = live.apply_live
    live.apply_live = lambda engine, cfg: applied.append(cfg.social.threshold)
    try:
        cfg, done = schedule.apply("thymio_1", Engine, _cfg())
        assert done == [CHANGES[0]] and cfg.social.threshold == 0.9 and applied == [0.9]
        cfg, done = schedule.apply("thymio_0", Engine, _cfg())
        assert done == [] and applied == [0.9]
    finally:
        live.apply_live = original


@pytest.mark.parametrize(
    "text, why",
    [
        ('{"robot": "thymio_9", "evaluation": 1, "name": "social.threshold", "old": 0, '
         '"new": 0.5, "stamp": 1.0}', "not a robot of the run"),
        ('{"robot": "thymio_1", "evaluation": 1, "name": "robots", "old": 3, '
         '"new": 4, "stamp": 1.0}', "not a live field"),
        ('{"robot": "thymio_1", "evaluation": 99, "name": "social.threshold", "old": 0, '
         '"new": 0.5, "stamp": 1.0}', "outside the run"),
        ('{"robot": "thymio_1", "evaluation": 1, "name": "social.threshold", "old": 0, '
         '"new": NaN, "stamp": 1.0}', "not a finite number"),
        ('{"robot": "thymio_1", "evaluation": 1, "name": "social.threshold"}', "has robot"),
        ("[1, 2]", "has robot"),
        ("x" * 3000, "at most 2000"),
        ("{not json", "Expecting"),
    ],
)
def test_a_malformed_change_from_the_graph_is_refused_by_name(text, why):
    with pytest.raises(ValueError, match=why):
        ParamChange.from_json(text, robots={"thymio_0", "thymio_1"}, budget=12)


def test_a_change_round_trips_through_json():
    c = ParamChange("thymio_0", 3, "learning.sigma_max", 4.0, 2.5, 12.25)
    assert ParamChange.from_json(c.to_json()) == c
    assert math.isfinite(ParamChange.from_json(c.to_json()).stamp)
