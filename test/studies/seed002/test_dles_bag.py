"""
Seed-002 bags: records survive the round trip through rosbag2/MCAP.

Readers tell DLES bags apart.
"""

from __future__ import annotations

import pytest

from thymio_adapt.studies.seed002.evolution import DlesEvaluation, DlesGenerationBest
from thymio_adapt.studies.seed002.load import read_dles_run
from thymio_adapt.bags.bagio import BagReadError, BagRecorder
from thymio_adapt.studies.seed002.bag import (
    BEST_TOPIC,
    EVALUATION_TOPIC,
    DlesBagWriter,
    bag_config_yaml,
    find_dles_bags,
    is_dles_bag,
    read_dles_bag,
)

CONFIG = "kind: dles\nname: rt\nseed: 4\nrepetitions: 1\ndles:\n  variant: lamarckian\n"
GENOME = {
    "key": 7,
    "fitness": 0.42,
    "body": {"nodes": [[0, 0.1, 1.0, "sin", "sum"]], "connections": []},
    "brain": {
        "nodes": [[0, -0.2, 1.0, "gaussian", "sum"]],
        "connections": [[-1, 0, 0.5, True, 3]],
    },
}


def records():
    return [
        DlesEvaluation(0, 0, 0, 0.25, (1, 2, 0, 1), "lamarckian"),
        DlesEvaluation(0, 0, 1, 0.5, (1, 2, 0, 1), "lamarckian"),
        DlesEvaluation(0, 0, None, 0.5, (1, 2, 0, 1), "lamarckian"),
        DlesEvaluation(0, 1, None, 0.0, (0, 0, 0, 0), "lamarckian", "no_actuators"),
        DlesGenerationBest(
            0,
            0,
            0.5,
            (1, 2, 0, 1),
            "lamarckian",
            GENOME,
            2 / 83521,
            0.25,
            (("no_actuators", 1), ("ok", 1)),
            1,
        ),
        DlesEvaluation(1, 0, None, 0.75, (16, 0, 3, 0), "lamarckian"),
        DlesGenerationBest(
            1, 0, 0.75, (16, 0, 3, 0), "lamarckian", GENOME, 1 / 83521, 0.75, (("ok", 1),), 0
        ),
    ]


def test_records_round_trip(tmp_path):
    bag = tmp_path / "rt"
    with DlesBagWriter(bag, CONFIG, "rt") as w:
        for seq, rec in enumerate(records()):
            w.write(rec, seq)
    run = read_dles_run(bag)
    assert run.config_error is None and run.name == "rt" and run.config.seed == 4
    assert run.evaluations == [r for r in records() if isinstance(r, DlesEvaluation)]
    assert run.bests == [r for r in records() if isinstance(r, DlesGenerationBest)]
    assert run.evaluations[2].inner_generation is None and run.evaluations[2].code == "1201"
    assert bag_config_yaml(bag) == CONFIG
    plain = read_dles_bag(bag)  # the bag layer alone: plain field mappings
    assert plain.evaluations[2] == {
        "outer_generation": 0,
        "individual": 0,
        "inner_generation": None,
        "fitness": 0.5,
        "descriptor": (1, 2, 0, 1),
        "variant": "lamarckian",
        "reason": "ok",
    }
    assert plain.bests[0]["genome"] == GENOME
    assert is_dles_bag(bag) and find_dles_bags(tmp_path) == [bag]


def test_records_come_back_in_sequence_order_whatever_the_write_order(tmp_path):
    bag = tmp_path / "shuffled"
    recs = records()
    with DlesBagWriter(bag, CONFIG, "rt") as w:
        for seq in (6, 2, 0, 5, 1, 4, 3):
            w.write(recs[seq], seq)
    assert read_dles_run(bag).evaluations == [r for r in recs if isinstance(r, DlesEvaluation)]


def test_other_bags_and_runs_in_progress_are_not_taken_for_dles_runs(tmp_path):
    other = tmp_path / "seed000"
    with BagRecorder(other, "name: x\n"):
        pass
    assert not is_dles_bag(other)
    with pytest.raises(BagReadError, match="no /dles/evaluation records"):
        read_dles_run(other)
    work = tmp_path / "exp" / "rep00_seed0.work" / "rep00_seed0"
    with DlesBagWriter(work, CONFIG, "rt") as w:
        w.write(records()[0], 0)
    assert is_dles_bag(work) and find_dles_bags(tmp_path) == []


def test_a_truncated_bag_is_a_clear_error(tmp_path):
    bag = tmp_path / "broken"
    with DlesBagWriter(bag, CONFIG, "rt") as w:
        for seq, rec in enumerate(records()):
            w.write(rec, seq)
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:200])
    with pytest.raises(BagReadError, match=str(bag)):
        read_dles_run(bag)


def test_topics_are_the_graph_ones():
    assert (EVALUATION_TOPIC, BEST_TOPIC) == ("/dles/evaluation", "/dles/generation_best")


def test_the_controller_that_earned_a_best_its_fitness_round_trips(tmp_path):
    """A best's controller goes on /dles/best_controller; a best without one reads back None."""
    from dataclasses import replace

    from thymio_adapt.studies.seed002.bag import CONTROLLER_TOPIC

    learned = {"nodes": [[0, 0.3, 1.0, "sin", "sum"]], "connections": [[-2, 0, -1.5, True, 9]]}
    recs = records()
    recs[4] = replace(recs[4], controller=learned)  # generation 0 stores it, generation 1 not
    bag = tmp_path / "ctl"
    with DlesBagWriter(bag, CONFIG, "rt") as w:
        for seq, rec in enumerate(recs):
            w.write(rec, seq)
    run = read_dles_run(bag)
    assert [b.controller for b in run.bests] == [learned, None]
    assert run.bests == [r for r in recs if isinstance(r, DlesGenerationBest)]
    assert run.bests[0].genome["brain"] != learned  # the genome keeps its own
    assert CONTROLLER_TOPIC in (bag / "metadata.yaml").read_text()
