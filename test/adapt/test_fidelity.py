"""
Seed-000 fidelity (issue 7).

The original code's rules are the defaults, each former project rule is a named option, and every
test here fails on the operator mutant it names.

Original code = ci-group/Thymio_swarm ``original_code_ICES.py`` (OC, line numbers of commit
ebc1651).
"""

import math
from collections import Counter

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.adapt.agent import RobotAgent
from thymio_adapt.adapt.engine import make_engine
from thymio_adapt.adapt.genome import GenomeStore
from thymio_adapt.adapt.memome import MemomeStore
from thymio_adapt.analysis.metrics import RunMetrics
from thymio_adapt.analysis.sources import (
    max_source_share,
    per_receiver,
    social_sources,
    variant_sources,
)
from thymio_adapt.analysis.summary import variant_summary
from thymio_adapt.config import config_from_dict
from thymio_adapt.records import FitnessRecord, GenomeBroadcast, MemomeBroadcast, StepKind
from thymio_adapt.running.seeding import delivery_rng
from thymio_adapt.tasks.obstacle_avoidance import ObstacleAvoidance

ALL = (True,) * 7


def cfg_of(**kw):
    return config_from_dict(kw)


def engine(seed=0, **kw):
    return make_engine(cfg_of(**kw), "thymio_0", np.random.default_rng(seed))


def agent(seed=0, index=0, **kw):
    cfg = cfg_of(**kw)
    return RobotAgent(
        make_engine(cfg, "thymio_0", np.random.default_rng(seed)),
        delivery_rng=delivery_rng(cfg.seed, index),
    )


def memome(sender="thymio_1", evaluation=3, weights=None, stamp=0.0, sensors=ALL):
    w = tuple(np.linspace(-1, 1, 16)) if weights is None else tuple(weights)
    return MemomeBroadcast(sender, 0, evaluation, sensors, w, 50_000.0, stamp)


def genome(sender="thymio_1", sensors=ALL, fitness=1000.0, stamp=0.0, evaluation=3, generation=0):
    return GenomeBroadcast(sender, generation, evaluation, tuple(sensors), fitness, stamp)


def start(e, fitness=100.0):
    """Finish the initial evaluation (outside the lifetime by default: no record)."""
    assert e.next_candidate().kind is StepKind.INITIAL
    return e.finish_evaluation(fitness)


# -- task: rotation penalty (OC 480-487) -------------------------------------------------------
def test_rotation_penalty_on_a_partial_turn_divides_by_the_max_speed_and_clips():
    task = ObstacleAvoidance(cfg_of())
    motors = np.array([[300.0, 150.0], [300.0, -300.0], [200.0, 200.0], [-100.0, 50.0]])
    reward = task.step_reward(motors, np.zeros((4, 7)))
    # s_rot = |l - r| / 300: 0.5 -> 450·0.5; 2 -> clipped to 1 -> 0; 0 -> 400; 0.5 -> -50·0.5
    assert reward == pytest.approx([225.0, 0.0, 400.0, -25.0])
    old = ObstacleAvoidance(cfg_of(task={"rotation_divisor": "twice_max_speed"}))
    assert old.step_reward(motors[:1], np.zeros((1, 7))) == pytest.approx([337.5])


def test_sensor_penalty_uses_the_nearest_obstacle_over_all_sensors():
    task = ObstacleAvoidance(cfg_of())
    raw = np.zeros((1, 7))
    raw[0, 6] = 2250.0  # a back sensor at half range
    assert task.step_reward(np.array([[300.0, 300.0]]), raw) == pytest.approx([300.0])


