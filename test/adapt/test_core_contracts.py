"""
Small contracts of the seed-000 science core that the run-level tests do not pin down.

The reward's clipping and its compiled twin, the stores' return values and tie rules, the store
kinds a config names, robots with other sensor counts, what a record says about steps that are not
learning steps, the strict "exceeds" of the broadcast threshold, and what the agent hands to its
evaluation cycle. Without ROS; each is a rule a mutant of the core broke without a failing test
(tools/mutation-test).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from thymio_adapt.adapt.agent import RobotAgent
from thymio_adapt.adapt.engine import AdaptationEngine, make_engine, make_parts
from thymio_adapt.adapt.genome import (
    GenomeStore,
    SensorMaskGenome,
    SlotGenomeStore,
    make_store,
    tournament,
)
from thymio_adapt.adapt.memome import MemomeStore, PerceptronMemomeSpace, used_weights
from thymio_adapt.adapt.social import MemomePolicy, Verdict
from thymio_adapt.config import config_from_dict
from thymio_adapt.records import GenomeBroadcast, MemomeBroadcast, StepKind
from thymio_adapt.tasks.obstacle_avoidance import _reward, reward_kernel


# -- the obstacle-avoidance reward -------------------------------------------------------------
def _task(**task):
    from thymio_adapt.tasks import make_task

    return make_task(config_from_dict({"task": task} if task else {}), n_robots=4)


def test_rotation_beyond_the_divisor_costs_all_of_the_step_never_more():
    task = _task()
    motors = np.array([[300.0, -100.0], [300.0, 0.0], [300.0, 300.0], [-300.0, 100.0]])
    raw = np.zeros((4, 7))
    # s_rot = 400/300 clipped to 1, 300/300 = 1, 0, 400/300 clipped: no negative reward
    np.testing.assert_allclose(task.step_reward(motors, raw), [0.0, 0.0, 600.0, 0.0])


def test_v_sens_is_the_nearest_reading_over_sensor_max_clipped_to_0_and_1():
    task = _task()
    motors = np.full((4, 2), 100.0)
    raw = np.zeros((4, 7))
    raw[0, 3] = 2250.0          # half of sensor_max
    raw[1, :] = -50.0           # below zero (noise): no bonus
    raw[2, 6] = 9000.0          # beyond sensor_max: the whole step lost
    raw[3, [0, 4]] = 900.0, 450.0
    np.testing.assert_allclose(task.step_reward(motors, raw), [100.0, 200.0, 0.0, 160.0])
    assert task.max_fitness == 105_000.0


def test_the_compiled_reward_does_what_step_reward_does():
    task = _task()
    compiled = task.compiled()
    assert compiled.step is reward_kernel()
    np.testing.assert_array_equal(compiled.params, [300.0, 4500.0])
    rng = np.random.default_rng(3)
    cmd = rng.uniform(-300.0, 300.0, size=(200, 2))
    prox = rng.uniform(-100.0, 6000.0, size=(200, 7)) * (rng.random((200, 7)) < 0.6)
    expected = task.step_reward(cmd, np.maximum(prox, 0.0))
    for kernel in (compiled.step, _reward):
        got = [kernel(i, cmd, np.maximum(prox, 0.0), None, 0, compiled.params) for i in range(200)]
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9)
    assert (np.abs(cmd[:, 0] - cmd[:, 1]) > 300.0).sum() > 20  # the clipped case is in the draw


@pytest.mark.parametrize("read_only", [False, True])
def test_the_reward_kernel_is_compiled_once_with_a_disk_cache_if_it_can_be_written(
    monkeypatch, read_only
):
    import numba

    from thymio_adapt.tasks import obstacle_avoidance

    calls = []

    def njit(cache):
        calls.append(cache)

        def compile_(fn):
            if cache is True and read_only:
                raise RuntimeError("cannot cache function: no locator available")
            return ("compiled", fn)

        return compile_

    monkeypatch.setattr(numba, "njit", njit)
    monkeypatch.setattr(obstacle_avoidance, "_REWARD", None)
    kernel = reward_kernel()
    assert kernel == ("compiled", _reward)
    assert reward_kernel() is kernel
    assert calls == ([True, False] if read_only else [True])


def test_a_task_built_without_a_robot_count_is_for_one_robot():
    from thymio_adapt.tasks.obstacle_avoidance import ObstacleAvoidance

    np.testing.assert_array_equal(ObstacleAvoidance(config_from_dict({})).end(None), [0.0])


# -- memomes ------------------------------------------------------------------------------------
def test_a_0_1_integer_genome_selects_the_weights_its_boolean_twin_selects():
    weights = np.arange(16.0)
    as_bool = np.array([True, False, True, True, False, False, True])
    np.testing.assert_array_equal(
        weights[used_weights(as_bool.astype(int))], weights[used_weights(as_bool)]
    )
    assert used_weights(as_bool.astype(int)).sum() == 10


@pytest.mark.parametrize("n_sensors, weight_range", [(5, 2.0), (9, 4.0)])
def test_a_random_memome_fills_the_space_s_weights_uniformly(n_sensors, weight_range):
    from scipy import stats

    space = PerceptronMemomeSpace(n_sensors, weight_range)
    rng = np.random.default_rng(1)
    draws = np.array([space.random(rng) for _ in range(400)])
    assert draws.shape == (400, 2 * (n_sensors + 1))
    assert np.abs(draws).max() <= weight_range
    u = (draws.ravel() + weight_range) / (2 * weight_range)
    assert stats.kstest(u, "uniform").pvalue > 0.001


def test_the_memome_store_says_whether_it_kept_an_arrival():
    store = MemomeStore(2, "ignore_new")
    assert store.push("a") is True and store.push("b") is True
    assert store.push("c") is False and len(store) == 2
    evicting = MemomeStore(1, "evict_oldest")
    assert evicting.push("a") is True and evicting.push("b") is True and evicting.pop() == "b"
    with pytest.raises(ValueError, match="full-store policy must be ignore_new or evict_oldest"):
        MemomeStore(2, "drop")


def test_a_broadcast_needs_a_fitness_that_exceeds_the_threshold():
    social = config_from_dict({"social": {"enabled": True, "threshold": 0.3}}).social
    policy = MemomePolicy(social, 1000.0, PerceptronMemomeSpace(7, 4.0))
    assert not policy.should_send(300.0) and policy.should_send(300.001)
    zero = config_from_dict({"social": {"enabled": True, "threshold": 0.0}}).social
    assert not MemomePolicy(zero, 1000.0, PerceptronMemomeSpace(7, 4.0)).should_send(0.0)


# -- genomes ------------------------------------------------------------------------------------
def test_a_tournament_of_equal_fitness_goes_to_the_genome_stored_first():
    entries = [(np.array([k == i for k in range(7)]), 5.0) for i in range(4)]
    for seed in range(20):
        winner = tournament(entries, 4, np.random.default_rng(seed), replace=False)
        np.testing.assert_array_equal(winner, entries[0][0])
    with pytest.raises(ValueError, match="^tournament on an empty genome store$"):
        tournament([], 2, np.random.default_rng(0), replace=True)


def test_the_genome_store_says_whether_it_kept_an_arrival():
    store = GenomeStore(2, "ignore_new")
    assert store.add([True] * 7, 1.0) is True and store.add([False] * 7, 2.0) is True
    assert store.add([True, False] * 3 + [True], 3.0) is False
    with pytest.raises(ValueError, match=r"full-store policy must be one of .*got 'drop'"):
        GenomeStore(2, "drop")


def test_an_original_slot_that_matches_takes_the_new_fitness():
    store = SlotGenomeStore(3, 4)
    assert store.add((True, False, True, True), 1.0) is True
    assert store.add((True, False, True, True), 7.5) is True
    assert [f for _, f in store.items()] == [7.5]
    assert store.items()[0][0].dtype == bool
    assert store.add((False,) * 4, 9.0) is False  # an unused slot's all-inactive genome
    assert len(store) == 1


@pytest.mark.parametrize(
    "kind, store_type, update_when_full",
    [("current_generation", GenomeStore, True), ("every_arrival", GenomeStore, False),
     ("original_slots", SlotGenomeStore, None)],
)
def test_the_config_names_the_genome_store(kind, store_type, update_when_full):
    evolution = config_from_dict(
        {"evolution": {"enabled": True, "genome_store": kind, "store_size": 7}}
    ).evolution
    genome = SensorMaskGenome(evolution, 5)
    store = genome.store
    assert type(store) is store_type and store.capacity == 7
    if update_when_full is not None:
        assert store.update_when_full is update_when_full and store.full == evolution.full_store
    else:
        assert store._slots[0][0] == (False,) * 5
    assert make_store(evolution, 5).capacity == 7


def test_a_robot_with_five_sensors_gets_five_bit_genomes_first_and_after():
    evolution = config_from_dict(
        {"evolution": {"enabled": True, "empty_store": "random_genome"}}
    ).evolution
    genome = SensorMaskGenome(evolution, 5)
    rng = np.random.default_rng(0)
    assert genome.initial(rng).shape == (5,)
    assert genome.child(np.ones(5, dtype=bool), rng).shape == (5,)  # empty store: random


def test_every_broadcast_from_an_earlier_generation_is_counted():
    evolution = config_from_dict({"evolution": {"enabled": True}}).evolution
    genome = SensorMaskGenome(evolution, 7)
    old = GenomeBroadcast("thymio_1", 0, 3, (True,) * 7, 10.0)
    genome.hear(old, 1)
    genome.hear(old, 2)
    assert genome.earlier_generation == 2 and len(genome.store) == 0


# -- the engine's records ------------------------------------------------------------------------
def _engine(**cfg) -> AdaptationEngine:
    return make_engine(config_from_dict(cfg), "thymio_0", np.random.default_rng(0))


def test_initial_and_reevaluation_records_are_never_accepted_steps():
    e = _engine(learning={"reevaluation_rate": 1.0}, evolution={"initial_evaluation": "counted"})
    first = e.finish_evaluation(10.0).record
    assert first.step_kind is StepKind.INITIAL and first.accepted is False
    assert first.stamp == 0.0 and first.rejected_messages == 0
    again = e.finish_evaluation(99.0, 1.0).record
    assert again.step_kind is StepKind.REEVALUATION and again.accepted is False


def test_the_engine_names_itself_when_it_refuses_an_evaluation():
    e = _engine(evaluations=1, evolution={"initial_evaluation": "counted"})
    with pytest.raises(ValueError, match="^thymio_0: fitness must be finite, got nan$"):
        e.finish_evaluation(float("nan"))
    e.finish_evaluation(1.0)
    with pytest.raises(RuntimeError, match="^thymio_0: evaluation budget of 1 is used up$"):
        e.finish_evaluation(1.0)


def test_a_learner_without_sigma_after_social_keeps_sigma_on_social_steps():
    cfg = config_from_dict(
        {"learning": {"reevaluation_rate": 0.0}, "social": {"enabled": True, "rate": 1.0},
         "evolution": {"initial_evaluation": "counted"}}
    )
    parts = make_parts(cfg)
    fields = {k: v for k, v in cfg.learning.model_dump().items() if k != "sigma_after_social"}
    parts = dataclasses.replace(parts, learning=SimpleNamespace(**fields))
    e = AdaptationEngine(parts, "thymio_0", np.random.default_rng(0))
    e.finish_evaluation(10.0)
    e.receive_memome(MemomeBroadcast("thymio_1", 0, 0, (True,) * 7, (0.5,) * 16, 90_000.0))
    sigma = e.learner.sigma
    assert e.next_candidate().kind is StepKind.SOCIAL
    e.finish_evaluation(1.0)  # a failed social step: an individual one would double sigma
    assert e.learner.sigma == sigma


# -- the agent ----------------------------------------------------------------------------------
class _Cycle:
    """One-step evaluations that note the world they were given."""

    def __init__(self):
        self.finished, self.worlds = True, []

    def begin(self, candidates):
        self.finished = False

    def step(self, inputs, world):
        self.worlds.append(world)
        self.finished = True
        return np.zeros((1, 2))

    def end(self, world):
        self.worlds.append(world)
        return np.array([5.0])


def test_the_agent_hands_its_world_to_every_step_and_end_of_its_cycle():
    cfg = config_from_dict({"evaluations": 3, "social": {"delivery_order": "sender"}})
    world, cycle = object(), _Cycle()
    agent = RobotAgent(make_engine(cfg, "thymio_0", np.random.default_rng(0)), cycle=cycle,
                       world=world)
    outcomes = [agent.step(np.zeros((1, 7)), float(t + 1))[1] for t in range(4)]
    assert cycle.worlds == [world] * 8
    assert [o.record.evaluation for o in outcomes if o.record is not None] == [0, 1, 2]
    assert agent.done


def test_an_agent_without_a_filter_queues_every_broadcast():
    cfg = config_from_dict({"social": {"delivery_order": "sender"}})
    agent = RobotAgent(make_engine(cfg, "thymio_0", np.random.default_rng(0)))
    msg = MemomeBroadcast("thymio_0", 0, 0, (True,) * 7, (9.0,) * 16, 1e9)
    assert agent.receive(msg) is Verdict.ACCEPTED and agent.inbox == [msg]
    assert agent.rejected_total == 0


def test_random_delivery_needs_the_agent_s_stream():
    cfg = config_from_dict({"social": {"delivery_order": "random"}})
    with pytest.raises(ValueError, match="^social.delivery_order 'random' needs the agent's "
                                         "delivery_rng$"):
        RobotAgent(make_engine(cfg, "thymio_0", np.random.default_rng(0)))


def test_something_in_the_inbox_that_is_not_a_broadcast_stops_the_boundary():
    cfg = config_from_dict({"social": {"delivery_order": "sender", "inbox_read": "all"}})
    agent = RobotAgent(make_engine(cfg, "thymio_0", np.random.default_rng(0)))
    agent.finish_evaluation(1.0, 1.0)
    agent.accept(SimpleNamespace(stamp=0.5, sender="thymio_1"))
    with pytest.raises(TypeError, match="^not a broadcast: SimpleNamespace$"):
        agent.finish_evaluation(1.0, 2.0)


def test_dropping_boundary_broadcasts_takes_everything_before_the_first_new_individual():
    cfg = config_from_dict(
        {"evolution": {"enabled": True, "boundary_genomes": "old_store"},
         "social": {"delivery_order": "sender", "inbox_read": "all"}}
    )
    agent = RobotAgent(make_engine(cfg, "thymio_0", np.random.default_rng(0)))
    agent.finish_evaluation(1.0, 1.0)
    agent.accept(GenomeBroadcast("thymio_1", 0, 0, (True,) * 7, 10.0, 1.0))
    agent.finish_evaluation(1.0, 2.0)
    assert agent.engine.cleared_at is None and len(agent.engine.genome_store) == 1
