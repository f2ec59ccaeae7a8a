"""
The robot agent: one robot's engine, its inbox and its evaluation boundary -- the swarm protocol.

Both the batch runner (:mod:`thymio_adapt.running.runner`, all robots in one process) and the ROS
engine node (:mod:`thymio_adapt.ros.engine_node`, one robot per node) drive :class:`RobotAgent`,
so the protocol is written once:

- **inbox**: a received broadcast passes the robot's :class:`~.social.SocialFilter` (``receive``;
  in the ROS graph the social node holds the filter and hands over only accepted ones:
  ``accept``) and waits in the inbox;
- **boundary rule**: when an evaluation ends at sim time ``now``, the broadcasts stamped before
  ``now`` are taken in, oldest instant first; those stamped ``now`` -- sent at the same instant
  by the other robots -- wait for the next boundary (the original robot reads its inbox right
  after its own send, original_code_ICES.py:676-687, so what others send at that instant is
  read at its next read). Then the engine scores the evaluation and picks the next candidate.
  After an individual's first evaluation outside its lifetime nothing is taken in
  (original_code_ICES.py:600: no inbox read follows it).
- **delivery order** within one instant (``social.delivery_order``): ``random`` -- each robot
  takes the senders of one instant in its own seeded random order (on the real robots messages
  reached one shared inbox in network arrival order, original_code_ICES.py:105-124, 687), a
  sender's genome before its memome; ``sender`` -- every robot in sender-name order
  (:func:`delivery_key`, an alternative order kept for comparison).
- **boundary genomes** (``evolution.boundary_genomes``): ``new_store`` -- broadcasts of the
  instant at which this robot started a new individual enter the new, emptied stores (the
  original's order); ``old_store`` -- they are dropped, as if taken in before the clearing.
- **inbox read** (``social.inbox_read``): ``half_drain`` (the default) -- a boundary takes in
  only the oldest ⌈n/2⌉ of the n broadcasts due (by stamp, then delivery order), the rest wait for
  the next boundary, as the original inbox drained (original_code_ICES.py:116-124: it pops the
  list it iterates over); ``all`` -- every broadcast due;
- **message loss** (``social.message_loss``): a broadcast the channel loses never reaches the
  robot (:class:`~.channel.MessageLoss`, drawn per receiver and message), in ``receive`` and in
  ``accept`` alike;
- rejected broadcasts are counted by the filter (or reported by the social node) and that count
  goes into each fitness record.

With an evaluation cycle (``cycle``: recovery + measured steps of one robot, built by
:func:`thymio_adapt.running.agents.make_agent`) :meth:`RobotAgent.step` runs the evaluations tick
by tick, as the engine node does.

May import numpy, :mod:`thymio_adapt.names`, :mod:`thymio_adapt.records` and ``adapt`` modules.
"""

from __future__ import annotations

import itertools

import numpy as np

from thymio_adapt.names import natural_key
from thymio_adapt.records import GenomeBroadcast, MemomeBroadcast
from thymio_adapt.adapt.channel import MessageLoss
from thymio_adapt.adapt.engine import AdaptationEngine, Outcome
from thymio_adapt.adapt.social import SocialFilter, Verdict

#: a broadcast stamped within this of ``now`` belongs to the current boundary
STAMP_TOLERANCE = 1e-9


def _instant_of(msg) -> int:
    """
    Return the instant a broadcast belongs to.

    In whole nanoseconds (the stamps' resolution on ROS).
    """
    return round(msg.stamp * 1e9)


def delivery_key(msg) -> tuple:
    """Deterministic order in which a robot takes in the broadcasts of one instant."""
    return (msg.stamp, natural_key(msg.sender), 0 if isinstance(msg, GenomeBroadcast) else 1)