# -- stores (OC 691-706) -----------------------------------------------------------------------
def test_full_memome_store_ignores_new_arrivals_and_pops_lifo():
    e = engine(social={"store_size": 2, "rate": 1.0}, learning={"reevaluation_rate": 0.0})
    start(e)
    for k in range(3):
        e.receive_memome(memome(evaluation=k, weights=[0.1 * (k + 1)] * 16))
    assert len(e.memome_store) == 2
    used = []
    for _ in range(2):
        c = e.next_candidate()
        assert c.kind is StepKind.SOCIAL
        used.append(c.source.evaluation)
        e.finish_evaluation(1.0)
    assert used == [1, 0]  # the third arrival was ignored; LIFO among the kept
    assert e.next_candidate().kind is StepKind.INDIVIDUAL
    s = MemomeStore(2, "evict_oldest")
    for k in range(3):
        s.push(memome(evaluation=k))
    assert [s.pop().evaluation, s.pop().evaluation] == [2, 1]


@pytest.mark.parametrize("store, last", [("current_generation", 100.0), ("every_arrival", 5.0)])
def test_full_genome_store_ignores_new_genomes(store, last):
    e = engine(evolution={"enabled": True, "store_size": 2, "genome_store": store})
    a, b, c = (True,) * 7, (False,) * 7, (True, False) * 3 + (True,)
    e.receive_genome(genome(sensors=a, fitness=1.0))
    e.receive_genome(genome(sensors=a, fitness=5.0))  # not full: fitness replaced
    e.receive_genome(genome(sensors=b, fitness=2.0))
    e.receive_genome(genome(sensors=c, fitness=3.0))  # full: ignored
    # full: the paper's store still takes the update (III-F), the old one does not (OC 691)
    e.receive_genome(genome(sensors=a, fitness=100.0))
    assert {tuple(g): f for g, f in e.genome_store.items()} == {a: last, b: 2.0}
    old = GenomeStore(2, "evict_oldest")
    for g, f in ((a, 1.0), (b, 2.0), (c, 3.0)):
        old.add(g, f)
    assert {tuple(g) for g, _ in old.items()} == {b, c}


def test_new_genome_empties_both_stores():
    for clear, left in ((True, 0), (False, 1)):
        e = engine(
            evolution={"enabled": True, "lifetime": 2, "clear_memome_store": clear},
            social={"rate": 0.0},
        )
        start(e)
        e.receive_memome(memome())
        e.receive_genome(genome())
        e.finish_evaluation(1.0)
        assert len(e.memome_store) == 1 and len(e.genome_store) == 1
        e.finish_evaluation(1.0)  # end of lifetime: new genome
        assert e.state.generation == 1
        assert len(e.genome_store) == 0 and len(e.memome_store) == left


# -- evolution: tournament with replacement, crossover (OC 552-578) ----------------------------
def _children(replacement, n=2000):
    e = engine(
        seed=1,
        evolution={"enabled": True, "mutation_rate": 0.0, "tournament_replacement": replacement},
    )
    strong, weak = np.array(ALL), np.zeros(7, dtype=bool)
    ops = e.parts.genome
    rng = np.random.default_rng(5)
    out = []
    for _ in range(n):
        ops.store.add(strong, 10.0)
        ops.store.add(weak, 1.0)
        out.append(ops.child(strong, rng))
    return out


def test_tournament_draws_with_replacement():
    # own genome = the strong one: a child differs from it only when the weak genome won, which
    # with replacement happens when both draws hit it (1/4); without replacement never
    kids = _children(True)
    share = np.mean([not k.all() for k in kids])
    assert share == pytest.approx(0.25 * 127 / 128, abs=0.03)
    assert not any(not k.all() for k in _children(False, 300))


def test_child_is_a_uniform_crossover_of_own_genome_and_winner():
    e = engine(seed=2, evolution={"enabled": True, "mutation_rate": 0.0, "tournament_size": 1})
    ops = e.parts.genome
    own = np.array([True, False] * 3 + [True])
    winner = ~own
    rng = np.random.default_rng(9)
    taken = []
    for _ in range(400):
        ops.store.add(winner, 1.0)
        child = ops.child(own, rng)
        assert len(ops.store) == 0  # cleaned
        taken.append(child == winner)  # bit-wise: came from the winner
    taken = np.array(taken)
    assert taken.mean() == pytest.approx(0.5, abs=0.04)  # each bit from either parent, p = 1/2
    mixed = (taken.sum(axis=1) > 0) & (taken.sum(axis=1) < 7)
    assert mixed.mean() > 0.9  # children mix both parents


