"""
Every rule of the robots' social filter (adapt/social.py), each at its boundary, with its reason.

The filter decides what may reach a robot's stores; a rule that is loosened, tightened by one, or
counted under another name changes what a hostile node can do. Each test names one rule and checks
the verdict on both sides of its limit and the exact reason counted. Without ROS.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from thymio_adapt.adapt.engine import make_parts
from thymio_adapt.adapt.social import (
    MAX_NAME,
    MAX_REASONS,
    MAX_SENDERS,
    STALE_COUNTER,
    RejectedMessage,
    SocialFilter,
    Verdict,
    clock_tolerance,
)
from thymio_adapt.config import config_from_dict
from thymio_adapt.names import robot_names
from thymio_adapt.records import GenomeBroadcast

from support.broadcasts import genome, memome

ROSTER = ("thymio_0", "thymio_1", "thymio_2")


def on_roster(**kw) -> SocialFilter:
    return SocialFilter("thymio_0", 7, 16, 4.0, 100.0, roster=ROSTER, budget=5, **kw)


def open_filter(**kw) -> SocialFilter:
    """Return a filter without roster and budget (anyone but this robot may send)."""
    return SocialFilter("thymio_0", 7, 16, 4.0, 100.0, **kw)


def only_reason(f: SocialFilter) -> str:
    assert len(f.rejected) == 1, f.rejected
    return next(iter(f.rejected))


@pytest.mark.parametrize(
    "msg, reason, message",
    [
        (memome(sender="intruder"), "not_on_roster", "sender 'intruder' is not on the roster"),
        (genome(sender="intruder"), "not_on_roster", "sender 'intruder' is not on the roster"),
        (memome(evaluation=6), "outside_budget", "evaluation 6 outside the budget 0..5"),
        (memome(evaluation=-1), "outside_budget", "evaluation -1 outside the budget 0..5"),
        (genome(evaluation=6), "outside_budget", "evaluation 6 outside the budget 0..5"),
        (memome(stamp=-0.5), "bad_stamp", "stamp -0.5 is not a time of the run"),
        (memome(stamp=math.nan), "bad_stamp", "stamp nan is not a time of the run"),
        (memome(stamp=math.inf), "bad_stamp", "stamp inf is not a time of the run"),
        (memome(stamp="1.0"), "bad_stamp", "stamp '1.0' is not a time of the run"),
        (memome(sender="thymio_0", stamp=2.0), "own_name", "sender 'thymio_0' is this robot"),
        (memome(active_sensors=(True,) * 6), "bad_sensors", "active_sensors has 6 entries"),
        (genome(active_sensors=(1,) * 7), "bad_sensors", "active_sensors must be booleans"),
        (memome(fitness=math.nan), "not_finite", "fitness nan is not a finite number"),
        (memome(fitness="50"), "not_finite", "fitness '50' is not a finite number"),
        (memome(fitness=100.5), "out_of_range", "fitness 100.5 outside ±100.0"),
        (genome(fitness=-100.5), "out_of_range", "fitness -100.5 outside ±100.0"),
        (memome(weights=(0.0,) * 15), "bad_weights", "weights has 15 entries"),
        (memome(weights=(math.nan,) + (0.0,) * 15), "bad_weights", "weights contain NaN or"),
        (memome(weights=(4.001,) + (0.0,) * 15), "bad_weights", "weights outside [-4.0"),
        (memome(weights=("1.0",) * 16), "bad_weights", "weights must be numbers"),
    ],
)
def test_each_malformed_broadcast_is_rejected_under_its_own_reason(msg, reason, message):
    f = on_roster()
    assert f.check(msg, now=1.0) is Verdict.REJECTED
    kind = "genome" if isinstance(msg, GenomeBroadcast) else "memome"
    assert only_reason(f) == f"{kind}: {reason}"
    assert f.last_reason.startswith(message), f.last_reason
    assert f.rejected[f"{kind}: {reason}"] == 1 and f.accepted == 0
    assert f.last_evaluation == {}


@pytest.mark.parametrize(
    "msg",
    [
        memome(evaluation=0), memome(evaluation=5), genome(evaluation=5),
        memome(stamp=0.0), memome(stamp=0.5), memome(fitness=100.0), genome(fitness=-100.0),
        memome(weights=(4.0,) * 8 + (-4.0,) * 8), memome(weights=(1,) * 16),
        genome(active_sensors=(np.bool_(True),) * 7),
    ],
)
def test_broadcasts_at_the_limits_pass(msg):
    f = on_roster()
    assert f.check(msg, now=1.0) is Verdict.ACCEPTED, f.last_reason
    assert f.accepted == 1 and not f.rejected


def test_sender_names_are_limited_in_length_and_need_no_roster_without_one():
    f = open_filter()
    assert f.check(memome(sender="x" * MAX_NAME)) is Verdict.ACCEPTED
    assert f.check(memome(sender="robot_99", evaluation=10_000)) is Verdict.ACCEPTED  # no budget
    assert f.check(memome(sender="x" * (MAX_NAME + 1))) is Verdict.REJECTED
    assert only_reason(f) == "memome: bad_name"
    assert f.last_reason == f"sender name of {MAX_NAME + 1} characters (at most 64)"


@pytest.mark.parametrize("sender", ["", 5, None])
def test_a_sender_that_is_no_name_is_rejected(sender):
    f = open_filter()
    assert f.check(memome(sender=sender)) is Verdict.REJECTED
    assert only_reason(f) == "memome: bad_name" and f.last_reason == "sender is empty"


def test_a_stamp_may_lie_ahead_of_the_receiver_s_clock_by_the_tolerance_and_no_more():
    f = on_roster(stamp_tolerance=2.0)
    assert f.check(memome(1, stamp=12.0), now=10.0) is Verdict.ACCEPTED
    assert f.check(memome(2, stamp=1.0), now=10.0) is Verdict.ACCEPTED  # long behind: fine
    assert f.check(memome(3, stamp=12.01), now=10.0) is Verdict.REJECTED
    assert only_reason(f) == "memome: stamp_ahead"
    assert f.last_reason == "stamp 12.010 s is ahead of the run's clock (10.000 s)"
    assert f.check(memome(3, stamp=1e6)) is Verdict.ACCEPTED  # no clock given: not checked


def test_the_default_stamp_tolerance_is_30_seconds():
    assert on_roster().check(memome(stamp=40.5), now=10.0) is Verdict.REJECTED
    assert on_roster().check(memome(stamp=39.9), now=10.0) is Verdict.ACCEPTED


def test_a_filter_for_a_config_bounds_by_the_run_s_roster_budget_and_clock():
    cfg = config_from_dict({"robots": 3, "evaluations": 12})
    f = SocialFilter.for_config(cfg, "thymio_0", make_parts(cfg).space)
    assert f.roster == frozenset(robot_names(3)) == frozenset(ROSTER)
    assert f.budget == 12 and f.stamp_tolerance == clock_tolerance(cfg)
    assert (f.n_sensors, f.n_weights, f.weight_range) == (7, 16, 4.0)
    assert f.max_fitness == cfg.task.max_fitness


@pytest.mark.parametrize("seconds, tolerance", [(1.0, 5.0), (2.5, 5.0), (10.25, 20.5)])
def test_the_clock_tolerance_is_two_evaluations_or_five_seconds(seconds, tolerance):
    class Cfg:
        evaluation_seconds = seconds

    assert clock_tolerance(Cfg) == pytest.approx(tolerance)


def test_something_that_is_not_a_broadcast_is_rejected_not_raised():
    class Thing:
        pass

    f = SocialFilter("thymio_0", 7, 16, 4.0, 100.0, budget=0, stamp_tolerance=0.5)
    assert f.check(Thing(), now=0.0) is Verdict.REJECTED
    assert only_reason(f) == "memome: malformed" and f.last_reason == "not a broadcast: Thing"


def test_counters_advance_per_sender_and_kind_and_an_equal_counter_is_a_replay():
    f = on_roster()
    assert f.check(genome(2)) is Verdict.ACCEPTED
    assert f.check(memome(2)) is Verdict.ACCEPTED
    assert f.check(memome(2)) is Verdict.REJECTED
    assert only_reason(f) == f"memome: {STALE_COUNTER}"
    assert f.last_reason == "memome evaluation 2 of 'thymio_1' is not after its previous one (2)"
    assert f.check(memome(3)) is Verdict.ACCEPTED
    assert f.last_evaluation == {("genome", "thymio_1"): 2, ("memome", "thymio_1"): 3}
    assert f.accepted == 3 and f.rejected_total == 1


def test_without_a_roster_the_oldest_sender_is_forgotten_beyond_max_senders():
    f = open_filter()
    for k in range(MAX_SENDERS + 1):
        assert f.check(memome(5, sender=f"s{k}")) is Verdict.ACCEPTED
    assert len(f.last_evaluation) == MAX_SENDERS
    assert ("memome", "s0") not in f.last_evaluation and ("memome", "s1") in f.last_evaluation
    assert f.check(memome(5, sender="s0")) is Verdict.ACCEPTED  # forgotten: taken again
    assert f.check(memome(5, sender="s2")) is Verdict.REJECTED  # remembered
    assert f.accepted == MAX_SENDERS + 2


def test_reject_reasons_are_bounded_and_a_known_reason_keeps_its_name():
    f = open_filter()
    for k in range(MAX_REASONS):
        f.count_reject("memome", RejectedMessage("detail", f"reason {k}"))
    assert len(f.rejected) == MAX_REASONS and f.rejected["memome: reason 3"] == 1
    assert f.count_reject("memome", RejectedMessage("again", "reason 3")) == "memome: reason 3"
    for k in range(5):
        assert f.count_reject("memome", RejectedMessage("x", f"new {k}")) == "memome: other"
    assert f.rejected["memome: reason 3"] == 2 and f.rejected["memome: other"] == 5
    assert len(f.rejected) == MAX_REASONS + 1 and f.rejected_total == MAX_REASONS + 6


def test_a_reason_is_cut_at_120_characters_and_the_logged_message_at_500():
    f = open_filter()
    reason = f.count_reject("genome", RejectedMessage("y" * 600, "z" * 600))
    assert reason == "genome: " + "z" * 112 and len(reason) == 120
    assert f.last_reason == "y" * 500
    assert f.rejected == {reason: 1}
    # an error that is no rejection (a field of the wrong type) is counted as malformed
    assert f.count_reject("genome", TypeError("x" * 600)) == "genome: malformed"


def test_only_the_robot_s_own_recent_broadcasts_are_echoes():
    f = open_filter()
    own = [memome(k, sender="thymio_0") for k in range(65)]
    for m in own:
        f.sent(m)
    assert f.last_reason is None
    assert f.check(own[0]) is Verdict.REJECTED  # beyond the 64 remembered: this robot's name
    assert f.check(own[1]) is Verdict.ECHO and f.check(own[64]) is Verdict.ECHO
    forged = memome(70, sender="thymio_0")  # same kind, never sent
    assert f.check(forged) is Verdict.REJECTED
    assert f.rejected == {"memome: own_name": 2}
    assert f.accepted == 0
