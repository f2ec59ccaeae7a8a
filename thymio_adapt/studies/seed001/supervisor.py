"""
Seed-001 supervisor node: starts a robot-to-robot NEAT run, records its bag, ends it.

- Publishes the roster (``/experiment/roster``, latched) and, once every robot's ``r2r`` node is
  in the graph (and ``start_delay`` s later), the start command with the run's id.
- Records, into the bag :func:`.bag.read_neat_run` (and so ``thymio-adapt
  analyze``) reads -- the batch runner's layout: ``/experiment/config``, ``/experiment/seed001``
  (the run's facts and neat-python INI), every ``/<robot>/fitness`` (``NeatFitnessRecord``) and
  the exchange outcomes of ``/swarm/neat_genome`` (``NeatGenome`` with a receiver; the offers,
  receiver "", are the robots' traffic, not records). Only messages of the run's robots whose
  ``robot`` / ``receiver`` field names the topic's robot / a robot of the run are written; the
  others are counted.
- The run ends when every robot has published all its evaluations and (with k > 1) one outcome
  per generation; a robot's node leaving the graph for ``lost_after`` s before that, or the
  ``deadline``, ends it as failed.
- A writer of the run's topics other than the entitled node (:func:`entitled_writers`) taints
  the run (:mod:`thymio_adapt.ros.writer_audit`): logged, in the ``RESULT`` line and the bag.

stdout, under the swarm launcher: ``PROGRESS <done> <total>`` lines and a final ``RESULT
ok|failed <reason>`` line (what the launcher reads); elsewhere the progress, throttled, and the
verdict go to the log (:mod:`thymio_adapt.ros.protocol`). Exit code 0 (finished), 3 (failed), 130
(interrupted).

May import rclpy, the messages and this package.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from thymio_adapt_msgs.msg import NeatFitnessRecord, NeatGenome

from thymio_adapt.adapt.roster import (ROSTER_TOPIC, Roster, control_message, new_run_id,
                                       public_roster)
from thymio_adapt.studies.seed001.bag import FITNESS_TYPE, GENOME_TOPIC, GENOME_TYPE, NeatBagWriter
from thymio_adapt.ros import topics
from thymio_adapt.ros.params import declare
from thymio_adapt.ros.protocol import ProgressReport
from thymio_adapt.studies.seed001.node import _genome_qos, experiment_from_node
from thymio_adapt.ros.supervisor_base import run_supervisor, SupervisorBase
from thymio_adapt.ros.writer_audit import WriterAudit


def run_meta(cfg) -> dict:
    """Return the ``/experiment/seed001`` facts of a run (what the batch runner writes)."""
    from thymio_adapt.adapt.neat.params import config_text, robot_population_size
    from thymio_adapt.studies.seed001.runner import (
        N_OUTPUTS,
        generations,
        robot_names,
        total_evaluations,
    )

    pop = robot_population_size(cfg.learning, cfg.robots)
    return {
        "robots": cfg.robots,
        "generations": generations(cfg),
        "population_per_robot": pop,
        "total_evaluations": total_evaluations(cfg),
        "robot_names": robot_names(cfg),
        "neat_ini": config_text(cfg.learning, cfg.task.n_inputs, N_OUTPUTS, pop),
        "source": "ros_graph",
    }


def entitled_writers(robots) -> dict[str, frozenset[str]]:
    """Return topic -> nodes entitled to write it: each robot's r2r node, and the supervisor."""
    r2r = frozenset(f"/{r}/r2r" for r in robots)
    out = {GENOME_TOPIC: r2r, topics.START: frozenset({"/supervisor"}),
           topics.STOP: frozenset({"/supervisor"}), ROSTER_TOPIC: frozenset({"/supervisor"})}
    out.update({topics.robot_topic(r, topics.FITNESS): frozenset({f"/{r}/r2r"}) for r in robots})
    return out


