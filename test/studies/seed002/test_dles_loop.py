"""DLES outer/inner loops: variants, records, determinism over workers, resume."""

import json

import pytest

from thymio_adapt.studies.seed002.evolution import (
    CHECKPOINT,
    DlesEvaluation,
    DlesGenerationBest,
    _Outer,
    run_dles,
)
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.studies.seed002.genome import cppn_to_dict

FAKE = "support.dles_fakes:FakeEvaluator"
TINY = {
    "outer_population": 4,
    "outer_generations": 2,
    "inner_population": 4,
    "inner_generations": 3,
}


def cfg(variant, **budget):
    return dles_config(variant=variant, budget={**TINY, **budget})


def run(c, tmp_path, name, workers=1, evaluator=FAKE, seed=1):
    return list(run_dles(c, tmp_path / name, workers=workers, seed=seed, evaluator=evaluator))


def initial_brains(c, seed=1):
    outer = _Outer(c, seed)
    outer.start()
    return {k: cppn_to_dict(g.brain) for k, g in outer.population.items()}


def gen0_state(tmp_path, name):
    data = json.loads((tmp_path / name / CHECKPOINT).read_text())
    assert data["generation"] == 0
    return {d["key"]: d for d in data["state"]["population"]}


@pytest.mark.parametrize("variant", ["evolution_only", "baldwinian", "lamarckian"])
def test_record_counts_follow_the_budget(variant, tmp_path):
    c = cfg(variant)
    recs = run(c, tmp_path, variant)
    evals = [r for r in recs if isinstance(r, DlesEvaluation)]
    bests = [r for r in recs if isinstance(r, DlesGenerationBest)]
    assert len(evals) == c.budget.evaluations(c.learning)
    assert len(bests) == c.budget.outer_generations
    assert all(r.variant == variant for r in evals)
    if c.learning:
        inner = [r for r in evals if r.inner_generation is not None]
        assert {r.inner_generation for r in inner} == set(range(c.budget.inner_generations))


def test_baldwinian_keeps_the_genome_controller_and_takes_the_learned_fitness(tmp_path):
    c = cfg("baldwinian", outer_generations=1)
    recs = run(c, tmp_path, "b")
    state = gen0_state(tmp_path, "b")
    brains = initial_brains(c)
    assert all(state[k]["brain"] == brains[k] for k in brains)
    evals = [r for r in recs if isinstance(r, DlesEvaluation)]
    for i, k in enumerate(sorted(state)):
        learned = max(
            r.fitness for r in evals if r.individual == i and r.inner_generation is not None
        )
        assert state[k]["fitness"] == pytest.approx(learned)


def test_lamarckian_overwrites_the_controller_when_learning_did_better(tmp_path):
    c = cfg("lamarckian", outer_generations=1)
    recs = run(c, tmp_path, "l")
    state = gen0_state(tmp_path, "l")
    brains = initial_brains(c)
    evals = [r for r in recs if isinstance(r, DlesEvaluation)]
    best = [r for r in recs if isinstance(r, DlesGenerationBest)][0]
    changed = 0
    for i, k in enumerate(sorted(state)):
        inner = [r for r in evals if r.individual == i and r.inner_generation is not None]
        inherited = [r for r in inner if r.inner_generation == 0][
            -1
        ].fitness  # evaluated last (highest key)
        learned = max(r.fitness for r in inner)
        assert state[k]["fitness"] == pytest.approx(learned)
        outer_eval = [r for r in evals if r.individual == i and r.inner_generation is None][0]
        assert (state[k]["brain"] != brains[k]) == (learned > inherited)
        if state[k]["brain"] != brains[k]:
            changed += 1
            # the genome now carries the learned controller: its outer evaluation scores the
            # learned best
            assert outer_eval.fitness == pytest.approx(learned)
    assert changed > 0 and best.overwritten == changed


def test_same_seed_same_run_with_1_and_2_workers(tmp_path):
    c = cfg("lamarckian")
    one = run(c, tmp_path, "w1", workers=1)
    two = run(c, tmp_path, "w2", workers=2)
    assert one == two
    other = run(c, tmp_path, "s2", seed=2)
    assert other != one


def test_resume_from_the_last_finished_generation(tmp_path):
    c = cfg("lamarckian", outer_generations=3)
    full = run(c, tmp_path, "full")
    it = run_dles(c, tmp_path / "part", seed=1, evaluator=FAKE)
    first = []
    for r in it:
        first.append(r)
        if isinstance(r, DlesGenerationBest):
            break
    it.close()  # interrupted after generation 0
    rest = run(c, tmp_path, "part")
    assert first + rest == full
    assert run(c, tmp_path, "part") == []  # finished: nothing more to do


def test_checkpoint_of_another_config_is_refused(tmp_path):
    run(cfg("lamarckian", outer_generations=1), tmp_path, "x")
    with pytest.raises(ValueError, match="another configuration"):
        run(cfg("baldwinian", outer_generations=1), tmp_path, "x")


def test_bodies_that_cannot_move_score_zero_with_the_reason_counted(tmp_path):
    fake = "support.dles_fakes:NoActuatorEvaluator"
    recs = run(cfg("evolution_only"), tmp_path, "n", evaluator=fake)
    bests = [r for r in recs if isinstance(r, DlesGenerationBest)]
    assert all(dict(b.reasons) == {"no_actuators": TINY["outer_population"]} for b in bests)
    assert all(r.fitness == 0.0 for r in recs if isinstance(r, DlesEvaluation))


def test_real_world_run_is_deterministic_over_workers(tmp_path):
    c = dles_config(
        variant="lamarckian",
        arena="escape_room",
        budget={
            "outer_population": 4,
            "outer_generations": 2,
            "inner_population": 3,
            "inner_generations": 2,
        },
        physics={"evaluation_time": 2.0},
    )
    one = run(c, tmp_path, "r1", workers=1, evaluator=None, seed=5)
    two = run(c, tmp_path, "r2", workers=2, evaluator=None, seed=5)
    assert one == two
    assert any(r.reason == "ok" for r in one if isinstance(r, DlesEvaluation))