def test_empty_store_gives_a_random_genome():
    e = engine(seed=3, evolution={"enabled": True, "mutation_rate": 0.0})
    own = np.array(ALL)
    rng = np.random.default_rng(0)
    kids = np.array([e.parts.genome.child(own, rng) for _ in range(500)])
    assert (~kids).mean() == pytest.approx(0.3, abs=0.04)  # inactive chance 0.3 (OC 549)
    old = engine(
        seed=3, evolution={"enabled": True, "mutation_rate": 0.0, "empty_store": "mutate_own"}
    )
    assert all(old.parts.genome.child(own, rng).all() for _ in range(50))


# -- learning: σ after social steps (OC 636-645), social rate, what is broadcast ----------------
@pytest.mark.parametrize("after_social, sigmas", [(True, [2.0, 0.01]), (False, [1.0, 1.0])])
def test_social_step_updates_sigma_like_an_individual_step(after_social, sigmas):
    e = engine(
        learning={"reevaluation_rate": 0.0, "sigma_after_social": after_social},
        social={"rate": 1.0},
    )
    start(e, 100.0)
    got = []
    for fitness in (50.0, 150.0):  # failure, then success
        e.receive_memome(memome())
        assert e.next_candidate().kind is StepKind.SOCIAL
        got.append(e.finish_evaluation(fitness).record.sigma)
    assert got == sigmas


def test_social_rate_is_30_percent_of_learning_steps():
    e = engine(
        seed=7,
        evaluations=3000,
        learning={"reevaluation_rate": 0.0},
        social={"store_size": 10_000},
    )
    start(e, 1e9)  # nothing ever beats it: state stays
    kinds = []
    for _ in range(3000):
        e.receive_memome(memome())
        kinds.append(e.next_candidate().kind)
        e.finish_evaluation(1.0)
    assert kinds.count(StepKind.SOCIAL) / len(kinds) == pytest.approx(0.3, abs=0.03)


def test_the_champion_is_broadcast_not_the_challenger():
    e = engine(learning={"reevaluation_rate": 0.0}, social={"rate": 0.0, "threshold": 0.0})
    start(e, 100.0)
    champion = e.state.weights.copy()
    loser = e.next_candidate()
    out = e.finish_evaluation(50.0)  # challenger rejected
    assert not np.allclose(loser.weights, champion)
    assert np.array_equal(out.memome.weights, champion) and out.memome.fitness == 100.0
    winner = e.next_candidate()
    out = e.finish_evaluation(200.0)  # challenger accepted: it is the champion now
    assert np.array_equal(out.memome.weights, winner.weights) and out.memome.fitness == 200.0


def test_recombination_takes_weights_active_in_both_genomes_and_the_biases():
    e = engine(learning={"reevaluation_rate": 0.0}, social={"rate": 1.0})
    start(e)
    own = e.state.weights.copy()
    sender = (True, True, False, False, True, True, True)
    e.receive_memome(memome(weights=[0.5] * 16, sensors=sender))
    c = e.next_candidate()
    take = np.array(sender + (True,) + sender + (True,))
    assert np.allclose(c.weights[take], 0.5) and np.array_equal(c.weights[~take], own[~take])
    assert c.source.sender == "thymio_1" and c.source.evaluation == 3


