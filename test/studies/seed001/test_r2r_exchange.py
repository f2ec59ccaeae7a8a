"""
Algorithm 1 on the per-robot object.

Replace the worst only when fitter, a random other robot, received genomes validated, the event
order enforced.
"""

from collections import Counter

import pytest

from thymio_adapt.adapt.neat import NeatLearnerConfig
from thymio_adapt.studies.seed001.exchange import R2RRobot
from thymio_adapt.adapt.neat.serialize import genome_to_dict

N_IN = 11


def _robot(index=0, n=2, seed=0, generations=3, **cfg):
    return R2RRobot(
        NeatLearnerConfig(population_size=20, **cfg),
        index,
        n,
        N_IN,
        2,
        seed=seed,
        generations=generations,
        name=f"epuck_{index}",
    )


def _evaluate(robot, fitness):
    records = []
    while (c := robot.next_candidate()) is not None:
        records.append(robot.finish_evaluation(fitness(c)))
    return records


def test_population_is_split_and_evaluated_in_order():
    r = _robot(n=4)
    assert r.pop_size == 5
    recs = _evaluate(r, lambda c: float(c.index))
    assert [x.individual for x in recs] == list(range(5))
    assert r.phase == R2RRobot.EXCHANGE and r.next_candidate() is None
    genome, fit = r.offer()
    assert fit == 4.0 and genome.key == recs[-1].genome_key  # own best


def test_received_replaces_the_worst_only_when_strictly_fitter():
    a, b = _robot(0), _robot(1, seed=1)
    _evaluate(a, lambda c: float(c.index + 1))  # a: 1..10, worst 1
    _evaluate(b, lambda c: 1.0)  # b's best has fitness 1
    genome, fit = b.offer()
    before = {k: g.fitness for k, g in a.learner._pop.population.items()}
    ex = a.receive(genome, fit, b.name)  # equal to a's worst: not taken
    assert not ex.accepted and ex.replaced_fitness == 1.0
    assert {k: g.fitness for k, g in a.learner._pop.population.items()} == before

    a2 = _robot(0)
    _evaluate(a2, lambda c: float(c.index + 1))
    ex = a2.receive(genome, 1.5, b.name)  # fitter than the worst (1): replaces it
    pop = a2.learner._pop.population
    assert ex.accepted and len(pop) == 10
    assert sorted(g.fitness for g in pop.values()) == [1.5] + [float(v) for v in range(2, 11)]
    assert ex.genome == genome_to_dict(genome)


def test_partner_is_a_random_other_robot():
    draws = []
    for i in range(4):
        r = _robot(i, n=4, seed=7, generations=200)
        seen = []
        for _ in range(60):
            _evaluate(r, lambda c: 0.0)
            seen.append(r.choose_partner())
            r.end_generation()
        assert i not in seen
        assert set(seen) == set(range(4)) - {i}
        assert max(Counter(seen).values()) < 35  # spread over the three others
        draws.append(seen)
    again = _robot(2, n=4, seed=7, generations=200)
    _evaluate(again, lambda c: 0.0)
    assert again.choose_partner() == draws[2][0]  # same seed and index, same stream
    alone = _robot(0, n=1)
    _evaluate(alone, lambda c: 0.0)
    assert alone.choose_partner() is None


def test_received_individual_is_flagged_when_neat_carries_it_over():
    a, b = _robot(0, copy_best=True), _robot(1, seed=1)
    _evaluate(a, lambda c: 1.0)
    _evaluate(b, lambda c: float(c.index))
    genome, _ = b.offer()
    assert a.receive(genome, 100.0, b.name).accepted  # the fittest of a's population now
    a.end_generation()
    recs = _evaluate(a, lambda c: 0.0)
    flagged = [r for r in recs if r.received]
    assert len(flagged) >= 1  # copy_best keeps its species' best unchanged
    assert all(r.received is False for r in recs if r not in flagged)


def test_bad_genomes_are_rejected_and_counted():
    a, b = _robot(0), _robot(1, seed=1)
    _evaluate(a, lambda c: 0.0)
    _evaluate(b, lambda c: 2.0)
    d, fit = b.offer_dict()
    d["connections"][0]["in"] = -999  # dangling: no such input
    ex = a.receive_dict(d, fit, b.name)
    assert not ex.accepted and ex.reason == "dangling" and a.rejected["dangling"] == 1
    a2 = _robot(0)
    _evaluate(a2, lambda c: 0.0)
    ex = a2.receive_dict(b.offer_dict()[0], fit, a2.name)  # its own name as sender
    assert ex.reason == "own_message" and a2.rejected_total == 1
    a3 = _robot(0)
    _evaluate(a3, lambda c: 0.0)
    assert a3.receive_dict(*b.offer_dict(), b.name).accepted


def test_events_out_of_order_fail():
    r = _robot()
    with pytest.raises(RuntimeError):
        r.offer()
    with pytest.raises(RuntimeError):
        r.end_generation()
    _evaluate(r, lambda c: 0.0)
    with pytest.raises(RuntimeError):
        r.finish_evaluation(1.0)
    other = _robot(1, seed=1)
    _evaluate(other, lambda c: 1.0)
    r.receive(*other.offer(), other.name)
    with pytest.raises(RuntimeError):
        r.receive(*other.offer(), other.name)  # one receipt per generation
    r.end_generation()
    assert r.generation == 1 and r.phase == R2RRobot.EVALUATE


def test_run_ends_after_the_last_generation():
    r = _robot(n=1, generations=2)
    for _ in range(2):
        _evaluate(r, lambda c: 0.0)
        r.end_generation()
    assert r.done and r.next_candidate() is None
