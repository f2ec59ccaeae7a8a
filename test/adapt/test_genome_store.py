"""
The genome store of seed 000: what the tournament sees.

The paper (III-F): genomes broadcast with their fitness are collected, a stored genome's fitness
is replaced by the last one heard, the store is cleaned when a new genome starts. The original
code (original_code_ICES.py:530, 579, 691-701) resets only the count of its slots, which keeps
previous-generation genomes out of the tournament. Both are checked here on the store alone and on
whole swarm runs: every tournament entry must be a current-generation genome carrying the last
fitness heard for it.
"""

from __future__ import annotations

import numpy as np
import pytest

from thymio_adapt.adapt import genome as gen
from thymio_adapt.records import GenomeBroadcast
from thymio_adapt.running import runner

from support.batch_runs import six_robots, tap_agents


def _slot_contents(store):
    return {tuple(g): f for g, f in store.items()}


def test_original_slots_replay_the_original_store_step_by_step():
    # stepped through original_code_ICES.py:530, 579, 691-701 by hand, 3 slots, 2 sensors
    a, b, c, zero = (True, False), (False, True), (True, True), (False, False)
    s = gen.SlotGenomeStore(3, 2)
    assert s.add(zero, 4.0) is False  # matches the initial slot 0 (stale): fitness written there
    assert len(s) == 0
    assert s.add(a, 1.0) and s.add(b, 2.0)  # slots 0, 1
    s.clear()  # new generation: count 0, slots still [a, b, zero]
    assert s.add(b, 5.0) is False and len(s) == 0  # stale slot 1 updated, not entered
    assert s.add(c, 3.0) is True  # slot 0 (a is overwritten)
    assert s.add(b, 6.0) is False  # still only in stale slot 1
    assert s.add(a, 7.0) is True  # no slot holds a any more: slot 1 (b overwritten)
    assert s.add(b, 8.0) is True  # slot 2
    assert _slot_contents(s) == {c: 3.0, a: 7.0, b: 8.0}
    assert s.add(c, 9.0) is False  # full: every arrival ignored, updates too
    assert _slot_contents(s) == {c: 3.0, a: 7.0, b: 8.0}


def test_the_paper_s_store_updates_fitness_when_full_and_ignores_new_genomes():
    a, b, c = (True,) * 3, (False,) * 3, (True, False, True)
    s = gen.GenomeStore(2, "ignore_new", update_when_full=True)
    s.add(a, 1.0)
    s.add(b, 2.0)
    assert s.add(a, 9.0) is True and s.add(c, 3.0) is False
    assert _slot_contents(s) == {a: 9.0, b: 2.0}
    old = gen.GenomeStore(2, "ignore_new")  # every_arrival: a full store takes no update either
    old.add(a, 1.0)
    old.add(b, 2.0)
    assert old.add(a, 9.0) is False and _slot_contents(old) == {a: 1.0, b: 2.0}


def _evolution_cfg(store: str, **evolution):
    return six_robots(
        "store_check",
        48,
        9091,
        {"recovery_steps": 4, "evaluation_steps": 16},
        evolution={"enabled": True, "lifetime": 8, "genome_store": store, **evolution},
    )


def _tournaments(monkeypatch, cfg):
    """
    Run ``cfg``; return every tournament with what its robot had heard before it.

    Each item: (generation, entries {genome: fitness}, heard) where ``heard`` lists the genome
    broadcasts the robot took in before the boundary, in order.
    """
    found = []

    def tap(agent):
        heard: list[GenomeBroadcast] = []
        engine = agent.engine
        take_genome = engine.receive_genome

        def receive_genome(msg):
            heard.append(msg)
            take_genome(msg)

        engine.receive_genome = receive_genome
        ops = engine.parts.genome
        child = ops.child

        def tapped_child(own, rng):
            found.append((engine.state.generation, _slot_contents(ops.store), list(heard)))
            heard.clear()  # the next individual's store starts empty
            return child(own, rng)

        ops.child = tapped_child

    tap_agents(monkeypatch, tap)
    runner.run_swarm(cfg)
    return found