# -- the first evaluation of an individual is outside its lifetime (OC 597-606) ----------------
def test_first_evaluation_is_outside_the_budget_and_the_age():
    e = engine(evaluations=5)
    outs = []
    while not e.done:
        outs.append(e.finish_evaluation(10.0))
    assert len(outs) == 6 and outs[0].record is None and outs[0].broadcasts == []
    recs = [o.record for o in outs[1:]]
    assert [r.evaluation for r in recs] == [0, 1, 2, 3, 4] and [r.age for r in recs] == [
        1,
        2,
        3,
        4,
        5,
    ]
    e = engine(evaluations=6, evolution={"enabled": True, "lifetime": 3})
    recs = []
    while not e.done:
        o = e.finish_evaluation(10.0)
        if o.record is not None:
            recs.append(o.record)
        else:
            assert o.broadcasts == []
    assert [(r.generation, r.age) for r in recs] == [
        (0, 1),
        (0, 2),
        (0, 3),
        (1, 1),
        (1, 2),
        (1, 3),
    ]
    assert e.evaluations == 6
    counted = engine(evaluations=5, evolution={"initial_evaluation": "counted"})
    assert counted.finish_evaluation(1.0).record.evaluation == 0


def test_no_inbox_read_after_an_uncounted_first_evaluation():
    a = agent(social={"rate": 1.0}, learning={"reevaluation_rate": 0.0})
    a.accept(memome(stamp=1.0))
    a.finish_evaluation(5.0, now=2.0)  # the initial evaluation: nothing taken in
    assert len(a.engine.memome_store) == 0 and a.next_candidate().kind is StepKind.INDIVIDUAL
    a.finish_evaluation(5.0, now=3.0)  # taken in now, and used by the next step
    c = a.next_candidate()
    assert c.kind is StepKind.SOCIAL and c.source.stamp == 1.0


# -- boundary genomes and delivery order ---------------------------------------------------------
@pytest.mark.parametrize(
    "rule, store, genomes, memomes",
    [
        ("new_store", "every_arrival", 1, 1),
        ("old_store", "every_arrival", 0, 0),
        ("new_store", "current_generation", 0, 1),  # the genome is of the previous generation
    ],
)
def test_broadcasts_of_the_clearing_instant(rule, store, genomes, memomes):
    a = agent(
        evolution={
            "enabled": True, "lifetime": 2, "boundary_genomes": rule, "genome_store": store
        },
        social={"rate": 0.0, "inbox_read": "all"},
    )
    a.finish_evaluation(1.0, now=1.0)  # initial
    a.finish_evaluation(1.0, now=2.0)
    a.finish_evaluation(1.0, now=3.0)  # end of lifetime: stores emptied at t = 3
    assert a.engine.cleared_at == 3.0 and a.engine.state.generation == 1
    a.accept(genome(stamp=3.0))  # another robot's old-generation genome of that instant
    a.accept(memome(stamp=3.0))
    a.finish_evaluation(1.0, now=4.0)  # the new individual's initial evaluation: no read
    a.finish_evaluation(1.0, now=5.0)
    assert len(a.engine.genome_store) == genomes and len(a.engine.memome_store) == memomes


def _instant(stamp, senders=5):
    out = []
    for i in range(1, senders + 1):
        out += [
            memome(sender=f"thymio_{i}", stamp=stamp),
            genome(sender=f"thymio_{i}", stamp=stamp),
        ]
    return out


def test_each_receiver_takes_one_instant_in_its_own_seeded_random_order():
    def orders(index, seed=0, n=300):
        a = agent(seed=seed, index=index)
        return [[m.sender for m in a.delivery_order(_instant(float(t)))] for t in range(n)]

    o = orders(0)
    lasts = Counter(order[-1] for order in o)
    assert set(lasts) == {f"thymio_{i}" for i in range(1, 6)}
    assert max(lasts.values()) / len(o) < 0.3  # about 1/5 each
    assert all(order[::2] == order[1::2] for order in o)  # a sender's two messages together
    a = agent()
    kinds = [type(m) for m in a.delivery_order(_instant(0.0))]
    assert kinds[::2] == [GenomeBroadcast] * 5  # genome before memome
    assert orders(0) == o and orders(1) != o  # seeded, per receiver
    sender = agent(social={"delivery_order": "sender"})
    assert [m.sender for m in sender.delivery_order(_instant(0.0))][::2] == [
        f"thymio_{i}" for i in range(1, 6)
    ]
    # instants in time order whatever the order of arrival
    mixed = _instant(2.0, 2) + _instant(1.0, 2)
    assert [m.stamp for m in a.delivery_order(mixed)] == [1.0] * 4 + [2.0] * 4


