"""
Seed-002 records: the controller that earned each best its fitness, replayed.

For every variant the generation best stores the controller whose evaluation is its assigned
fitness, and replaying it gives that fitness: exactly with the pure stand-in evaluator, within
``show.REPLAY_TOLERANCE`` in pybullet (a fresh world; the world's evaluation depends on what it
evaluated before). ``rerun`` of a seed-002 bag says MATCH, and DIFFERENT for an altered bag;
``--set`` renames a seed-002 variant, its budget included.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from support.dles_fakes import FakeEvaluator
from thymio_adapt.cli import main
from thymio_adapt.studies.seed002.bag import DlesBagWriter, find_dles_bags
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.studies.seed002.evolution import DlesGenerationBest, run_dles
from thymio_adapt.studies.seed002.load import read_dles_run
from thymio_adapt.studies.seed002.rerun import REPLAY, replay_bests, rerun_seed002
from thymio_adapt.studies.seed002.runner import expand_dles
from thymio_adapt.studies.seed002.show import REPLAY_TOLERANCE, replay_fitness, replays
from thymio_adapt.running.rerun import RerunReport

VARIANTS = ["evolution_only", "baldwinian", "lamarckian"]
FAKE_BUDGET = {"outer_population": 4, "outer_generations": 3, "inner_population": 4,
               "inner_generations": 3}
#: the smallest budget, 3 s evaluations: a run takes a few seconds in pybullet
TINY = ["dles.budget.outer_population=3", "dles.budget.outer_generations=2",
        "dles.budget.inner_population=2", "dles.budget.inner_generations=2",
        "dles.physics.evaluation_time=3.0"]


def fake_bests(variant, tmp_path, seed=1):
    c = dles_config(variant=variant, budget=FAKE_BUDGET)
    recs = run_dles(c, tmp_path / variant, seed=seed, evaluator="support.dles_fakes:FakeEvaluator")
    return [r for r in recs if isinstance(r, DlesGenerationBest)]


@pytest.mark.parametrize("variant", VARIANTS)
def test_each_best_stores_the_controller_whose_evaluation_is_its_fitness(variant, tmp_path):
    fake = FakeEvaluator(None, {"connections": []})
    bests = fake_bests(variant, tmp_path)
    assert bests and all(b.controller is not None for b in bests)
    for b in bests:
        assert fake.evaluate(b.controller) == b.fitness  # exactly: the stand-in is pure
        if variant != "baldwinian":  # the genome carries it (Lamarckian: written back or as good)
            assert fake.evaluate(b.genome["brain"]) == b.fitness
    if variant == "evolution_only":
        assert all(b.controller == b.genome["brain"] for b in bests)


def test_a_baldwinian_genome_alone_does_not_replay_its_assigned_fitness(tmp_path):
    """The learned controller is not inherited: without the record it is lost."""
    fake = FakeEvaluator(None, {"connections": []})
    bests = fake_bests("baldwinian", tmp_path)
    assert any(fake.evaluate(b.genome["brain"]) < b.fitness for b in bests)
    assert all(fake.evaluate(b.genome["brain"]) <= b.fitness for b in bests)


@pytest.fixture(scope="module")
def tiny_bags(tmp_path_factory):
    """One tiny pybullet run per variant, through the command line."""
    out = tmp_path_factory.mktemp("records") / "s"
    bags = {}
    for v in VARIANTS:
        args = ["run", f"seed002_quick_{v}", "--reps", "1", "--out", str(out / v), "--quiet"]
        assert main([*args, *[a for o in TINY for a in ("--set", o)]]) == 0
        (bags[v],) = find_dles_bags(out / v)
    return bags


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_every_variants_stored_best_replays_to_its_recorded_fitness(variant, tiny_bags, capsys):
    run = read_dles_run(tiny_bags[variant])
    assert len(run.bests) == 2 and all(b.controller is not None for b in run.bests)
    for b in run.bests:
        replayed = replay_fitness(run.config.dles, b)
        assert replays(b.fitness, replayed), (b.fitness, replayed, REPLAY_TOLERANCE)
    capsys.readouterr()
    out = tiny_bags[variant].parent / "best.png"
    assert main(["show", str(tiny_bags[variant]), "--best", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "matches" in said or "within the replay tolerance" in said, said
    assert out.is_file()


def test_rerun_of_a_seed002_bag_matches_and_tells_an_altered_bag_apart(tiny_bags, tmp_path,
                                                                       capsys):
    bag = tiny_bags["baldwinian"]
    capsys.readouterr()
    assert main(["rerun", str(bag)]) == 0
    said = capsys.readouterr().out
    assert "MATCH" in said and "DIFFERENT" not in said, said
    # the same records with the last best's controller's weights changed
    run = read_dles_run(bag)
    altered = tmp_path / "altered"
    with DlesBagWriter(altered, run.config_yaml, run.name) as w:
        recs = sorted(run.evaluations + run.bests, key=lambda r: (r.outer_generation,
                                                                  hasattr(r, "genome")))
        for seq, rec in enumerate(recs):
            if rec is run.bests[-1]:
                links = [[i, o, w + 1.0, e, n] for i, o, w, e, n in rec.controller["connections"]]
                rec = replace(rec, controller={**rec.controller, "connections": links})
            w.write(rec, seq)
    assert main(["rerun", str(altered)]) == 1
    said = capsys.readouterr().out
    assert "DIFFERENT" in said and "generation-best record" in said, said


def test_replaying_the_bests_catches_a_fitness_the_controller_does_not_earn(tiny_bags):
    run = read_dles_run(tiny_bags["evolution_only"])
    assert replay_bests(RerunReport(run.path), run).ok
    run.bests[0] = replace(run.bests[0], fitness=run.bests[0].fitness + 10 * REPLAY_TOLERANCE)
    report = replay_bests(RerunReport(run.path), run)
    assert not report.ok and [m[:2] for m in report.mismatches] == [(REPLAY, 0)]
    run.bests[1] = replace(run.bests[1], controller=None)
    assert len(replay_bests(RerunReport(run.path), run).mismatches) == 2


def test_a_rerun_is_the_house_one(tiny_bags):
    """The whole repetition runs again: every record is compared, then every best replayed."""
    run = read_dles_run(tiny_bags["lamarckian"])
    report = rerun_seed002(tiny_bags["lamarckian"])
    assert report.ok and report.records == len(run.evaluations) + 2 * len(run.bests)


def test_set_renames_a_seed002_variant_its_budget_included(capsys):
    _, (tiny,) = expand_dles(["seed002_quick_lamarckian"], TINY)
    assert tiny.name == ("seed002_quick_lamarckian__dles.physics.evaluation_time-3.0"
                         "__dles.budget-3x2x2x2")
    _, (setup,) = expand_dles(["seed002_quick_lamarckian"], ["dles.budget=setup3"])
    assert setup.name == "seed002_quick_lamarckian__dles.budget-setup3"
    _, (same,) = expand_dles(["seed002_quick_lamarckian"], ["seed=4", "repetitions=1", "label=x"])
    assert same.name == "seed002_quick_lamarckian"
    _, (named,) = expand_dles(["seed002_quick_lamarckian"], [*TINY, "name=mine"])
    assert named.name == "mine"
    assert main(["config", "seed002_quick_lamarckian", "--set",
                 "dles.budget.outer_population=3"]) == 0
    assert "name: seed002_quick_lamarckian__dles.budget-3x4x6x3\n" in capsys.readouterr().out


def test_the_bag_of_a_set_run_lands_under_its_own_name(tiny_bags):
    bag = tiny_bags["lamarckian"]
    assert Path(bag).parent.name == expand_dles(["seed002_quick_lamarckian"], TINY)[1][0].name