class RobotAgent:
    def __init__(
        self,
        engine: AdaptationEngine,
        social_filter: SocialFilter | None = None,
        cycle=None,
        world=None,
        delivery_rng: np.random.Generator | None = None,
        loss: MessageLoss | None = None,
    ):
        self.engine = engine
        #: the channel's losses on the way to this robot (None: a lossless channel)
        self.loss = loss
        social, evolution = engine.parts.social.cfg, engine.parts.evolution
        self.random_order = social.delivery_order == "random"
        if self.random_order and delivery_rng is None:
            raise ValueError("social.delivery_order 'random' needs the agent's delivery_rng")
        #: the receiver's own stream for the order of one instant's senders
        self.delivery_rng = delivery_rng
        self.drop_boundary = evolution.boundary_genomes == "old_store"
        self.half_drain = social.inbox_read == "half_drain"
        self.drop_memomes = evolution.clear_memome_store
        self.filter = social_filter
        self.cycle = cycle
        #: what tasks see of the world in :meth:`step` (poses, events); None: nothing
        self.world = world
        self.inbox: list = []
        #: rejects counted outside this process (the ROS social node's running total)
        self.remote_rejected = 0
        #: called before each take-in, to make the inbox whole first (the ROS delivery barrier)
        self.before_take_in = None

    @property
    def name(self) -> str:
        return self.engine.name

    @property
    def done(self) -> bool:
        return self.engine.done

    @property
    def rejected_total(self) -> int:
        return self.remote_rejected + (
            self.filter.rejected_total if self.filter is not None else 0
        )

    # -- messages ----------------------------------------------------------------------------
    def receive(self, msg) -> Verdict:
        """
        Take a broadcast from the swarm.

        Filtered, and if accepted queued for the next boundary.
        """
        if self.loss is not None and self.loss.lost(msg):
            return Verdict.LOST
        verdict = self.filter.check(msg) if self.filter is not None else Verdict.ACCEPTED
        if verdict is Verdict.ACCEPTED:
            self.inbox.append(msg)
        return verdict

    def accept(self, msg) -> None:
        """Take a broadcast another component has already filtered (the ROS social node)."""
        if self.loss is not None and self.loss.lost(msg):
            return
        self.inbox.append(msg)

    def sent(self, msg) -> None:
        """Note that an own broadcast went out (so its echo is recognised)."""
        if self.filter is not None:
            self.filter.sent(msg)

    def delivery_order(self, due: list) -> list:
        """
        Return the order in which this robot takes in ``due`` broadcasts: instant by instant.

        Within one instant the senders in natural order (``sender``) or in a permutation drawn from
        :attr:`delivery_rng` (``random``, one draw per instant), a sender's genome first.
        """
        ordered = sorted(due, key=delivery_key)
        if not self.random_order:
            return ordered
        out: list = []
        for _, instant in itertools.groupby(ordered, key=_instant_of):
            senders: dict[str, list] = {}
            for m in instant:
                senders.setdefault(m.sender, []).append(m)
            groups = list(senders.values())
            for k in self.delivery_rng.permutation(len(groups)):
                out.extend(groups[k])
        return out

    def _stale(self, m) -> bool:
        """
        Tell whether ``m`` is of (or before) the instant the current individual started.

        Dropped under ``boundary_genomes: old_store``.
        """
        cleared = self.engine.cleared_at
        if not self.drop_boundary or cleared is None or m.stamp > cleared + STAMP_TOLERANCE:
            return False
        return isinstance(m, GenomeBroadcast) or self.drop_memomes

    def _take_in(self, now: float) -> None:
        due = [m for m in self.inbox if m.stamp < now - STAMP_TOLERANCE]
        waiting = [m for m in self.inbox if m.stamp >= now - STAMP_TOLERANCE]
        ordered = self.delivery_order(due)
        if self.half_drain:
            read = -(-len(ordered) // 2)
            ordered, left = ordered[:read], ordered[read:]
            waiting = left + waiting
        self.inbox = waiting
        for m in ordered:
            if self._stale(m):
                continue
            if isinstance(m, GenomeBroadcast):
                self.engine.receive_genome(m)
            elif isinstance(m, MemomeBroadcast):
                self.engine.receive_memome(m)
            else:
                raise TypeError(f"not a broadcast: {type(m).__name__}")

    # -- evaluations ---------------------------------------------------------------------------
    def next_candidate(self):
        return self.engine.next_candidate()

    def finish_evaluation(self, fitness: float, now: float) -> Outcome:
        """Run the evaluation boundary at sim time ``now`` (see the module docstring)."""
        if not self.engine.evaluating_uncounted:
            if self.before_take_in is not None:
                self.before_take_in()
            self._take_in(now)
        outcome = self.engine.finish_evaluation(fitness, now, rejected=self.rejected_total)
        if not self.engine.done:
            self.engine.next_candidate()
        return outcome

    def step(self, inputs, end_time: float):
        """
        One control step of this robot's own cycle.

        ``(1, n_sensors)`` inputs → ``((1, 2) motor targets, Outcome or None)``; ``end_time`` is
        the sim time at the end of the step (the boundary's ``now`` when the evaluation ends with
        it).
        """
        cycle = self.cycle
        if cycle.finished:
            cycle.begin([self.next_candidate()])
        motors = cycle.step(inputs, self.world)
        outcome = None
        if cycle.finished:
            fitness = cycle.end(self.world)
            outcome = self.finish_evaluation(float(fitness[0]), end_time)
        return motors, outcome
