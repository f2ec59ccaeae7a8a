"""
A log limit by the caller's own clock check: the first events in full, then one per period.

Why not rclpy's ``throttle_duration_sec``: it inspects the caller's stack frames on every call
(about 0.8 ms a message), which under a flood of rejects was most of the flood's cost.
"""

from __future__ import annotations

import time


class LogLimit:
    """The first ``first`` events pass, then at most one per ``period`` seconds."""

    def __init__(self, first: int = 50, period: float = 1.0, clock=time.monotonic):
        if first < 0 or not period > 0:
            raise ValueError(f"first must be >= 0 and period > 0, got {first}, {period}")
        self.first = int(first)
        self.period = float(period)
        self._clock = clock
        self.events = 0
        self._logged_at: float | None = None
        self._suppressed = 0

    def allow(self) -> tuple[bool, int]:
        """
        Count one event; return (log it now?, events suppressed since the last one logged).

        The suppressed count is reset when an event is let through.
        """
        self.events += 1
        now = self._clock()
        if (
            self.events <= self.first
            or self._logged_at is None
            or now - self._logged_at >= self.period
        ):
            self._logged_at = now
            suppressed, self._suppressed = self._suppressed, 0
            return True, suppressed
        self._suppressed += 1
        return False, 0


__all__ = ["LogLimit"]
