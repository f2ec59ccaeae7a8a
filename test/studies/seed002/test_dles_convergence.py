"""
The physics-convergence tool on evolved robots (``studies/seed002/convergence.py``).

Its nominal evaluation is the run's own (the same fitness as the run's evaluator); a setting
change touches the physics only; a nudged start changes where a moving robot ends; "converged"
means inside the reference's nudged range widened by the tolerance; a study reports the
reference as converged with difference 0, and a bag's best comes with its recorded controller.
"""

from __future__ import annotations

import random

import pytest

from thymio_adapt.studies.seed002 import convergence as cv


@pytest.fixture(scope="module")
def robots():
    """Draw four robots with actuators from random genomes (3 s evaluations, escape room)."""
    import neat

    from thymio_adapt.studies.seed002.config import dles_config
    from thymio_adapt.studies.seed002.genome import dual_to_dict, outer_config
    from thymio_adapt.world.modular.evaluator import decode_genome_body

    cfg = dles_config(arena="escape_room", physics={"evaluation_time": 3.0})
    random.seed(3)
    pop = neat.Population(outer_config(cfg.neat, 40))
    out = []
    for g in pop.population.values():
        d = dual_to_dict(g)
        if decode_genome_body(cfg, d["body"]).actuators:
            out.append(cv.Robot(f"g{g.key}", cfg, d["body"], d["brain"], float("nan")))
        if len(out) == 4:
            break
    assert len(out) == 4
    return out


def test_the_nominal_evaluation_is_the_runs_own(robots):
    from thymio_adapt.world.modular.evaluator import BodyEvaluator

    for r in robots:
        ev = BodyEvaluator(r.cfg, r.body_cppn)
        try:
            assert cv.evaluate(r.cfg, r)[0] == ev.evaluate(r.brain_cppn)
        finally:
            ev.close()


def test_a_setting_changes_the_physics_only(robots):
    cfg = robots[0].cfg
    other = cv.with_physics(cfg, "mujoco", 8, 20)
    assert (other.physics.backend, other.physics.substeps, other.physics.solver_iterations) == (
        "mujoco", 8, 20)
    assert other.physics.model_copy(update={"backend": cfg.physics.backend,
                                            "substeps": cfg.physics.substeps,
                                            "solver_iterations": cfg.physics.solver_iterations}
                                    ) == cfg.physics
    assert other.model_copy(update={"physics": cfg.physics}) == cfg


def test_a_nudged_start_moves_where_a_moving_robot_ends(robots):
    from thymio_adapt.world.modular.evaluator import decode_genome_body
    from thymio_adapt.world.modular.mujoco_sim import make_sim

    cfg = robots[0].cfg
    moved = 0
    for r in robots:
        body = decode_genome_body(cfg, r.body_cppn)
        ends = []
        for start in (cv.STARTS[0], cv.STARTS[1]):
            with make_sim(cfg) as w:
                w.load_body(body, start_yaw=start[0], start_xy=start[1])
                from thymio_adapt.world.modular.evaluator import make_controller

                ends.append(w.evaluate(make_controller(cfg, body, r.brain_cppn)).final_xy)
        moved += ends[0] != ends[1]
    assert moved >= 1


@pytest.mark.parametrize("value, inside", [(0.5, True), (0.3 - cv.TOLERANCE, True),
                                           (0.3 - cv.TOLERANCE - 1e-9, False),
                                           (0.6 + cv.TOLERANCE, True), (0.62001, False)])
def test_converged_means_inside_the_nudged_range_widened_by_the_tolerance(value, inside):
    assert cv.converged(value, (0.3, 0.6)) is inside


def test_a_study_reports_every_setting_and_the_reference_converged(robots):
    ladder = ((8, 20), (2, 5))
    lines = []
    result = cv.study(robots[:2], "pybullet", ladder=ladder, print_fn=lines.append)
    assert len(lines) == 2 and result["backend"] == "pybullet"
    ref = result["settings"]["8x20"]
    assert ref["converged_robots"] == 2 and ref["max_abs_diff"] == 0.0
    for row in result["robots"]:
        assert len(row["reference_nudged"]) == len(cv.STARTS)
        assert row["reference_nudged"][0] == row["fitness"]["8x20"]
        own = f"{robots[0].cfg.physics.substeps}x{robots[0].cfg.physics.solver_iterations}"
        assert row["own_setting"] == own and len(row["own_nudged"]) == len(cv.STARTS)
        low, high = min(row["reference_nudged"]), max(row["reference_nudged"])
        coarse = row["fitness"]["2x5"]
        assert row["converged"]["2x5"] == (low - cv.TOLERANCE <= coarse <= high + cv.TOLERANCE)
    assert "converged robots" in cv.summary_text(result)
    assert result["settings"]["8x20"]["rank_rho"] is None  # 2 robots: no ranking


def test_rank_agreement_is_spearmans_rho():
    assert cv.rank_agreement([0.1, 0.2, 0.3], [1, 2, 3]) == pytest.approx(1.0)
    assert cv.rank_agreement([0.3, 0.2, 0.1], [1, 2, 3]) == pytest.approx(-1.0)
    assert cv.rank_agreement([0.1, 0.3, 0.2, 0.4], [1, 2, 3, 4]) == pytest.approx(0.8)
    assert cv.rank_agreement([0.1, 0.1, 0.1], [1, 2, 3]) is None
    assert cv.rank_agreement([0.1, 0.2], [1, 2]) is None


def test_a_bags_best_comes_with_the_controller_it_earned_its_fitness_with(tmp_path, capsys):
    """Baldwinian: the learned controller, not the genome's; its nominal replay is the record."""
    from thymio_adapt.cli import main
    from thymio_adapt.studies.seed002.bag import find_dles_bags
    from thymio_adapt.studies.seed002.load import read_dles_run
    from thymio_adapt.studies.seed002.show import best_of_run, replays

    tiny = ["dles.budget.outer_population=3", "dles.budget.outer_generations=2",
            "dles.budget.inner_population=2", "dles.budget.inner_generations=2",
            "dles.physics.evaluation_time=3.0"]
    args = ["run", "seed002_quick_baldwinian", "--reps", "1", "--out", str(tmp_path), "--quiet"]
    assert main([*args, *[a for o in tiny for a in ("--set", o)]]) == 0
    (bag,) = find_dles_bags(tmp_path)
    (robot,) = cv.robots_from_bags([bag])
    run = read_dles_run(bag)
    best = best_of_run(run)
    assert robot.brain_cppn == best.controller and robot.recorded == best.fitness
    every = cv.robots_from_bags([bag], every_best=True)
    assert [r.recorded for r in every] == [b.fitness for b in run.bests]
    floor = sorted(b.fitness for b in run.bests)[-1]
    assert [r.recorded for r in cv.robots_from_bags([bag], True, floor)] == [
        b.fitness for b in run.bests if b.fitness >= floor]
    assert replays(robot.recorded, cv.evaluate(robot.cfg, robot)[0])
    capsys.readouterr()
    assert cv.main([str(bag), "--backend", "pybullet", "--json", str(tmp_path / "c.json")]) == 0
    out = capsys.readouterr().out
    assert "48x200" in out and "converged robots" in out and (tmp_path / "c.json").exists()