class R2RSupervisor(SupervisorBase):

    def __init__(self, **kwargs):
        super().__init__("supervisor", **kwargs)
        self.bag_path = Path(declare(self, "bag", "swarm_bag",
                                     "directory of the bag to record (must not exist)"))
        self.lost_after = float(declare(self, "lost_after", 3.0, "wall seconds a robot's r2r node "
                                        "may be missing from the graph before the run fails"))
        self.start_timeout = float(declare(self, "start_timeout", 120.0,
                                           "wall seconds to wait for every robot"))
        self.start_delay = float(declare(self, "start_delay", 0.0, "wall seconds between every "
                                         "robot being present and the start command"))
        self.deadline = float(declare(self, "deadline", 0.0,
                                      "wall seconds after which the run fails (0: none)"))
        self.flush_period = float(declare(self, "flush_period", 1.0,
                                          "wall seconds between bag flushes"))
        run_id = str(declare(self, "run_id", "",
                             "the run's id (token on start/stop; empty: a new one)"))
        self.cfg = cfg = experiment_from_node(self)
        from thymio_adapt.studies.seed001.runner import check_seed001, generations, robot_names

        check_seed001(cfg)
        self.run_id = run_id or new_run_id()
        self.robots = robot_names(cfg)
        meta = run_meta(cfg)
        self.per_robot = meta["total_evaluations"] // cfg.robots
        self.outcomes_per_robot = generations(cfg) if cfg.robots > 1 else 0
        self.total = meta["total_evaluations"]
        self.progress = ProgressReport(self.get_logger(), self.total)
        one_run = cfg.model_copy(update={"repetitions": 1}).to_yaml()   # the bag re-runs alone
        self.writer = NeatBagWriter(self.bag_path, one_run, meta)
        self.writer.__enter__()
        self.counts = dict.fromkeys(self.robots, 0)
        self.outcomes = dict.fromkeys(self.robots, 0)
        self.refused = 0
        self.errors = 0
        self.failure: str | None = None
        self.finished = False
        self.started = False
        self.present_at: float | None = None
        self.missing_since: dict[str, float] = {}
        self.created = self.last_flush = time.monotonic()
        self.start_pub = self.create_publisher(String, topics.START, topics.LATCHED_QOS)
        self.stop_pub = self.create_publisher(String, topics.STOP, topics.LATCHED_QOS)
        roster = Roster(tuple(self.robots), int(self.per_robot), float(cfg.task.max_fitness),
                        self.run_id, cfg.name, int(cfg.seed))
        self.roster_pub = self.create_publisher(String, ROSTER_TOPIC, topics.LATCHED_QOS)
        self.roster_pub.publish(String(data=public_roster(roster, given=bool(run_id))))
        for r in self.robots:
            topic = topics.robot_topic(r, topics.FITNESS)
            self.create_subscription(NeatFitnessRecord, topic, lambda b, r=r, t=topic: self._guard(
                self._on_fitness, r, t, b), topics.FITNESS_QOS, raw=True)
        self.create_subscription(NeatGenome, GENOME_TOPIC,
                                 lambda b: self._guard(self._on_genome, b), _genome_qos(),
                                 raw=True)
        self.audit = WriterAudit(entitled_writers(self.robots))
        self.create_timer(0.1, lambda: self._guard(self._check), clock=topics.wall_clock())
        self.get_logger().info(f"recording to {self.bag_path}; waiting for {len(self.robots)} "
                               "r2r nodes")

    def _refuse(self, what: str) -> None:
        self.refused += 1
        self.get_logger().warning(f"not recorded: {what[:300]}", throttle_duration_sec=1.0)

    def _write(self, topic: str, msgtype: str, raw: bytes, stamp) -> bool:
        try:
            t_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
            self.writer.recorder.write_raw(topic, msgtype, raw, t_ns)
        except OSError as exc:
            self.fail(f"cannot write the bag {self.bag_path} ({exc.strerror or exc})")
            return False
        if time.monotonic() - self.last_flush >= self.flush_period:
            self.flush()
        return not self.finished

    def _on_fitness(self, robot: str, topic: str, raw: bytes) -> None:
        if self.finished:
            return
        msg = deserialize_message(raw, NeatFitnessRecord)
        if msg.robot != robot or msg.evaluation != self.counts[robot]:
            self._refuse(f"{topic}: robot {msg.robot[:64]!r}, evaluation {msg.evaluation} "
                         f"(expected {robot!r}, {self.counts[robot]})")
            return
        if self._write(topic, FITNESS_TYPE, raw, msg.stamp):
            self.counts[robot] += 1
            self.progress(sum(self.counts.values()))

    def _on_genome(self, raw: bytes) -> None:
        if self.finished:
            return
        msg = deserialize_message(raw, NeatGenome)
        if not msg.receiver:        # an offer: traffic between robots
            return
        if (msg.receiver not in self.counts or msg.sender not in self.counts
                or msg.sender == msg.receiver):
            self._refuse(f"exchange {msg.sender[:64]!r} -> {msg.receiver[:64]!r}: "
                         "not robots of this run")
            return
        if self._write(GENOME_TOPIC, GENOME_TYPE, raw, msg.stamp):
            self.outcomes[msg.receiver] += 1

    def flush(self) -> None:
        self.last_flush = time.monotonic()
        try:
            self.writer.recorder.flush()
        except OSError as exc:
            self.fail(f"cannot write the bag {self.bag_path} ({exc.strerror or exc})")

    def _check(self) -> None:
        if self.finished:
            return
        self._audit_writers()
        now = time.monotonic()
        if now - self.last_flush >= self.flush_period:
            self.flush()
        if self.deadline > 0 and now - self.created > self.deadline:
            self.fail(f"deadline of {self.deadline:g} s reached")
            return
        present = {ns.strip("/") for name, ns in self.get_node_names_and_namespaces()
                   if name == "r2r"}
        if not self.started:
            if all(r in present for r in self.robots):
                self.present_at = self.present_at or now
                if now - self.present_at >= self.start_delay:
                    self.started = True
                    self.start_pub.publish(String(data=control_message("start", self.run_id)))
                    self.get_logger().info("all robots present: start")
            elif now - self.created > self.start_timeout:
                self.fail(f"the robots did not all appear within {self.start_timeout:g} s")
            return
        if all(self.counts[r] >= self.per_robot and self.outcomes[r] >= self.outcomes_per_robot
               for r in self.robots):
            self.finish()
            return
        for r in self.robots:
            if r in present:
                self.missing_since.pop(r, None)
            elif now - self.missing_since.setdefault(r, now) > self.lost_after:
                self.fail(f"{r}'s r2r node left the graph after {self.counts[r]} of "
                          f"{self.per_robot} evaluations")
                return

    def _bag_recorder(self):
        return self.writer.recorder

    def _close_bag(self) -> None:
        try:
            self.writer.__exit__(None, None, None)
        except OSError as exc:
            self.writer.recorder.abort()
            self.failure = self.failure or (f"cannot finish the bag {self.bag_path} "
                                            f"({exc.strerror or exc})")

    def _summary(self) -> str:
        return (f"experiment over: {sum(self.counts.values())} evaluations and "
                f"{sum(self.outcomes.values())} exchanges recorded, "
                f"{self.refused} refused; bag {self.bag_path}")


def main(args=None) -> int:
    return run_supervisor(R2RSupervisor, args)


if __name__ == "__main__":
    sys.exit(main())
