"""
Subscriptions taken at a bounded rate, so a flood is shed by DDS instead of by Python.

An executor hands every arriving message to Python (tens of microseconds each, however cheap the
callback); under a 10 kHz flood on the swarm topics that alone took the cores from the lock-step
control. A :class:`PolledReader` holds its subscriptions on a node of its own that no executor
spins, so nothing runs when a message arrives: DDS keeps the newest ``depth`` messages of each
topic in the reader's history, in C++ (KEEP_LAST: the oldest are dropped), and a wall-clock timer
on the owner's executor takes at most ``per_poll`` of them per topic every ``period`` seconds and
hands each, as raw bytes, to its handler. Without a flood the budget is far above the swarm's
own traffic and nothing is lost, only delayed by at most one period (broadcasts are read at the
next evaluation boundary, seconds later in sim time); under a flood, what exceeds the budget is
dropped before anyone reads it, genuine broadcasts included (only authentication, SROS2, can tell
a forged sender from a real one). Polls that end at the budget with messages left are counted
(``saturated``): each one means the history may have overflowed.
"""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.node import Node
from rclpy.qos import QoSProfile

from thymio_adapt.ros.topics import wall_clock

#: default budget: 20 messages per topic per 10 ms = 2 kHz per topic, hundreds of times a swarm's
#: own broadcast rate
PERIOD_S = 0.01
PER_POLL = 20


@dataclass
class _Entry:
    sub: object
    handler: object
    taken: int = 0
    saturated: int = 0


class PolledReader:
    """
    Raw-byte subscriptions on a node nobody spins, taken by a timer of ``owner``'s.

    ``owner``'s executor runs the timer (so the handlers run on the owner's thread, as its own
    callbacks would); ``name`` names the reader node (in ``owner``'s namespace and context).
    """

    def __init__(
        self,
        owner: Node,
        name: str,
        period: float = PERIOD_S,
        per_poll: int = PER_POLL,
        callback_group=None,
        on_poll=None,
    ):
        if not period > 0 or per_poll < 1:
            raise ValueError(f"period must be > 0 and per_poll >= 1, got {period}, {per_poll}")
        self.per_poll = int(per_poll)
        # not the process's global arguments: a ``use_sim_time`` there would give this node a
        # /clock subscription, which the arena counts as an outside listener (then /clock goes
        # out every tick)
        self.node = Node(
            name,
            namespace=owner.get_namespace(),
            context=owner.context,
            use_global_arguments=False,
            enable_rosout=False,
            start_parameter_services=False,
        )
        self.entries: list[_Entry] = []
        #: called with the number taken after each timed poll that took any
        self.on_poll = on_poll
        self.timer = owner.create_timer(
            period, self._timed_poll, clock=wall_clock(), callback_group=callback_group
        )
        self._owner = owner

    def add(self, msg_type, topic: str, qos: QoSProfile, handler) -> None:
        """Subscribe to ``topic``; ``handler(raw_bytes)`` gets each message taken."""
        sub = self.node.create_subscription(msg_type, topic, _never, qos, raw=True)
        self.entries.append(_Entry(sub, handler))

    def _timed_poll(self) -> None:
        n = self.poll()
        if n and self.on_poll is not None:
            self.on_poll(n)

    def poll(self, limit: int | None = None) -> int:
        """Take up to ``limit`` (default ``per_poll``) messages per topic; return how many."""
        total = 0
        budget = self.per_poll if limit is None else limit
        for e in self.entries:
            sub = e.sub
            n = 0
            while n < budget:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
                if got is None:
                    break
                n += 1
                e.handler(got[0])
            else:
                e.saturated += 1
            e.taken += n
            total += n
        return total

    @property
    def saturated(self) -> int:
        return sum(e.saturated for e in self.entries)

    @property
    def taken(self) -> int:
        return sum(e.taken for e in self.entries)

    def stop_polling(self) -> None:
        """Stop the timer: from now on only explicit :meth:`poll` calls read the topics."""
        if self.timer is not None:
            self._owner.destroy_timer(self.timer)
            self.timer = None

    def destroy(self) -> None:
        self.stop_polling()
        self.node.destroy_node()


def _never(_msg) -> None:  # the reader's node is never spun: nothing calls this
    raise AssertionError("a polled subscription's callback ran: its node was spun")


__all__ = ["PER_POLL", "PERIOD_S", "PolledReader"]