def _pairs(**kw):
    from thymio_adapt.running.runner import run_swarm

    cfg = config_from_dict(
        {
            "name": "sources",
            "robots": 6,
            "evaluations": 40,
            "seed": 0,
            "social": {"threshold": 0.0, **kw},
            "timing": {"recovery_steps": 3, "evaluation_steps": 20},
        }
    )
    recs = run_swarm(cfg).records
    pairs = social_sources(recs)
    assert sum(pairs.values()) >= 30
    return pairs


def _null_receiver_shares(pairs, draws=4000, seed=3):
    """Mean per-receiver max share when every receiver picks its sources uniformly, per draw."""
    rng = np.random.default_rng(seed)
    steps = Counter()
    for (rcv, _), k in pairs.items():
        steps[rcv] += k
    out = np.zeros(draws)
    for k in steps.values():
        counts = rng.multinomial(k, [1 / 5] * 5, size=draws)
        out += counts.max(axis=1) / k
    return out / len(steps)


def test_no_single_robot_supplies_more_than_half_of_the_social_memomes():
    pairs = _pairs()
    assert max_source_share(pairs) <= 0.5
    observed = np.mean([v["max_source_share"] for v in per_receiver(pairs).values()])
    null = _null_receiver_shares(pairs)
    # each receiver's sources look like even draws from the five others
    assert np.quantile(null, 0.005) <= observed <= np.quantile(null, 0.995)
    # the old sender-name order (reading the whole inbox) makes one robot the source of nearly
    # every social step
    fixed = _pairs(delivery_order="sender", inbox_read="all")
    fixed_share = np.mean([v["max_source_share"] for v in per_receiver(fixed).values()])
    assert max_source_share(fixed) > 0.5 and fixed_share > np.quantile(null, 0.995)


def test_per_receiver_share_sees_a_ring_the_pooled_share_calls_even():
    ring = Counter({(f"thymio_{i}", f"thymio_{(i + 1) % 6}"): 10 for i in range(6)})
    even = Counter(
        {(f"thymio_{i}", f"thymio_{j}"): 2 for i in range(6) for j in range(6) if i != j}
    )
    assert max_source_share(ring) == pytest.approx(1 / 6) == max_source_share(even)
    assert {v["max_source_share"] for v in per_receiver(ring).values()} == {1.0}
    assert {v["entropy_bits"] for v in per_receiver(ring).values()} == {0.0}
    assert [v["max_source_share"] for v in per_receiver(even).values()] == pytest.approx([0.2] * 6)
    assert {round(v["entropy_bits"], 12) for v in per_receiver(even).values()} == {
        round(float(np.log2(5)), 12)
    }
    v = variant_sources([[_rec(r, source=s) for (r, s), k in ring.items() for _ in range(k)]])
    assert v["max_source_share_per_receiver"] == 1.0 and v["source_entropy_per_receiver"] == 0.0
    assert v["source_entropy_even"] == pytest.approx(np.log2(5))


# -- records, bags, analysis ---------------------------------------------------------------------
def _rec(robot, kind=StepKind.SOCIAL, source="", evaluation=0):
    return FitnessRecord(
        robot,
        evaluation,
        0,
        1,
        ALL,
        kind,
        1.0,
        1.0,
        False,
        1.0,
        105000.0,
        source_robot=source,
        source_evaluation=evaluation if source else -1,
    )


