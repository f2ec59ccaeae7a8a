"""
Social learning: the one filter every received broadcast passes, and the seed-000 social policy.

:class:`SocialFilter` decides what may reach a robot's stores: well-formed (lengths from the robot
model and memome space, finite numbers, weights and fitness in range), from another robot, not
the robot's own broadcast coming back (an echo, skipped, not counted), and with an evaluation
counter strictly above the one of that sender's last accepted broadcast of the same kind (a
replay or a stale copy is refused). Rejects are counted per reason; the count goes into every
fitness record. The ROS social node and the batch runner's agents use this same filter; the
engine never validates again.

:class:`MemomePolicy` is the seed's social policy: what to send (the current memome when its
fitness is above the threshold), what to keep (a LIFO store), when to use it (at rate ``rate``)
and how (recombination of applicable weights).

May import numpy, :mod:`thymio_adapt.records` and :mod:`.message_rules`.
"""

from __future__ import annotations

from collections import Counter, deque
from enum import Enum

import numpy as np

from thymio_adapt.adapt import message_rules as rules
from thymio_adapt.adapt.memome import MemomeStore
from thymio_adapt.adapt.message_rules import MAX_NAME, STALE_COUNTER, Rejected
from thymio_adapt.records import GenomeBroadcast, MemomeBroadcast

__all__ = ["MAX_NAME", "STALE_COUNTER", "RejectedMessage", "SocialFilter", "Verdict"]

#: distinct reject reasons counted separately (the rest as "other")
MAX_REASONS = 64
#: senders whose last counter is remembered when no roster bounds them (the oldest forgotten)
MAX_SENDERS = 256

#: a broadcast from another robot that must not reach a store (the rules' one exception)
RejectedMessage = Rejected


class Verdict(Enum):
    ACCEPTED = "accepted"
    ECHO = "echo"  # the robot's own broadcast coming back: skipped, not counted
    REJECTED = "rejected"
    LOST = "lost"  # never reached this robot (social.message_loss): not seen, not counted


def clock_tolerance(cfg) -> float:
    """
    Seconds a genuine stamp may lie ahead of the receiver's clock: 5 s, or two evaluations.

    A node of its own process in the simulated graph takes its clock from ``/clock``, which the
    arena sends every few ticks, best effort, and the node handles in turn with the rest of its
    work: under load its clock lags the sender's by a tick count that depends on the scheduler.
    Against one evaluation (1 s for short ones) such a lag rejected genuine broadcasts, and so
    changed a seeded run; a stamp far in the future is still rejected.
    """
    return max(5.0, 2.0 * cfg.evaluation_seconds)


