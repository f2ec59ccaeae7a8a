"""
The adaptation engine's event protocol, re-evaluation, broadcasts, evolution.

The agent's filter and rejects.
"""

import math

import numpy as np
import pytest

from thymio_adapt.adapt.agent import RobotAgent
from thymio_adapt.adapt.engine import make_engine
from thymio_adapt.adapt.social import SocialFilter, Verdict
from thymio_adapt.config import config_from_dict
from thymio_adapt.records import GenomeBroadcast, MemomeBroadcast, StepKind

#: the project's rules before issue 7 (the event protocol tested here); the original code's rules,
#: the defaults, are tested in test_fidelity.py
LEGACY = {
    "social": {"full_store": "evict_oldest", "delivery_order": "sender"},
    "evolution": {
        "full_store": "evict_oldest",
        "tournament_replacement": False,
        "empty_store": "mutate_own",
        "clear_memome_store": False,
        "initial_evaluation": "counted",
    },
    "learning": {"sigma_after_social": False},
    "task": {"rotation_divisor": "twice_max_speed"},
}


def with_legacy(overrides: dict) -> dict:
    out = {k: dict(v) for k, v in LEGACY.items()}
    for key, value in overrides.items():
        if isinstance(value, dict) and key in out:
            out[key].update(value)
        else:
            out[key] = value
    return out


def engine(seed=0, **overrides):
    cfg = config_from_dict(with_legacy(overrides))
    return make_engine(cfg, "thymio_0", np.random.default_rng(seed))


def agent(seed=0, **overrides):
    """
    Return an engine behind the robot's social filter.

    As the runner and the ROS graph drive it.
    """
    cfg = config_from_dict(with_legacy(overrides))
    e = make_engine(cfg, "thymio_0", np.random.default_rng(seed))
    return RobotAgent(e, SocialFilter.for_config(cfg, "thymio_0", e.parts.space))


def good_memome(**kw):
    base = {
        "sender": "thymio_1",
        "generation": 0,
        "evaluation": 3,
        "active_sensors": (True,) * 7,
        "weights": tuple(np.linspace(-1, 1, 16)),
        "fitness": 50_000.0,
    }
    base.update(kw)
    return MemomeBroadcast(**base)


def good_genome(**kw):
    base = {
        "sender": "thymio_1",
        "generation": 0,
        "evaluation": 3,
        "active_sensors": (True, False) * 3 + (True,),
        "fitness": 1000.0,
    }
    base.update(kw)
    return GenomeBroadcast(**base)


def test_first_evaluation_is_the_initial_memome():
    e = engine()
    c = e.next_candidate()
    assert c.kind is StepKind.INITIAL
    assert e.next_candidate() is c
    out = e.finish_evaluation(123.0)
    assert (
        out.record.current_fitness == 123.0 and out.record.evaluation == 0 and out.record.age == 1
    )


def test_reevaluation_blends_80_old_20_new():
    e = engine(learning={"reevaluation_rate": 1.0})
    e.finish_evaluation(1000.0)
    assert e.next_candidate().kind is StepKind.REEVALUATION
    out = e.finish_evaluation(2000.0)
    assert out.record.current_fitness == pytest.approx(0.8 * 1000 + 0.2 * 2000)
    assert out.record.step_kind is StepKind.REEVALUATION


def test_reevaluation_rate_is_20_percent():
    e = engine(seed=4, evaluations=5000, social={"enabled": False})
    kinds = []
    for _ in range(5000):
        kinds.append(e.next_candidate().kind)
        e.finish_evaluation(1.0)
    share = kinds[1:].count(StepKind.REEVALUATION) / (len(kinds) - 1)
    assert share == pytest.approx(0.2, abs=0.02)