def _violations(tournaments):
    """
    Count entries that are previous-generation genomes or carry stale fitness.

    Also count current-generation genomes heard but missing from the store.
    """
    old = stale = missing = entries = 0
    for generation, store, heard in tournaments:
        latest: dict[tuple, float] = {}
        for msg in heard:
            if msg.generation >= generation:
                latest[tuple(msg.active_sensors)] = msg.fitness
        for g, f in store.items():
            entries += 1
            if g not in latest:
                old += 1
            elif f != latest[g]:
                stale += 1
        missing += len(set(latest) - set(store))
    return old, stale, missing, entries


@pytest.mark.whole_run
def test_every_tournament_entry_is_a_current_genome_with_its_last_fitness(monkeypatch):
    tournaments = _tournaments(monkeypatch, _evolution_cfg("current_generation"))
    assert len(tournaments) == 6 * 5  # 48 evaluations of lifetime 8: 5 tournaments per robot
    old, stale, missing, entries = _violations(tournaments)
    assert entries >= 4 * len(tournaments)  # five other robots, a few sharing a genome
    assert (old, stale, missing) == (0, 0, 0)


@pytest.mark.whole_run
def test_the_original_slots_keep_previous_generation_genomes_out(monkeypatch):
    cfg = _evolution_cfg("original_slots", store_size=7)
    old, stale, _, entries = _violations(_tournaments(monkeypatch, cfg))
    assert entries > 0 and old == 0 and stale == 0


@pytest.mark.whole_run
def test_every_arrival_lets_previous_generation_genomes_fill_the_store(monkeypatch):
    # the check above can fail: the project's store before issue 18 fails it
    old, stale, _, entries = _violations(
        _tournaments(monkeypatch, _evolution_cfg("every_arrival"))
    )
    assert old + stale > entries / 2


@pytest.mark.whole_run
@pytest.mark.parametrize("store", ["current_generation", "original_slots", "every_arrival"])
def test_each_store_gives_the_same_run_twice(store):
    a = runner.run_swarm(_evolution_cfg(store, store_size=7)).records
    b = runner.run_swarm(_evolution_cfg(store, store_size=7)).records
    assert a == b
    assert len({r.active_sensors for r in a}) > 1


@pytest.mark.whole_run
def test_stores_differ_in_what_evolution_selects():
    runs = {
        s: [r.active_sensors for r in runner.run_swarm(_evolution_cfg(s)).records]
        for s in ("current_generation", "every_arrival")
    }
    assert runs["current_generation"] != runs["every_arrival"]


def test_a_broadcast_from_an_earlier_generation_is_counted_not_stored():
    cfg = _evolution_cfg("current_generation")
    ops = gen.SensorMaskGenome(cfg.evolution, 7)
    msg = GenomeBroadcast("thymio_1", 2, 30, (True,) * 7, 5.0)
    ops.hear(msg, 3)
    assert len(ops.store) == 0 and ops.earlier_generation == 1
    ops.hear(msg, 2)
    assert _slot_contents(ops.store) == {(True,) * 7: 5.0}
    assert len(ops.child(np.ones(7, bool), np.random.default_rng(0))) == 7


def test_the_evolution_study_ships_a_neutral_control_equal_to_sl0_but_for_selection():
    from thymio_adapt.analysis.labels import variant_role
    from thymio_adapt.running.study import expand

    _, configs = expand("seed000_evolution")
    by_name = {c.name: c for c in configs}
    neutral, sl0 = by_name["seed000_evolution_neutral"], by_name["seed000_evolution_sl0"]
    a, b = neutral.model_dump(), sl0.model_dump()
    assert a.pop("name") != b.pop("name")
    assert a["evolution"].pop("tournament_size") == 1
    assert b["evolution"].pop("tournament_size") == 2
    assert a == b
    assert [variant_role(c) for c in configs].count("neutral control") == 1
