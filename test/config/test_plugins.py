"""
Plug-ins through configuration alone.

A second learner (random search) and a second task (forward speed) run in the batch runner and
through the ROS graph, and analyze reads the bags.
"""

from typing import Literal

import numpy as np
import pytest
from conftest import new_domain
from pydantic import Field

from thymio_adapt.analysis import analyze
from thymio_adapt.bags.bagio import read_run
from thymio_adapt.config import ConfigError, Section, config_from_dict, register, unregister
from thymio_adapt.records import StepKind
from thymio_adapt.running.runner import run_swarm
from thymio_adapt.tasks import TaskBase

PLUGGED = {
    "name": "plugged",
    "robots": 2,
    "evaluations": 8,
    "seed": 3,
    "learning": {"type": "random_search", "reevaluation_rate": 0.0},
    "task": {"name": "forward_speed"},
    "social": {"enabled": True, "threshold": 0.0},
}


def seq(records):
    return [
        (r.robot, r.evaluation, int(r.step_kind), r.fitness, r.current_fitness, r.sigma)
        for r in records
    ]


def test_random_search_and_forward_speed_in_the_batch_runner(tmp_path):
    cfg = config_from_dict(PLUGGED)
    res = run_swarm(cfg, tmp_path / "bag")
    recs = res.records
    assert {r.max_fitness for r in recs} == {52_500.0}  # the forward-speed task's
    assert {r.sigma for r in recs} == {0.0}  # random search has no step size
    assert StepKind.INDIVIDUAL in {r.step_kind for r in recs}
    # forward speed: a straight full-speed run scores max_fitness; every score is within ±max
    assert all(abs(r.fitness) <= 52_500.0 for r in recs)
    # a different learner and task give a different run than the seed's assembly
    seed000 = run_swarm(
        cfg.model_copy(
            update={"learning": config_from_dict({}).learning, "task": config_from_dict({}).task}
        )
    )
    assert seq(seed000.records) != seq(recs)
    run = read_run(tmp_path / "bag")
    assert run.config == cfg and seq(run.fitness) == seq(
        sorted(recs, key=lambda r: (r.robot, r.evaluation))
    )
    summary = analyze([tmp_path / "bag"], tmp_path / "analysis")
    assert summary["variants"]["plugged"]["n"] == 1


def test_random_search_redraws_only_the_used_weights():
    from thymio_adapt.adapt.learners.random_search import RandomSearch, RandomSearchConfig
    from thymio_adapt.adapt.memome import PerceptronMemomeSpace

    rs = RandomSearch(RandomSearchConfig(), PerceptronMemomeSpace(7, 4.0))
    genome = np.array([1, 0, 0, 1, 0, 0, 0], dtype=bool)
    w = np.full(16, 9.0)
    child = rs.mutate(w, genome, np.random.default_rng(0))
    used = np.concatenate([genome, [True], genome, [True]])
    assert np.all(child[~used] == 9.0) and np.all(np.abs(child[used]) <= 4.0)


def test_a_new_task_registers_its_section_and_is_one_config_choice():
    class Still(Section):
        name: Literal["stand_still"] = Field("stand_still", description="test task")
        max_fitness: float = Field(1.0, gt=0, description="test")

    class StandStill(TaskBase):

        def __init__(self, cfg, n, robot):
            super().__init__(n)
            self.max_fitness = cfg.task.max_fitness

        def step_reward(self, motors, inputs, world=None):
            return -np.abs(motors).sum(axis=1)

    with pytest.raises(
        ConfigError, match="task.name: must be one of: obstacle_avoidance, forward_speed"
    ):
        config_from_dict({"task": {"name": "stand_still"}})
    register("task", Still, StandStill)
    try:
        cfg = config_from_dict(
            {"robots": 1, "evaluations": 2, "task": {"name": "stand_still", "max_fitness": 2.0}}
        )
        assert isinstance(cfg.task, Still)
        assert all(r.fitness <= 0 and r.max_fitness == 2.0 for r in run_swarm(cfg).records)
        with pytest.raises(
            ConfigError, match="task.sensor_max: unknown key; allowed: name, max_fitness"
        ):
            config_from_dict({"task": {"name": "stand_still", "sensor_max": 3}})
    finally:
        unregister("task", "stand_still")
    with pytest.raises(ConfigError):
        config_from_dict({"task": {"name": "stand_still"}})


@pytest.mark.slow
def test_random_search_and_forward_speed_through_the_ros_graph(tmp_path):
    pytest.importorskip("rclpy")
    pytest.importorskip("thymio_adapt_msgs.msg")
    from thymio_adapt.ros.launcher import run_graph

    cfg = config_from_dict(PLUGGED)
    code, graph = run_graph(
        cfg, tmp_path, show_progress=False, domain_id=new_domain(), timeout=180
    )
    assert code == 0
    run = read_run(graph.bag)
    assert run.config == cfg
    assert seq(run.fitness) == seq(
        sorted(run_swarm(cfg).records, key=lambda r: (r.robot, r.evaluation))
    )
    summary = analyze([graph.bag], tmp_path / "analysis")
    assert summary["variants"]["plugged"]["n"] == 1