def test_es_accepts_better_and_rejects_worse_with_sigma_rules():
    e = engine(learning={"reevaluation_rate": 0.0}, social={"enabled": False})
    e.finish_evaluation(100.0)
    worse = e.next_candidate()
    assert worse.kind is StepKind.INDIVIDUAL
    before = e.state.weights.copy()
    rec = e.finish_evaluation(50.0).record
    assert not rec.accepted and rec.sigma == 2.0 and np.array_equal(e.state.weights, before)
    better = e.next_candidate()
    rec = e.finish_evaluation(150.0).record
    assert rec.accepted and rec.sigma == 0.01 and rec.current_fitness == 150.0
    assert np.array_equal(e.state.weights, better.weights)


def test_social_step_uses_newest_received_memome():
    e = engine(learning={"reevaluation_rate": 0.0}, social={"rate": 1.0})
    e.finish_evaluation(10.0)
    e.next_candidate  # noqa: B018 - nothing pending yet after finish
    e.receive_memome(good_memome(evaluation=1, weights=(0.5,) * 16))
    e.receive_memome(good_memome(evaluation=2, weights=(-0.5,) * 16))
    c = e.next_candidate()
    assert c.kind is StepKind.SOCIAL
    assert np.allclose(c.weights, -0.5)  # LIFO: the last received
    e.finish_evaluation(5.0)
    c2 = e.next_candidate()
    assert c2.kind is StepKind.SOCIAL and np.allclose(c2.weights, 0.5)
    e.finish_evaluation(5.0)
    assert e.next_candidate().kind is StepKind.INDIVIDUAL  # store empty: individual learning


@pytest.mark.parametrize("threshold", [0.0, 0.3, 0.75])
def test_memome_broadcast_only_above_threshold(threshold):
    e = engine(social={"threshold": threshold}, learning={"reevaluation_rate": 1.0})
    limit = threshold * 105000
    below = e.finish_evaluation(limit - 1.0)
    assert below.memome is None
    e2 = engine(social={"threshold": threshold})
    above = e2.finish_evaluation(limit + 1.0)
    assert above.memome is not None and above.memome.fitness == limit + 1.0
    assert len(above.memome.weights) == 16 and above.memome.sender == "thymio_0"


def test_no_memome_broadcast_without_social_learning_and_no_genome_without_evolution():
    out = engine(social={"enabled": False}).finish_evaluation(90_000.0)
    assert out.broadcasts == []


def test_genome_broadcast_every_evaluation_with_evolution():
    e = engine(evolution={"enabled": True}, social={"enabled": False})
    for k in range(3):
        out = e.finish_evaluation(float(k))
        assert out.genome is not None and out.genome.evaluation == k


def test_new_individual_after_lifetime():
    e = engine(
        seed=2, evaluations=30, evolution={"enabled": True, "lifetime": 10, "mutation_rate": 0.0}
    )
    first_weights = e.state.weights.copy()
    donor = (False,) * 7
    e.receive_genome(good_genome(active_sensors=donor, fitness=1e4))
    for _ in range(10):
        e.finish_evaluation(5.0)
    assert e.state.generation == 1 and e.state.age == 0
    assert len(e.genome_store) == 0  # cleaned
    assert e.state.fitness is None and e.next_candidate().kind is StepKind.INITIAL
    assert not np.array_equal(e.state.weights, first_weights)
    assert e.learner.sigma == 1.0
    # crossover with the all-inactive winner can only switch sensors off
    assert not np.any(e.state.genome & ~np.array(e.next_candidate().genome))
    rec = e.finish_evaluation(1.0).record
    assert rec.generation == 1 and rec.age == 1 and rec.evaluation == 10


def test_budget_is_enforced():
    e = engine(evaluations=2)
    e.finish_evaluation(1.0)
    e.finish_evaluation(1.0)
    assert e.done
    with pytest.raises(RuntimeError):
        e.finish_evaluation(1.0)


def test_non_finite_fitness_is_refused():
    with pytest.raises(ValueError):
        engine().finish_evaluation(math.nan)


