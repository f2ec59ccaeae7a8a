"""
Seed-001 engine node ``r2r``: one robot's robot-to-robot NEAT learner (Algorithm 1).

The node holds the robot's own arena -- robots never meet in seed 001, so its one-robot planar
world lives in this process (:func:`~.runner.make_arena`, drawing from the
stream keyed by (seed, robot index)) -- and drives :class:`~.exchange.R2RRobot`
through the very calls of the batch runner
(:func:`~thymio_adapt.studies.seed001.runner.evaluate_in_arena`), so the same seed gives the same
fitness sequence, record by record:

- every evaluation: a ``fitness`` record (``NeatFitnessRecord``, reliable, transient-local);
- every generation end: its best own individual as an *offer* on ``/swarm/neat_genome``
  (``NeatGenome``, receiver ""), then it waits for the offer of generation g of the other robot
  its partner stream picked, takes it in (Algorithm 1: replaces its worst if strictly fitter) and
  publishes the *outcome* (receiver = this robot, accepted, compared fitness) on the same topic --
  the outcomes are what the supervisor records, as the batch runner's bag holds them.

Received offers are screened on arrival (:class:`OfferInbox`). Before deserialising, by size
(:func:`offer_bytes_bound`) and by head (:func:`peek_offer`, :meth:`OfferInbox.screen`): outcome
records skipped, sender on the run's robots, generation within the run, old generations and
offers already kept skipped, and a (sender, generation) that has sent
:attr:`OfferInbox.flood_after` rejected offers refused unread -- so a flood costs a bounded number
of deserialisations, and a genuine robot, one offer per generation, never reaches the cap. Then:
not this robot (its own offers coming back are recognised and skipped; anything else claiming
its name is rejected), fitness within the task's range, then
:func:`~thymio_adapt.adapt.neat.serialize.validate_genome_dict` (sizes, finite numbers, known
activations, no dangling connections). Rejects are counted by reason in the robot's counter (the
records' ``rejected_messages``), never adopted, and never take the place of the partner's real
offer. The first valid offer per (sender, generation) is kept.

Node ids and innovation numbers need no communication: the structural registry of
:mod:`thymio_adapt.adapt.neat.innovation` gives the same id to the same structure in every process,
and each robot numbers genes itself, a received genome's too (its learner's history).

The robot waits for the supervisor's start command and, when done, stays up (its offers stay
available to slower robots) until the stop command.

May import rclpy, the messages and this package.
"""

from __future__ import annotations

import math
import struct
import sys
from collections import Counter

from thymio_adapt.adapt.neat.serialize import GenomeRejected, validate_genome_dict
from thymio_adapt.adapt.roster import peek_strings

GENOME_TOPIC = "/swarm/neat_genome"