def test_social_step_sources_in_records_and_the_bag(tmp_path):
    from thymio_adapt.bags.bagio import BagRecorder, read_run

    e = engine(learning={"reevaluation_rate": 0.0}, social={"rate": 1.0})
    start(e)
    e.receive_memome(memome(sender="thymio_4", evaluation=17))
    rec = e.finish_evaluation(1.0).record
    assert rec.step_kind is StepKind.SOCIAL and (rec.source_robot, rec.source_evaluation) == (
        "thymio_4",
        17,
    )
    plain = e.finish_evaluation(1.0).record
    assert (plain.source_robot, plain.source_evaluation) == ("", -1)
    bag = tmp_path / "bag"
    w = BagRecorder(bag, cfg_of().to_yaml())
    w.write_fitness(rec)
    w.write_fitness(plain)
    w.close()
    assert read_run(bag).fitness == [rec, plain]


def test_source_matrix_and_max_source_share():
    recs = [
        _rec("thymio_0", source="thymio_1"),
        _rec("thymio_0", source="thymio_2"),
        _rec("thymio_2", source="thymio_1"),
        _rec("thymio_1", source="thymio_0"),
        _rec("thymio_1", kind=StepKind.INDIVIDUAL),
    ]
    assert max_source_share(social_sources(recs)) == pytest.approx(0.5)
    v = variant_sources([recs, recs[:1]])
    assert v["robots"] == ["thymio_0", "thymio_1", "thymio_2"]
    assert v["matrix"] == [[0, 2, 1], [1, 0, 0], [0, 1, 0]]
    assert v["max_source_share_per_run"] == [0.5, 1.0] and v["max_source_share"] == pytest.approx(
        0.75
    )
    assert variant_sources([[recs[-1]]])["max_source_share"] is None


def test_summary_interval_is_the_90_percent_t_interval():
    finals = [0.1 * k for k in range(10)]
    runs = [
        RunMetrics(
            bag=f"b{k}",
            variant="v",
            evolution=False,
            robots=["thymio_0"],
            survivors=["thymio_0"],
            dropped=[],
            expected_robots=1,
            evaluations=[0],
            curve=[f],
            final_fitness=f,
        )
        for k, f in enumerate(finals)
    ]
    lo, hi = variant_summary(runs)["final_fitness_ci90"]
    half = stats.t.ppf(0.95, 9) * np.std(finals, ddof=1) / math.sqrt(10)
    assert lo == pytest.approx(np.mean(finals) - half) and hi == pytest.approx(
        np.mean(finals) + half
    )


# -- details the mutation benchmark (tools/mutation-test) found untested ------------------------
def test_broadcasts_carry_the_sender_state_and_records_the_candidate():
    e = engine(
        evolution={"enabled": True},
        social={"rate": 0.0, "threshold": 0.0},
        learning={"reevaluation_rate": 0.0},
    )
    start(e, 100.0)
    out = e.finish_evaluation(50.0, stamp=7.5)
    sensors = tuple(bool(b) for b in e.state.genome)
    assert out.genome == GenomeBroadcast("thymio_0", 0, 0, sensors, 100.0, 7.5)
    assert out.memome == MemomeBroadcast(
        "thymio_0", 0, 0, sensors, tuple(float(w) for w in e.state.weights), 100.0, 7.5
    )
    rec = out.record
    assert rec.stamp == 7.5 and rec.active_sensors == sensors and not rec.accepted
    assert e.finish_evaluation(100.0).record.accepted is False  # equal is not better


