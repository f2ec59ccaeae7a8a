"""
Evaluation counters of broadcasts and records must advance per sender (issue 9).

The robots' social filter (adapt/social.py) and the supervisor's record filter (adapt/roster.py)
refuse a broadcast whose counter is not strictly above the last accepted one of that sender and
kind, and count it under a named reason; a genome and a memome of one evaluation share the
counter and both pass. Without ROS.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from thymio_adapt.adapt.roster import STALE_COUNTER, RecordFilter, RejectedRecord, Roster
from thymio_adapt.adapt.social import STALE_COUNTER as SOCIAL_STALE
from thymio_adapt.adapt.social import SocialFilter, Verdict
from thymio_adapt.config import config_from_dict

from support.broadcasts import genome, memome

ROSTER = Roster(("thymio_0", "thymio_1", "thymio_2"), evaluations=5, max_fitness=100.0, run_id="r")


def social_filter() -> SocialFilter:
    return SocialFilter("thymio_0", 7, 16, 4.0, 100.0, roster=ROSTER.robots, budget=5)


# -- the robots' filter --------------------------------------------------------------------
def test_a_replayed_or_older_memome_is_rejected_under_a_named_reason():
    f = social_filter()
    assert f.check(memome(2)) is Verdict.ACCEPTED
    assert f.check(memome(2)) is Verdict.REJECTED            # the same counter again: a replay
    assert f.check(memome(1)) is Verdict.REJECTED            # an older one
    assert f.rejected == {f"memome: {SOCIAL_STALE}": 2}
    assert "not after its previous one (2)" in f.last_reason
    assert f.check(memome(3)) is Verdict.ACCEPTED and f.accepted == 2


def test_counters_are_per_sender_and_per_kind():
    f = social_filter()
    assert f.check(genome(2)) is Verdict.ACCEPTED
    assert f.check(memome(2)) is Verdict.ACCEPTED            # same evaluation, other kind
    assert f.check(memome(0, sender="thymio_2")) is Verdict.ACCEPTED   # other sender
    assert f.check(genome(2)) is Verdict.REJECTED
    assert f.rejected == {f"genome: {SOCIAL_STALE}": 1}


def test_only_accepted_broadcasts_advance_the_counter():
    f = social_filter()
    assert f.check(memome(4, weights=(9.0,) * 16)) is Verdict.REJECTED   # out of range
    assert f.check(memome(4, fitness=1e9)) is Verdict.REJECTED
    assert f.check(memome(1)) is Verdict.ACCEPTED            # the rejects did not move it to 4
    own = memome(1, sender="thymio_0")
    f.sent(own)
    assert f.check(own) is Verdict.ECHO
    assert f.check(memome(2)) is Verdict.ACCEPTED


def test_the_runners_agents_refuse_a_replayed_broadcast():
    from thymio_adapt.adapt.agent import RobotAgent
    from thymio_adapt.adapt.engine import make_engine

    cfg = config_from_dict({"robots": 2})
    e = make_engine(cfg, "thymio_0", np.random.default_rng(0))
    a = RobotAgent(e, SocialFilter.for_config(cfg, "thymio_0", e.parts.space),
                   delivery_rng=np.random.default_rng(1))
    m = memome(0, fitness=50_000.0)
    assert a.receive(m) is Verdict.ACCEPTED
    assert a.receive(m) is Verdict.REJECTED
    assert len(a.inbox) == 1 and a.rejected_total == 1


# -- the supervisor's filter ---------------------------------------------------------------------
def msg(**kw):
    base = {"sender": "thymio_1", "evaluation": 0, "active_sensors": [True] * 7, "fitness": 10.0}
    base.update(kw)
    return SimpleNamespace(**base)


def test_the_record_filter_refuses_replayed_broadcasts_per_kind():
    f = RecordFilter(ROSTER, n_sensors=7, n_weights=16, weight_range=4.0)
    f.check_broadcast(msg(evaluation=1), 1.0, kind="genome")
    f.check_broadcast(msg(evaluation=1, weights=[0.5] * 16), 1.0)    # a memome, same evaluation
    f.check_broadcast(msg(evaluation=0, sender="thymio_2"), 1.0, kind="genome")
    replays = (("genome", msg(evaluation=1)), ("memome", msg(evaluation=0, weights=[0.5] * 16)))
    for kind, m in replays:
        with pytest.raises(RejectedRecord, match="not after its previous one") as err:
            f.check_broadcast(m, 1.0, kind=kind)
        f.count(kind, err.value, m.sender)
    assert f.rejected == {f"genome: {STALE_COUNTER}": 1, f"memome: {STALE_COUNTER}": 1}
    with pytest.raises(RejectedRecord, match="weights"):     # a reject does not advance
        f.check_broadcast(msg(evaluation=3, weights=[9.0] * 16), 1.0)
    f.check_broadcast(msg(evaluation=2, weights=[0.5] * 16), 1.0)


def test_a_stale_fitness_record_is_counted_under_the_named_reason():
    f = RecordFilter(ROSTER)
    rec = SimpleNamespace(robot="thymio_0", evaluation=0, active_sensors=[True] * 7, fitness=1.0,
                          current_fitness=1.0, sigma=1.0, max_fitness=100.0, source_robot="")
    f.check_fitness("thymio_0", rec, 1.0)
    with pytest.raises(RejectedRecord) as err:
        f.check_fitness("thymio_0", rec, 1.0)
    f.count("fitness", err.value, "thymio_0")
    assert f.rejected == {f"fitness: {STALE_COUNTER}": 1}
