"""
Evolved robots keep their fitness at a finer physics setting than seed 002's default.

``data/seed002_bests.json`` holds four generation bests of ``seed002_quick`` (fitness 0.33 to
0.49, each variant) with the controller that earned each its fitness, evolved at the default
physics. Each replays its recorded fitness at the default, and its fitness at the convergence
tool's reference (48 x 200) lies within that reference's range over nudged start poses, widened
by the tool's tolerance (``studies/seed002/convergence.py``). The old default (pybullet's
4 x 10 step, here MuJoCo's) loses one of them: the check can fail.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from thymio_adapt.studies.seed002 import convergence as cv
from thymio_adapt.studies.seed002.config import DlesConfig, DlesPhysicsConfig
from thymio_adapt.studies.seed002.show import replays

BESTS = Path(__file__).resolve().parents[2] / "data" / "seed002_bests.json"


@pytest.fixture(scope="module")
def robots():
    data = json.loads(BESTS.read_text())
    return [
        cv.Robot(r["label"], DlesConfig.model_validate(r["dles"]), r["body"], r["brain"],
                 r["recorded"])
        for r in data["robots"]
    ]


def _setting(physics) -> tuple:
    return physics.backend, physics.substeps, physics.solver_iterations


def test_the_stored_bests_were_evolved_at_the_default_physics(robots):
    default = _setting(DlesPhysicsConfig())
    assert default == ("mujoco", 24, 100)
    assert {_setting(r.cfg.physics) for r in robots} == {default}
    assert {r.cfg.variant for r in robots} == {"lamarckian", "baldwinian", "evolution_only"}
    assert min(r.recorded for r in robots) > 0.3


def test_each_best_replays_its_fitness_at_the_default(robots):
    for r in robots:
        assert replays(r.recorded, cv.evaluate(r.cfg, r)[0]), r.label


def _holds(robot, setting) -> bool:
    reference = cv.with_physics(robot.cfg, "mujoco", *cv.LADDER[0])
    nudged = [cv.evaluate(reference, robot, start)[0] for start in cv.STARTS]
    value = cv.evaluate(cv.with_physics(robot.cfg, "mujoco", *setting), robot)[0]
    return cv.converged(value, (min(nudged), max(nudged)))


@pytest.mark.slow
def test_each_best_holds_its_fitness_at_the_reference_setting(robots):
    assert cv.LADDER[0] == (48, 200)
    held = {r.label: _holds(r, (24, 100)) for r in robots}
    assert all(held.values()), held


def test_a_coarse_step_loses_a_best(robots):
    lamarckian = next(r for r in robots if r.label == "lamarckian/rep00_seed0/g3")
    assert not _holds(lamarckian, (4, 10))  # 0.000 at 12.5 ms against 0.432
