"""
The run's control commands on a node.

``/experiment/start`` and ``/experiment/stop`` with the run's id
(:func:`~thymio_adapt.adapt.roster.parse_control`).

:class:`RunControl` declares the ``run_id`` parameter (the launcher hands every process of its
run the token the supervisor uses), subscribes to both commands and calls ``on_start`` /
``on_stop`` only for commands carrying that id; anything else is counted in :attr:`rejected` and
logged (throttled). Without a ``run_id`` (a graph started by hand) the id of the first roster
the supervisor publishes (latched) is adopted -- a supervisor given its id by a launcher
(``thymio-adapt swarm``, ``swarm.launch.py``) publishes none; a command that comes before that
roster (both are latched, so a late node may get them in any order) is kept (the newest
:data:`EARLY_KEPT`) and judged once the roster is in.
"""

from __future__ import annotations

from collections import deque

from std_msgs.msg import String

from thymio_adapt.adapt.roster import ROSTER_TOPIC, Roster, parse_control
from thymio_adapt.ros import topics
from thymio_adapt.ros.params import declare

EARLY_KEPT = 16  # commands kept while the roster is awaited (a flood cannot grow the list)


class RunControl:

    def __init__(self, node, on_start=None, on_stop=None):
        self.node = node
        self.run_id = str(
            declare(
                node,
                "run_id",
                "",
                "the run's id: start/stop commands without it are "
                "ignored (empty: adopt the supervisor's roster's)",
            )
        )
        self.on_start = on_start
        self.on_stop = on_stop
        self.rejected = 0
        #: commands heard before the roster (verb, message, callback): the newest EARLY_KEPT
        self._early: deque = deque(maxlen=EARLY_KEPT)
        if on_start is not None:
            node.create_subscription(
                String,
                topics.START,
                lambda m: self._on(m, "start", self.on_start),
                topics.LATCHED_QOS,
            )
        if on_stop is not None:
            node.create_subscription(
                String,
                topics.STOP,
                lambda m: self._on(m, "stop", self.on_stop),
                topics.LATCHED_QOS,
            )
        if not self.run_id:
            self._roster_sub = node.create_subscription(
                String, ROSTER_TOPIC, self._on_roster, topics.LATCHED_QOS
            )

    def _on_roster(self, msg: String) -> None:
        if self.run_id:
            return
        try:
            run_id = Roster.from_json(msg.data).run_id
        except ValueError as exc:
            self.node.get_logger().warning(f"ignored a malformed roster: {str(exc)[:200]}")
            return
        if not run_id:  # a launcher's run: the id comes as a parameter, never on the graph
            self.node.get_logger().warning(
                "the roster carries no run id and this node was given none (parameter run_id): "
                "start and stop commands are ignored", throttle_duration_sec=10.0,
            )
            return
        self.run_id = run_id
        early = list(self._early)
        self._early.clear()
        for verb, command, callback in early:
            self._on(command, verb, callback)

    def _on(self, msg: String, verb: str, callback) -> None:
        if not self.run_id:  # no roster yet: judge the command when it comes
            self._early.append((verb, msg, callback))
            return
        try:
            detail = parse_control(msg.data, self.run_id, verb)
            if detail is None:
                self.rejected += 1
                self.node.get_logger().warning(
                    f"ignored a {verb} command without this run's id ({self.rejected} so far): "
                    f"{msg.data[:80]!r}",
                    throttle_duration_sec=2.0,
                )
                return
            callback(detail)
        except Exception as exc:  # never raised through the executor
            self.rejected += 1
            self.node.get_logger().error(
                f"{verb} command failed: {type(exc).__name__}: {str(exc)[:200]}",
                throttle_duration_sec=2.0,
            )
