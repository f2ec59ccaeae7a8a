"""
The run's validation rules (adapt/roster.py).

The recovery of unfinished bags and the fake robot's Aseba VM, without ROS.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import pytest

from thymio_adapt.adapt.roster import (
    RateLimit,
    RecordConflict,
    RecordFilter,
    RejectedRecord,
    Roster,
    control_message,
    parse_control,
    peek_sender,
)

ROSTER = Roster(("thymio_0", "thymio_1"), evaluations=5, max_fitness=100.0, run_id="abc123")


def record(**kw):
    base = {
        "robot": "thymio_0",
        "evaluation": 0,
        "active_sensors": [True] * 7,
        "fitness": 10.0,
        "current_fitness": 10.0,
        "sigma": 1.0,
        "max_fitness": 100.0,
        "source_robot": "",
    }
    base.update(kw)
    return SimpleNamespace(**base)


@pytest.mark.parametrize(
    "kw, topic, stamp, why",
    [
        ({}, "thymio_1", 1.0, "published on the fitness topic"),
        ({"robot": "intruder"}, "intruder", 1.0, "not on the roster"),
        ({"evaluation": 2**32 - 1}, "thymio_0", 1.0, "budget"),
        ({"evaluation": 5}, "thymio_0", 1.0, "budget"),
        ({"fitness": 150.0}, "thymio_0", 1.0, "outside"),
        ({"current_fitness": float("nan")}, "thymio_0", 1.0, "not a finite number"),
        ({"max_fitness": 1.0}, "thymio_0", 1.0, "max_fitness"),
        ({"robot": "x" * 100}, "thymio_0", 1.0, "characters"),
        ({}, "thymio_0", -5.0, "not a time of the run"),
        ({}, "thymio_0", 1e9, "ahead"),
    ],
)
def test_forged_fitness_records_are_refused(kw, topic, stamp, why):
    f = RecordFilter(ROSTER, stamp_tolerance=10.0, n_sensors=7)
    with pytest.raises(RejectedRecord, match=why):
        f.check_fitness(topic, record(**kw), stamp, now=0.0)


def test_each_record_must_be_its_robots_next_one():
    f = RecordFilter(ROSTER)
    f.check_fitness("thymio_0", record(evaluation=0), 1.0)
    with pytest.raises(RejectedRecord, match="not its next one") as gap:  # a forged jump ahead
        f.check_fitness("thymio_0", record(evaluation=2), 1.0)
    assert gap.value.reason == "counter_gap" and not isinstance(gap.value, RecordConflict)
    f.check_fitness("thymio_0", record(evaluation=1), 1.0)  # the genuine next one still counts
    with pytest.raises(RejectedRecord, match="not after"):  # an exact replay: stale
        f.check_fitness("thymio_0", record(evaluation=1), 1.0)
    with pytest.raises(RejectedRecord, match="not after"):
        f.check_fitness("thymio_0", record(evaluation=0), 1.0)
    f.check_fitness("thymio_1", record(robot="thymio_1", evaluation=0), 1.0)  # per robot


@pytest.mark.parametrize(
    "field, value", [("fitness", 11.0), ("sigma", 0.5), ("source_robot", "x")]
)
def test_a_second_different_record_of_an_evaluation_is_a_conflict(field, value):
    f = RecordFilter(ROSTER)
    f.check_fitness("thymio_0", record(evaluation=0), 1.0)
    with pytest.raises(RecordConflict, match="second, different record of evaluation 0"):
        f.check_fitness("thymio_0", record(evaluation=0, **{field: value}), 1.0)
    assert f.last_evaluation["thymio_0"] == 0  # nothing advanced


def test_control_commands_need_the_run_id():
    assert parse_control(control_message("stop", "abc123", "done"), "abc123", "stop") == "done"
    assert parse_control("stop", "abc123", "stop") is None
    assert parse_control("stop abc124 x", "abc123", "stop") is None
    assert parse_control("start abc123", "abc123", "stop") is None
    assert parse_control("stop abc123", "", "stop") is None


def test_rate_limit_per_sender_and_bounded():
    now = [0.0]
    r = RateLimit(rate=10, burst=5, max_senders=3, clock=lambda: now[0])
    assert sum(r.allow("a") for _ in range(100)) == 5
    assert r.allow("b")
    now[0] += 1.0
    assert sum(r.allow("a") for _ in range(100)) == 5  # refilled: burst capped
    for i in range(100):
        r.allow(f"forged{i}")
    assert len(r._buckets) <= 3


def test_peek_sender_reads_the_serialised_sender():
    from thymio_adapt.bags.bagio import genome_to_msg, serialize
    from thymio_adapt.records import GenomeBroadcast

    raw = serialize(
        genome_to_msg(
            GenomeBroadcast(
                stamp=1.5,
                sender="thymio_3",
                generation=0,
                evaluation=2,
                active_sensors=(True,) * 7,
                fitness=1.0,
            )
        )
    )
    assert peek_sender(raw) == "thymio_3"
    assert peek_sender(raw[:14]) is None


def test_a_bag_whose_writer_died_is_recovered_up_to_its_last_flush(tmp_path):
    from thymio_adapt.bags.bagio import BagRecorder, read_run
    from thymio_adapt.config import config_from_dict
    from thymio_adapt.running.runner import run_swarm

    cfg = config_from_dict({"robots": 2, "evaluations": 4, "seed": 1})
    records = run_swarm(cfg).records
    rec = BagRecorder(tmp_path / "bag", cfg.to_yaml()).open()
    for r in records[:5]:
        rec.write_fitness(r)
    rec.flush()
    for r in records[5:]:
        rec.write_fitness(r)  # never flushed: the writer "dies" here
    mcap = next((tmp_path / "bag").glob("*.mcap"))
    with open(mcap, "ab") as f:  # and a half-written record at the end
        f.write(b"\x06" + (10_000).to_bytes(8, "little") + b"partial")
    run = read_run(tmp_path / "bag")
    assert len(run.fitness) == 5 and run.recovered and "recovered" in run.recovered
    assert run.config == cfg


def test_the_fake_robot_runs_the_watchdog_program_it_is_given():
    from node_waits import feed_watchdog

    from thymio_adapt.hardware.fake_thymio import FakeThymio
    from thymio_adapt.hardware.thymio_link import connect

    with FakeThymio() as fake:
        with connect("thymiodirect-tcp", port=fake.port, timeout=5) as link:
            assert fake.wait_for(lambda f: f.program_running, 10.0)
            link.set_wheel_targets(200, -100)
            assert fake.wait_for(lambda f: f.motor_targets == (200, -100), 10.0)
            last = feed_watchdog(fake, link, (200, -100))  # commands keep it going
            # the stop is timed from the last command, not from a moment after a sleep
            assert fake.wait_for(lambda f: f.motor_targets == (0, 0), 2.0)
            assert 0.4 < time.monotonic() - last <= 0.6
        # without the program (watchdog=False) nothing stops the motors: the VM only runs what it
        # got
    with FakeThymio() as fake:
        with connect("thymiodirect-tcp", port=fake.port, timeout=5, watchdog=False) as link:
            link.set_wheel_targets(200, -100)
            time.sleep(0.8)
            assert fake.motor_targets == (200, -100) and not fake.program_running
