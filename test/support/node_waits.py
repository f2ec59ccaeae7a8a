"""
Waiting on what can be observed, for tests that act on nodes, links and processes (issue 23).

Instead of a fixed sleep standing for "delivered by now" or "it runs by now", a condition with a
generous time-out that fails saying what did not happen: on a fast machine it holds at once, on a
loaded one it holds later, and either way the test goes on from a known state.

- :func:`wait_for`: poll a predicate; AssertionError naming what was awaited on time-out.
- :func:`matched`: a publisher and a subscription that know each other, on both sides of DDS.
- :func:`all_acked`: every message of a reliable publisher is in every matched reader's history.
- :class:`WatchedLock`: an RLock that counts the acquisitions that had to wait for it.
- :func:`feed_watchdog`: command a robot link steadily (the robot's watchdog must keep the motors
  going meanwhile); returns when the last command went out, for a stop latency measured from it.
"""

from __future__ import annotations

import threading
import time

from support.holds import wait_until

#: generous: what a loaded two-core machine may take for what takes milliseconds when idle
PATIENCE = 30.0


def wait_for(predicate, timeout: float = PATIENCE, what: str = "the condition", step=0.01):
    """Return once ``predicate()`` holds; AssertionError naming ``what`` after ``timeout`` s."""
    if not wait_until(predicate, timeout, step):
        raise AssertionError(f"{what}: not within {timeout:g} s")


def matched(pub, sub, timeout: float = PATIENCE) -> None:
    """
    Wait until publisher ``pub`` and subscription ``sub`` (same topic) have matched each other.

    Both sides: a writer that knows the reader is not yet a reader that accepts the writer's data.
    """
    wait_for(
        lambda: pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1,
        timeout,
        f"{pub.topic_name}: publisher and subscription matched",
    )


def all_acked(pub, timeout: float = PATIENCE) -> None:
    """Wait until every reader matched with reliable ``pub`` acknowledged all it published."""
    from rclpy.duration import Duration

    assert pub.wait_for_all_acked(
        Duration(seconds=timeout)
    ), f"{pub.topic_name}: not every message acknowledged within {timeout:g} s"


class WatchedLock:
    """
    A reentrant lock (``with lock:``) that counts in ``waited`` the acquisitions that had to wait.

    ``waited > 0`` while a thread holds it: another thread has tried to take it, and waits.
    """

    def __init__(self):
        self._lock = threading.RLock()
        self.waited = 0

    def __enter__(self):
        if not self._lock.acquire(blocking=False):
            self.waited += 1
            self._lock.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self._lock.release()


def feed_watchdog(
    fake, link, targets, commands: int = 8, period: float = 0.1, also=None, window: float = 0.4
) -> float:
    """
    Send ``targets`` every ``period`` s through ``link``, ``commands`` times; return the last time.

    ``also()`` runs after each command (e.g. a read). Before each command but the first, the
    motors must still turn: asserted when the previous command went out less than ``window`` s
    before, within the watchdog's limit (0.5 s after the robot got it) at any machine speed. A
    check this thread came too late for (stalled for ``window`` s by a loaded machine) says
    nothing about the watchdog: it is not made, and one more command is sent instead.
    """
    targets = tuple(targets)
    sent: list[float] = []
    checked = 0
    while len(sent) < commands or checked < commands - 1:
        assert len(sent) < 10 * commands, (
            f"only {checked} of {len(sent)} commands went out within {window} s of the previous "
            "one: this thread was stalled again and again"
        )
        if sent and time.monotonic() - sent[-1] < window:
            assert fake.motor_targets == targets, (
                f"motors {fake.motor_targets} {time.monotonic() - sent[-1]:.3f} s after a "
                f"command {targets}: the watchdog stopped them while commands came"
            )
            checked += 1
        sent.append(time.monotonic())
        link.set_wheel_targets(*targets)
        if also is not None:
            also()
        if len(sent) < commands or checked < commands - 1:
            time.sleep(period)  # paces the command stream
    return sent[-1]
