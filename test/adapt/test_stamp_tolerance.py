"""
How far ahead of the receiver's clock a broadcast's stamp may be (adapt/social.py).

A node of its own process takes its clock from ``/clock``, which lags the sender's; with short
evaluations the old tolerance (one evaluation, at least 1 s) rejected genuine broadcasts. Without
ROS.
"""

import numpy as np

from thymio_adapt.adapt.engine import make_parts
from thymio_adapt.adapt.social import SocialFilter, Verdict, clock_tolerance
from thymio_adapt.config import config_from_dict
from thymio_adapt.records import MemomeBroadcast


def _filter(cfg) -> SocialFilter:
    return SocialFilter.for_config(cfg, "thymio_0", make_parts(cfg).space)


def _memome(cfg, evaluation: int, stamp: float) -> MemomeBroadcast:
    n = make_parts(cfg).space.n_weights
    return MemomeBroadcast(
        "thymio_1", 0, evaluation, (True,) * 7, tuple(np.zeros(n)), 1.0, stamp=stamp
    )


def test_short_evaluations_a_clock_lagging_seconds_behind_still_takes_genuine_broadcasts():
    cfg = config_from_dict(
        {"robots": 3, "evaluations": 12, "timing": {"recovery_steps": 0, "evaluation_steps": 3}}
    )
    f = _filter(cfg)
    # 40 ticks of /clock lag (2 s at 20 Hz): with a 1 s tolerance this was "ahead of the clock"
    assert f.check(_memome(cfg, 6, stamp=2.05), now=0.0) is Verdict.ACCEPTED
    assert f.check(_memome(cfg, 7, stamp=4.9), now=0.0) is Verdict.ACCEPTED
    # a stamp far in the future is still a forgery
    assert f.check(_memome(cfg, 8, stamp=5.2), now=0.0) is Verdict.REJECTED
    assert "ahead of the run's clock" in f.last_reason


def test_the_tolerance_is_two_evaluations_when_they_are_longer():
    cfg = config_from_dict({"robots": 3})
    assert clock_tolerance(cfg) == 2 * cfg.evaluation_seconds > 5.0
    f = _filter(cfg)
    ahead = 1.9 * cfg.evaluation_seconds
    assert f.check(_memome(cfg, 1, stamp=10.0 + ahead), now=10.0) is Verdict.ACCEPTED
    assert f.check(_memome(cfg, 2, stamp=10.0 + 2.1 * cfg.evaluation_seconds), now=10.0) is (
        Verdict.REJECTED
    )
