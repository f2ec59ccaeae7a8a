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
    peek_strings,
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
    assert [peek_sender(raw[:n]) for n in range(16 + 9)] == [None] * (16 + 9)  # cut before the NUL


def _cdr(*strings: bytes, little: bool = True, tail: bytes = b"\x2a\0\0\0") -> bytes:
    """CDR bytes as rclpy lays them out: header, 8-byte stamp, strings aligned to 4, a uint32."""
    order = "little" if little else "big"
    out = bytearray(b"\0\1\0\0" if little else b"\0\0\0\0") + bytes(8)
    for s in strings:
        out += (len(s) + 1).to_bytes(4, order) + s + b"\0"
        out += bytes(-(len(out) - 4) % 4)
    return bytes(out + tail)


@pytest.mark.parametrize("little", [True, False])
@pytest.mark.parametrize(
    "names", [(b"a", b""), (b"thymio_0", b"abc"), (b"ab", b"xyz1"), (b"x" * 64, b"y")]
)
def test_peek_strings_reads_each_name_and_where_the_next_field_starts(little, names):
    raw = _cdr(*names, little=little)
    got = peek_strings(raw, 2)
    assert got is not None
    strings, pos = got
    assert strings == [n.decode() for n in names]
    assert pos == len(raw) - 4 and pos % 4 == 0  # the uint32 after them
    end = 16 + len(names[0]) + 1  # after the first string's NUL
    assert peek_strings(raw, 1) == ([names[0].decode()], 4 + -(-(end - 4) // 4) * 4)


def _head(length: int, rest: bytes, kind: bytes = b"\0\1\0\0") -> bytes:
    return kind + bytes(8) + length.to_bytes(4, "little") + rest


@pytest.mark.parametrize(
    "raw, why",
    [
        (_head(9, b"thymio_0X"), "no NUL where the length says"),
        (_head(0, b"\0"), "a length of 0"),
        (_head(66, b"x" * 65 + b"\0"), "longer than a name"),
        (_head(2**32 - 1, b"ab\0"), "a length past the end"),
        (_head(3, b"\xff\xfe\0"), "not UTF-8"),
        (_head(2, b"a\0", kind=b"\0\7\0\0"), "an unknown encapsulation"),
        (_head(2, b"a\0", kind=b"\1\1\0\0"), "a parameter-list encapsulation"),
    ],
)
def test_peek_strings_refuses_bytes_that_cannot_hold_a_name(raw, why):
    assert peek_strings(raw, 1) is None, why
    assert peek_sender(raw) is None, why


def test_peek_strings_never_raises_on_random_bytes():
    import random

    rng = random.Random(5)
    genuine = _cdr(b"thymio_1", b"thymio_2")
    for _ in range(2000):
        junk = bytearray(genuine)
        for _ in range(rng.randint(1, 4)):
            junk[rng.randrange(len(junk))] = rng.randrange(256)
        got = peek_strings(bytes(junk[: rng.randint(0, len(junk))]), 2)
        if got is not None:
            assert len(got[0]) == 2 and got[1] % 4 == 0 and all(len(s) <= 64 for s in got[0])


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
    from support.node_waits import feed_watchdog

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