class OfferInbox:
    """
    Offers received by one robot, screened on arrival (ROS-free: plain dicts in, verdicts out).

    ``robot``: the :class:`~.exchange.R2RRobot`; ``roster``: every robot's name;
    ``fitness_bound``: what an evaluation can score at most (the task's control steps: one puck is
    carried at a time, so a robot delivers at most one per step). Rejects go to
    ``robot.rejected`` by reason (the count the fitness records carry).

    A genome of generation g has come through g reproductions, and each adds at most one node and
    two links (add-link: one; add-node: two, the split one leaves), while crossover keeps the
    better parent's genes only: so a genuine offer of generation g holds at most
    :func:`genome_size_bound` genes. Anything larger is a forgery and is refused as
    ``too_large`` before it can slow a generation down.
    """

    #: rejected offers per (sender, generation) after which the rest are refused unread: a
    #: genuine robot sends one offer per generation, so only a flood reaches it
    flood_after = 16

    def __init__(self, robot, roster, generations: int, fitness_bound: float = math.inf):
        self.robot = robot
        self.roster = set(roster)
        self.generations = int(generations)
        self.fitness_bound = float(fitness_bound)
        self.offers: dict[tuple[str, int], tuple[dict, float]] = {}
        self.own: dict[int, tuple[dict, float]] = {}     # what this robot offered, per generation
        self.refused: Counter[tuple[str, int]] = Counter()  # rejects per (sender, generation)

    def screen(self, sender: str, receiver: str, generation: int) -> str | None:
        """
        Screen a message by its head (:func:`peek_offer`), before it costs a deserialisation.

        None: read it (then :meth:`offer`). Otherwise "outcome" (an exchange record, the
        supervisor's), "stale" (an old generation), "duplicate" (an offer is kept already) --
        all skipped -- or a reject reason, counted: "unknown_sender", "bad_generation", "flood"
        (:attr:`flood_after` rejects of this sender and generation already).
        """
        if receiver:
            return "outcome"
        reason = None
        if sender not in self.roster:
            reason = "unknown_sender"
        elif not 0 <= generation < self.generations:
            reason = "bad_generation"
        elif generation < self.robot.generation:
            return "stale"
        elif sender != self.robot.name and (sender, generation) in self.offers:
            return "duplicate"
        elif self.refused[(sender, generation)] >= self.flood_after:
            reason = "flood"
        if reason is not None:
            self.robot.rejected[reason] += 1
        return reason

    def sent(self, generation: int, genome: dict, fitness: float) -> None:
        self.own[int(generation)] = (genome, float(fitness))

    def offer(self, sender: str, generation: int, genome: dict, fitness: float) -> str:
        """
        Screen one received offer; return the verdict.

        "accepted" (kept), "echo" (this robot's own, skipped), "duplicate" (one was kept
        already), "stale" (an old generation) or the reject reason (counted).
        """
        sender, generation, fitness = str(sender), int(generation), float(fitness)
        if sender == self.robot.name and self.own.get(generation) == (genome, fitness):
            return "echo"
        reason = None
        if sender == self.robot.name:      # not what it sent: a forgery
            reason = "own_message"
        elif sender not in self.roster:
            reason = "unknown_sender"
        elif not 0 <= generation < self.generations:
            reason = "bad_generation"
        elif not 0.0 <= fitness <= self.fitness_bound:  # NaN fails too
            reason = "out_of_range"
        else:
            n_in, n_out = self.robot.num_inputs, self.robot.num_outputs
            nodes, connections = genome_size_bound(n_in, n_out, generation)
            try:
                validate_genome_dict(genome, num_inputs=n_in, num_outputs=n_out, sender=sender,
                                     self_id=self.robot.name, fitness=fitness,
                                     max_nodes=nodes, max_connections=connections)
            except GenomeRejected as exc:
                reason = exc.reason
        if reason is not None:
            self.robot.rejected[reason] += 1
            if 0 <= generation < self.generations:
                self.refused[(sender, generation)] += 1
            return reason
        if generation < self.robot.generation:
            return "stale"
        key = (sender, generation)
        if key in self.offers:
            return "duplicate"
        self.offers[key] = (genome, fitness)
        return "accepted"

    def take(self, sender: str, generation: int) -> tuple[dict, float] | None:
        """Return (and remove) the kept offer of ``sender`` for ``generation``; drop older ones."""
        got = self.offers.pop((sender, int(generation)), None)
        if got is not None:
            for key in [k for k in self.offers if k[1] < generation]:
                del self.offers[key]
            for key in [k for k in self.refused if k[1] < generation]:
                del self.refused[key]
        return got


def peek_offer(raw: bytes) -> tuple[str, str, int] | None:
    """
    Return (sender, receiver, generation) of a CDR-serialised ``NeatGenome`` without reading it.

    The message begins with the stamp, the two strings (see
    :func:`~thymio_adapt.adapt.roster.peek_strings`) and the uint32 generation. None when the
    bytes cannot hold them (or a name is longer than any robot's).
    """
    got = peek_strings(raw, 2)
    if got is None or got[1] + 4 > len(raw):
        return None
    (sender, receiver), pos = got
    return sender, receiver, struct.unpack_from("<I" if raw[1] == 1 else ">I", raw, pos)[0]


def genome_size_bound(num_inputs: int, num_outputs: int, generation: int) -> tuple[int, int]:
    """
    Return the most node genes and connection genes a genuine genome of ``generation`` holds.

    The outputs and g hidden nodes, the first ``inputs × outputs`` links and 2g more (see
    :class:`OfferInbox`).
    """
    return num_outputs + generation, num_inputs * num_outputs + 2 * generation


#: bytes a node gene and a connection gene (with its chromosome entry) take at most in a
#: ``NeatGenome`` message (three 8-byte numbers and two strings of at most 64 characters; four
#: 8-byte numbers, a bool, an int64 entry), and room for the rest of the message
NODE_BYTES, CONNECTION_BYTES, MESSAGE_BYTES = 8 * 3 + 2 * (4 + 64 + 4), 8 * 4 + 1 + 8, 4096


def offer_bytes_bound(num_inputs: int, num_outputs: int, generations: int) -> int:
    """
    Return the most bytes a genuine ``NeatGenome`` message of this run can take.

    Its genome is at most the last generation's (:func:`genome_size_bound`); a larger message
    is refused before it is deserialised.
    """
    nodes, connections = genome_size_bound(num_inputs, num_outputs, max(0, generations - 1))
    return MESSAGE_BYTES + nodes * NODE_BYTES + connections * CONNECTION_BYTES


def _genome_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    # every offer and outcome stays with its publisher, so a robot that is behind, or joins late,
    # still gets the offer of the generation it waits for
    return QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)