@pytest.mark.parametrize(
    "bad",
    [
        {"weights": (math.nan,) + (0.0,) * 15},
        {"weights": (math.inf,) * 16},
        {"weights": (0.0,) * 15},
        {"weights": (0.0,) * 17},
        {"weights": (1e9,) * 16},
        {"weights": (4.5,) * 16},
        {"active_sensors": (True,) * 6},
        {"fitness": math.nan},
        {"fitness": 1e12},
        {"sender": "thymio_0"},
        {"sender": ""},
    ],
)
def test_hostile_memomes_are_rejected_counted_and_never_adopted(bad):
    a = agent(learning={"reevaluation_rate": 0.0}, social={"rate": 1.0})
    a.finish_evaluation(10.0, 1.0)
    assert a.receive(good_memome(stamp=1.0, **bad)) is Verdict.REJECTED
    assert a.rejected_total == 1 and not a.inbox
    assert a.finish_evaluation(1.0, 2.0).record.rejected_messages == 1
    assert len(a.engine.memome_store) == 0
    assert a.next_candidate().kind is StepKind.INDIVIDUAL


@pytest.mark.parametrize(
    "bad",
    [
        {"active_sensors": (True,) * 8},
        {"active_sensors": (1, 0, 1, 0, 1, 0, 1)},
        {"fitness": math.inf},
        {"sender": "thymio_0"},
    ],
)
def test_hostile_genomes_are_rejected(bad):
    a = agent(evolution={"enabled": True})
    assert a.receive(good_genome(**bad)) is Verdict.REJECTED
    a.finish_evaluation(1.0, 1.0)
    assert len(a.engine.genome_store) == 0 and a.rejected_total == 1


def test_good_broadcasts_wait_in_the_inbox_until_the_next_boundary():
    a = agent(learning={"reevaluation_rate": 0.0}, social={"rate": 1.0})
    a.finish_evaluation(10.0, 1.0)
    assert a.receive(good_memome(stamp=1.0)) is Verdict.ACCEPTED
    assert len(a.engine.memome_store) == 0 and len(a.inbox) == 1  # sent at this boundary
    a.finish_evaluation(5.0, 2.0)
    assert not a.inbox
    assert a.next_candidate().kind is StepKind.SOCIAL


def test_own_echo_is_skipped_not_counted():
    a = agent()
    own = good_memome(sender="thymio_0")
    a.sent(own)
    assert a.receive(own) is Verdict.ECHO
    assert a.receive(own) is Verdict.REJECTED  # a second copy is a forgery
    assert a.rejected_total == 1


def test_same_seed_same_decisions_other_seed_differs():
    def trace(seed):
        e = engine(seed=seed, evaluations=60, evolution={"enabled": True, "lifetime": 20})
        out = []
        for k in range(60):
            c = e.next_candidate()
            out.append((int(c.kind), tuple(np.round(c.weights, 12)), tuple(c.genome)))
            e.finish_evaluation(float((k * 37) % 11))
            if k % 3 == 0:
                e.receive_memome(good_memome(evaluation=k))
        return out

    assert trace(1) == trace(1)
    assert trace(1) != trace(2)


@pytest.mark.parametrize("rule", ["none", "baldwinian", "lamarckian"])
def test_inheritance_rule_decides_the_new_individuals_memome(rule):
    e = engine(
        seed=3,
        evaluations=20,
        learning={"reevaluation_rate": 0.0},
        social={"enabled": False},
        evolution={"enabled": True, "lifetime": 5, "inheritance": rule},
    )
    born = e.state.weights.copy()
    e.finish_evaluation(1.0)
    for k in range(4):
        learned = e.next_candidate().weights
        e.finish_evaluation(10.0 + k)  # every challenger is better: it becomes the memome
    assert e.state.generation == 1
    child = e.state.weights
    assert np.array_equal(child, e.state.inherited)
    assert not np.array_equal(learned, born)
    if rule == "baldwinian":
        assert np.array_equal(child, born)  # what the parent was born with
    elif rule == "lamarckian":
        assert np.array_equal(child, learned)  # what the parent learned
    else:
        assert not np.array_equal(child, born) and not np.array_equal(child, learned)  # fresh