def test_same_instant_waits_and_stale_broadcasts_do_not_stop_the_take_in():
    a = agent(
        evolution={"enabled": True, "lifetime": 2, "boundary_genomes": "old_store"},
        social={"rate": 0.0, "inbox_read": "all"},
    )
    a.finish_evaluation(1.0, now=1.0)  # initial
    a.finish_evaluation(1.0, now=2.0)
    a.accept(genome(stamp=3.0))
    a.finish_evaluation(1.0, now=3.0)  # same instant: waits; new individual at t = 3
    assert a.engine.cleared_at == 3.0 and len(a.inbox) == 1 and len(a.engine.genome_store) == 0
    a.finish_evaluation(1.0, now=4.0)  # initial of generation 1: no read
    a.accept(genome(stamp=4.0, sender="thymio_2", sensors=(False,) * 7, generation=1))
    a.finish_evaluation(1.0, now=5.0)  # the t=3 genome is stale (dropped), the t=4 one is kept
    assert [tuple(g) for g, _ in a.engine.genome_store.items()] == [(False,) * 7]
    assert a.inbox == []


def test_tournament_ties_go_to_the_first_drawn():
    store = GenomeStore(2, "ignore_new")
    a, b = (True,) * 7, (False,) * 7
    store.add(a, 1.0)
    store.add(b, 1.0)
    rng = np.random.default_rng(4)
    draws = np.random.default_rng(4).integers(0, 2, size=(200, 2))
    wins = [tuple(store.tournament(2, rng, True)) for _ in range(200)]
    assert wins == [(a, b)[d[0]] for d in draws]


def test_task_clips_both_penalties_per_robot():
    task = ObstacleAvoidance(cfg_of())
    motors = np.array([[300.0, -100.0], [300.0, 300.0], [300.0, 300.0]])
    raw = np.zeros((3, 7))
    raw[1, 2] = 9000.0  # beyond sensor_max: v_sens = 1
    assert task.step_reward(motors, raw) == pytest.approx([0.0, 0.0, 600.0])


def test_agent_steps_its_own_cycle_and_scores_the_measured_steps():
    from thymio_adapt.running.agents import make_agent

    cfg = cfg_of(
        timing={"recovery_steps": 2, "evaluation_steps": 3},
        social={"enabled": False},
        learning={"reevaluation_rate": 0.0},
    )
    a = make_agent(cfg, 0, with_cycle=True)
    task = ObstacleAvoidance(cfg)
    raw = np.full((1, 7), 1000.0)
    t = 0.0
    for evaluation in range(3):
        rewards = []
        for k in range(5):
            t += 0.05
            motors, outcome = a.step(raw, t)
            assert motors.shape == (1, 2)
            if k >= 2:
                rewards.append(task.step_reward(motors, raw)[0])
            assert (outcome is None) == (k < 4)
        if evaluation == 0:
            assert outcome.record is None  # the initial evaluation
        else:
            assert outcome.record.fitness == pytest.approx(sum(rewards))
            assert (
                outcome.record.stamp == pytest.approx(t)
                and outcome.record.evaluation == evaluation - 1
            )


def test_the_compiled_reward_is_the_task_s_reward_step_by_step():
    # the function numba compiles, run as Python (what the mutation test mutates), row by row
    from thymio_adapt.tasks.obstacle_avoidance import _reward

    rng = np.random.default_rng(12)
    for divisor in ("max_speed", "twice_max_speed"):
        task = ObstacleAvoidance(cfg_of(task={"rotation_divisor": divisor}), 40)
        params = task.compiled().params
        cmd = rng.uniform(-300, 300, (40, 2))
        cmd[:, 1] = np.clip(cmd[:, 0] + rng.uniform(-250, 250, 40), -300, 300)
        cmd[:5] = [[300, 300], [300, -300], [-300, -300], [0, 0], [300, 0]]
        prox = rng.uniform(0, 4000, (40, 7)) * (rng.random((40, 7)) < 0.5)
        prox[5] = 0.0
        prox[6] = 4500.0
        prox[7] = 6000.0
        expected = task.step_reward(cmd, prox)
        got = [_reward(i, cmd, prox, None, None, params) for i in range(40)]
        assert got == list(expected)
        assert len(set(np.round(expected, 6))) > 30  # the cases differ