def experiment_from_node(node):
    """
    Read the run's configuration from parameter ``experiment``.

    That is the resolved experiment YAML file the launcher wrote (seed-001 sections do not all
    map onto typed ROS parameters).
    """
    from thymio_adapt.config import ConfigError, config_from_dict
    from thymio_adapt.config.safe_yaml import YamlError, load_file
    from thymio_adapt.ros.params import declare

    path = str(declare(node, "experiment", "", "the run's resolved experiment YAML file"))
    if not path:
        raise ConfigError("parameter experiment: the run's experiment YAML file is required")
    try:
        data = load_file(path) or {}
    except YamlError as exc:
        raise ConfigError(f"parameter experiment: {exc}") from None
    return config_from_dict(data, source=path)


def make_node_class():
    """Build the node class (lazily: this module's :class:`OfferInbox` imports without rclpy)."""
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message
    from thymio_adapt_msgs.msg import NeatFitnessRecord, NeatGenome

    from thymio_adapt.studies.seed001.exchange import ExchangeRecord
    from thymio_adapt.bags.convert import seconds_to_ns
    from thymio_adapt.studies.seed001.bag import (
        fitness_fields,
        genome_dict_from_msg,
        genome_fields,
    )
    from thymio_adapt.studies.seed001.runner import (
        check_seed001,
        evaluate_in_arena,
        generations,
        make_arena,
        make_robot,
        robot_names,
    )
    from thymio_adapt.ros import topics
    from thymio_adapt.ros.control import RunControl
    from thymio_adapt.ros.params import declare

    def stamp_of(t: float):
        from builtin_interfaces.msg import Time

        ns = seconds_to_ns(t)
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    class R2RNode(Node):

        def __init__(self, **kwargs):
            super().__init__("r2r", **kwargs)
            self.index = int(declare(self, "robot_index", 0,
                                     "index of this robot (keys its random streams)"))
            self.wait_for_start = bool(declare(self, "wait_for_start", True,
                                               "stay idle until the supervisor's start command"))
            self.cfg = cfg = experiment_from_node(self)
            check_seed001(cfg)
            if not 0 <= self.index < cfg.robots:
                from thymio_adapt.config import ConfigError

                raise ConfigError(f"robot_index: {self.index} outside 0..{cfg.robots - 1}")
            self.names = robot_names(cfg)
            self.robot = make_robot(cfg, self.index)
            self.name = self.robot.name
            self.world, self.task = make_arena(cfg, self.index)
            self.inbox = OfferInbox(self.robot, self.names, generations(cfg),
                                    fitness_bound=float(cfg.task.steps))
            self.max_fitness = float(cfg.task.max_fitness)
            self.evaluation = 0
            self.partner: int | None = None
            self.offered_generation = -1
            self.started = not self.wait_for_start
            self.stopped = False
            self.errors = 0
            self.fitness_pub = self.create_publisher(NeatFitnessRecord, topics.FITNESS,
                                                     topics.FITNESS_QOS)
            self.genome_pub = self.create_publisher(NeatGenome, GENOME_TOPIC, _genome_qos())
            self.max_bytes = offer_bytes_bound(self.robot.num_inputs, self.robot.num_outputs,
                                               generations(cfg))
            self.create_subscription(NeatGenome, GENOME_TOPIC, self._on_genome, _genome_qos(),
                                     raw=True)
            self.control = RunControl(self, on_start=self._on_start, on_stop=self._on_stop)
            self._genome_from_msg = genome_dict_from_msg
            self._fields = (fitness_fields, genome_fields)
            self._types = (NeatFitnessRecord, NeatGenome, ExchangeRecord)
            self._warm_up(evaluate_in_arena, make_arena)
            self.get_logger().info(f"{self.name}: r2r ready, {self.robot.generations} "
                                   f"generations of {self.robot.pop_size}")

        def _warm_up(self, evaluate, make) -> None:
            """
            Compile (or load) the closed-loop kernels on a throwaway arena.

            The robot's own arena then never sees a failed call: numba's cache-index save can
            raise ReferenceError after the compiled code is in memory (seen with several robot
            processes after a kernel source change); a second call then just runs.
            """
            world, task = make(self.cfg, self.index)
            for attempt in range(3):
                try:
                    evaluate(world, task, self.robot.next_candidate(), self.robot)
                    return
                except ReferenceError as exc:
                    self.get_logger().warning(f"numba cache not saved ({exc}); compiled code "
                                              "kept in memory")
            raise RuntimeError("the compiled kernels fail to run")

        # -- commands ------------------------------------------------------------------------
        def _on_start(self, _detail) -> None:
            self.started = True

        def _on_stop(self, _detail) -> None:
            self.stopped = True

        # -- received offers ---------------------------------------------------------------------
        def _on_genome(self, raw: bytes) -> None:
            try:
                if len(raw) > self.max_bytes:  # screened before it costs a deserialisation
                    self.robot.rejected["too_large"] += 1
                    self._log_reject("?", f"{len(raw)} bytes > {self.max_bytes}")
                    return
                head = peek_offer(raw)
                if head is None:
                    self.robot.rejected["bad_type"] += 1
                    self._log_reject("?", "not a NeatGenome")
                    return
                verdict = self.inbox.screen(*head)
                if verdict is not None:
                    if verdict not in ("outcome", "stale", "duplicate"):
                        self._log_reject(head[0], verdict)
                    return
                try:
                    msg = deserialize_message(raw, NeatGenome)
                except Exception as exc:
                    self.robot.rejected["bad_type"] += 1
                    self._log_reject("?", f"not a NeatGenome: {type(exc).__name__}")
                    return
                try:
                    d = self._genome_from_msg(msg)
                except (ValueError, TypeError, OverflowError) as exc:
                    self.robot.rejected["bad_type"] += 1
                    self._log_reject(msg.sender, f"unreadable: {exc}")
                    return
                verdict = self.inbox.offer(msg.sender, msg.generation, d, msg.fitness)
                if verdict not in ("accepted", "echo", "duplicate", "stale"):
                    self._log_reject(msg.sender, verdict)
            except Exception as exc:  # never raised through the executor
                self.errors += 1
                self.get_logger().error(f"unexpected error #{self.errors} on a genome: "
                                        f"{type(exc).__name__}: {str(exc)[:300]}",
                                        throttle_duration_sec=2.0)

        def _log_reject(self, sender, reason) -> None:
            self.get_logger().warning(f"rejected genome from {str(sender)[:64]!r}: {reason} "
                                      f"({self.robot.rejected_total} rejected so far)",
                                      throttle_duration_sec=1.0)

        # -- the learner ----------------------------------------------------------------------
        @property
        def done(self) -> bool:
            return self.robot.done

        def work(self) -> bool:
            """
            Do one event of Algorithm 1 (an evaluation, or a step of the exchange).

            Return False when there is nothing to do now (not started, waiting for the
            partner's offer, done).
            """
            r = self.robot
            if not self.started or r.done:
                return False
            if r.phase == r.EVALUATE:
                c = r.next_candidate()
                fitness = evaluate_in_arena(self.world, self.task, c, r)
                rec = r.finish_evaluation(fitness)
                T = self._types[0]
                self.fitness_pub.publish(T(stamp=stamp_of(self.world.time), **self._fields[0](
                    rec, self.evaluation, self.max_fitness, r.rejected_total)))
                self.evaluation += 1
                return True
            g = r.generation
            if self.offered_generation != g:   # Algorithm 1: own best on offer, a partner drawn
                genome, fit = r.offer_dict()
                self.inbox.sent(g, genome, fit)
                offer = self._types[2](g, "", self.name, fit, math.nan, False, genome)
                self._publish_exchange(offer)
                self.offered_generation = g
                self.partner = r.choose_partner()
            if self.partner is not None:
                sender = self.names[self.partner]
                got = self.inbox.take(sender, g)
                if got is None:
                    return False
                ex = r.receive_dict(got[0], got[1], sender)
                self._publish_exchange(ex)
            r.end_generation()
            if r.done:
                self.get_logger().info(f"{self.name}: all {self.evaluation} evaluations done; "
                                       f"{r.accepted_total} genomes adopted, "
                                       f"{r.rejected_total} rejected {dict(r.rejected)}")
            return True

        def _publish_exchange(self, ex) -> None:
            T = self._types[1]
            self.genome_pub.publish(T(stamp=stamp_of(self.world.time), **self._fields[1](ex)))

    return R2RNode


def main(args=None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from thymio_adapt.config import ConfigError
    from thymio_adapt.ros.executors import make_executor
    from thymio_adapt.ros.lifeline import exit_deadline, hold_lifeline

    hold_lifeline()
    rclpy.init(args=args)
    try:
        node = make_node_class()()
    except ConfigError as exc:
        print(f"r2r: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except Exception as exc:  # a clear message, no traceback, no hang
        print(f"r2r: cannot start: {type(exc).__name__}: {str(exc)[:500]}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    executor = make_executor(node)
    code = 0
    try:
        while rclpy.ok() and not node.stopped:
            busy = node.work()
            executor.spin_once(timeout_sec=0.0 if busy else 0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # the learner failed: say why (and where, in the log), exit non-zero
        import traceback

        traceback.print_exc(file=sys.stderr)
        print(f"r2r: {node.name} failed: {type(exc).__name__}: {str(exc)[:500]}", file=sys.stderr)
        code = 1
    finally:
        r = node.robot
        print(f"r2r: {node.name} rejected {r.rejected_total} {dict(sorted(r.rejected.items()))}",
              file=sys.stderr, flush=True)
        exit_deadline(code=code)  # the middleware's teardown can deadlock holding the GIL
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
