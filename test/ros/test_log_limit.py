"""The reject-log limit shared by the social node and the supervisor (issue 9: cheap rejects)."""

from __future__ import annotations

import pytest

from thymio_adapt.ros.log_limit import LogLimit


class _Clock:

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_the_first_pass_then_one_per_period_with_the_suppressed_count():
    clock = _Clock()
    limit = LogLimit(first=3, period=1.0, clock=clock)
    assert [limit.allow() for _ in range(3)] == [(True, 0)] * 3
    assert [limit.allow() for _ in range(4)] == [(False, 0)] * 4
    clock.t += 0.99
    assert limit.allow() == (False, 0)
    clock.t += 0.01
    assert limit.allow() == (True, 5)  # 5 suppressed since the last one logged
    assert limit.allow() == (False, 0)
    clock.t += 2.5
    assert limit.allow() == (True, 1)
    assert limit.events == 11


def test_with_no_free_events_the_first_still_passes():
    clock = _Clock()
    limit = LogLimit(first=0, period=2.0, clock=clock)
    assert limit.allow() == (True, 0)
    assert limit.allow() == (False, 0)
    clock.t += 2.0
    assert limit.allow() == (True, 1)


@pytest.mark.parametrize("first, period", [(-1, 1.0), (0, 0.0), (5, -1.0)])
def test_bad_limits_are_refused(first, period):
    with pytest.raises(ValueError):
        LogLimit(first, period)