class SocialFilter:
    """Validation, echo detection and reject counts of one robot (``own_name``)."""

    def __init__(
        self,
        own_name: str,
        n_sensors: int,
        n_weights: int,
        weight_range: float,
        max_fitness: float,
        echo_memory: int = 64,
        *,
        roster=None,
        budget: int | None = None,
        stamp_tolerance: float = 30.0,
    ):
        self.own_name = own_name
        #: robots allowed to send (None: anyone but this robot); ``budget``: evaluations per robot
        self.roster = frozenset(roster) if roster is not None else None
        self.budget = budget
        #: seconds a stamp may lie ahead of the receiver's clock (``check(msg, now)``)
        self.stamp_tolerance = stamp_tolerance
        self.n_sensors = n_sensors
        self.n_weights = n_weights
        self.weight_range = weight_range
        self.max_fitness = max_fitness
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        #: the full message of the latest reject (for logs)
        self.last_reason: str | None = None
        self._own: deque = deque(maxlen=echo_memory)
        #: (kind, sender) -> evaluation counter of its last accepted broadcast of that kind
        self.last_evaluation: dict[tuple[str, str], int] = {}

    @classmethod
    def for_config(cls, cfg, own_name: str, space) -> "SocialFilter":
        from thymio_adapt.names import robot_names

        return cls(
            own_name,
            cfg.robot_model().n_sensors,
            space.n_weights,
            space.weight_range,
            cfg.task.max_fitness,
            roster=robot_names(cfg.robots),
            budget=cfg.evaluations,
            stamp_tolerance=clock_tolerance(cfg),
        )

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def sent(self, msg) -> None:
        """Remember an own broadcast, so its echo is recognised."""
        self._own.append(msg)

    def _is_echo(self, msg) -> bool:
        for i, own in enumerate(self._own):
            if type(own) is type(msg) and own == msg:
                del self._own[i]
                return True
        return False

    def check(self, msg, now: float | None = None) -> Verdict:
        """
        Judge one received broadcast (a GenomeBroadcast or MemomeBroadcast).

        ``now``: the receiver's clock (simulated seconds), for the stamp check (None: not checked).
        """
        if self._is_echo(msg):
            return Verdict.ECHO
        kind = "genome" if isinstance(msg, GenomeBroadcast) else "memome"
        try:
            key, ev = self._judge(kind, msg, now)
        except (Rejected, ValueError, TypeError, OverflowError) as exc:
            self.count_reject(kind, exc)
            return Verdict.REJECTED
        if key not in self.last_evaluation and len(self.last_evaluation) >= MAX_SENDERS:
            self.last_evaluation.pop(next(iter(self.last_evaluation)))
        self.last_evaluation[key] = ev
        self.accepted += 1
        return Verdict.ACCEPTED

    def _judge(self, kind: str, msg, now: float | None) -> tuple[tuple[str, str], int]:
        """Apply the run's rules (:mod:`.message_rules`); return the sender's counter key."""
        if not isinstance(msg, (GenomeBroadcast, MemomeBroadcast)):
            raise Rejected(f"not a broadcast: {type(msg).__name__}", "malformed")
        sender = rules.name("sender", msg.sender)
        if sender == self.own_name:
            raise Rejected(f"sender {sender!r} is this robot", "own_name")
        if self.roster is not None:
            rules.on_roster(sender, self.roster)
        ev = (
            rules.within_budget(msg.evaluation, self.budget)
            if self.budget is not None
            else int(msg.evaluation)
        )
        rules.stamp_of_run(msg.stamp, now, self.stamp_tolerance)
        rules.active_sensors(msg.active_sensors, self.n_sensors)
        rules.bounded("fitness", msg.fitness, self.max_fitness)
        if isinstance(msg, MemomeBroadcast):
            rules.weights(msg.weights, self.n_weights, self.weight_range)
        key = (kind, sender)
        rules.advances(self.last_evaluation.get(key), ev, sender, kind)
        return key, ev

    def count_reject(self, kind: str, exc: BaseException) -> str:
        """Count a reject (also one found before the message could be read); returns the reason."""
        reason = f"{kind}: {rules.reason_of(exc)}"[:120]
        if reason not in self.rejected and len(self.rejected) >= MAX_REASONS:
            reason = f"{kind}: other"  # forged senders must not grow the counter without bound
        self.rejected[reason] += 1
        self.last_reason = str(exc)[:500]
        return reason


class MemomePolicy:
    """
    Seed-000 social learning (``social`` section).

    Threshold broadcasts, LIFO store, recombination.
    """

    def __init__(self, social, max_fitness: float, space):
        self.cfg = social
        self.max_fitness = max_fitness
        self.space = space
        self.store = MemomeStore(social.store_size, social.full_store)

    @property
    def enabled(self) -> bool:
        return self.cfg.enabled

    def hear(self, msg: MemomeBroadcast) -> None:
        """Keep an (already filtered) memome of another robot."""
        if self.cfg.enabled:
            self.store.push(msg)

    def wants_step(self, rng: np.random.Generator) -> bool:
        """Is this learning step social? (draws from ``rng`` only when social learning is on)."""
        return self.cfg.enabled and rng.random() < self.cfg.rate and len(self.store) > 0

    def candidate(
        self, weights: np.ndarray, genome: np.ndarray
    ) -> tuple[np.ndarray, MemomeBroadcast]:
        """
        Return the newest stored memome recombined into the own one.

        Also return that memome (its source).
        """
        msg = self.store.pop()
        return (
            self.space.recombine(
                weights,
                genome,
                np.asarray(msg.weights, dtype=float),
                np.asarray(msg.active_sensors, dtype=bool),
            ),
            msg,
        )

    def should_send(self, fitness: float) -> bool:
        return self.cfg.enabled and fitness > self.cfg.threshold * self.max_fitness
