"""
``dles`` node (seed 002): runs one DLES repetition and publishes every record as it is made.

    ros2 run thymio_adapt dles seed002_escape_amphitheatre_lamarckian --rep 0 --workers 2 --out
    runs/x

A thin adapter over :func:`~thymio_adapt.studies.seed002.runner.run_dles_experiment` (same bag,
same resume: rerunning the same command continues an interrupted run). Topics:

- ``/dles/evaluation`` (``thymio_adapt_msgs/msg/DlesEvaluation``): every evaluation's record;
- ``/dles/generation_best`` (``DlesGenerationBest``): the end of each outer generation;
- ``/experiment/config`` (``std_msgs/String``): the experiment YAML.

All reliable and transient-local with a depth of the whole run, so a tool that subscribes late
(with TRANSIENT_LOCAL durability) still gets every record so far; records resumed from an
interrupted run are published too. After the run the node stays up ``--linger`` seconds for
late subscribers (negative: until Ctrl-C). ``--wait-for-subscribers N`` holds the run until N
subscribers have matched ``/dles/evaluation`` and ends the linger as soon as every subscriber has
acknowledged every record (what a tool that must not miss the start asks for). Message stamps
are wall (ROS clock) time; ``sequence`` orders the records. The settings are also declared as
read-only parameters (``config``, ``seed``, ``workers``, ``bag``).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import ParameterDescriptor
from std_msgs.msg import String
from thymio_adapt_msgs.msg import DlesEvaluation, DlesGenerationBest

from thymio_adapt.studies.seed002.evolution import DlesEvaluation as EvaluationRecord
from thymio_adapt.studies.seed002.bag import (
    BEST_TOPIC,
    EVALUATION_TOPIC,
    best_fields,
    evaluation_fields,
)
from thymio_adapt.bags.bagio import BagReadError
from thymio_adapt.config import ConfigError
from thymio_adapt.ros.lifeline import exit_deadline
from thymio_adapt.names import CONFIG


def history_qos(depth: int) -> QoSProfile:
    """Reliable, transient local, keep the last ``depth`` (the whole run's records)."""
    return QoSProfile(
        depth=max(1, min(int(depth), 2_000_000)),
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
    )


class DlesNode(Node):

    def __init__(self, spec, workers: int, **kwargs):
        super().__init__("dles", **kwargs)
        exp = spec.experiment
        for name, value, text in (
            ("config", exp.name, "experiment name"),
            ("seed", exp.seed, "seed of this repetition"),
            ("workers", workers, "evaluation worker processes"),
            ("bag", str(spec.bag), "bag path"),
        ):
            self.declare_parameter(
                name, value, ParameterDescriptor(read_only=True, description=text)
            )
        self.spec, self.workers = spec, workers
        d = exp.dles
        n_records = spec.evaluations + d.budget.outer_generations
        self.eval_pub = self.create_publisher(
            DlesEvaluation, EVALUATION_TOPIC, history_qos(n_records)
        )
        self.best_pub = self.create_publisher(
            DlesGenerationBest, BEST_TOPIC, history_qos(d.budget.outer_generations)
        )
        self.config_pub = self.create_publisher(String, CONFIG, history_qos(1))
        self.config_pub.publish(String(data=exp.to_yaml()))
        self.published = 0

    def publish_record(self, rec, sequence: int) -> None:
        stamp = self.get_clock().now().to_msg()
        name = self.spec.experiment.name
        if isinstance(rec, EvaluationRecord):
            self.eval_pub.publish(
                DlesEvaluation(stamp=stamp, **evaluation_fields(rec, name, sequence))
            )
        else:
            self.best_pub.publish(
                DlesGenerationBest(stamp=stamp, **best_fields(rec, name, sequence))
            )
        self.published += 1

    def wait_subscribers(self, n: int, timeout: float = 120.0) -> bool:
        end = time.monotonic() + timeout
        while self.eval_pub.get_subscription_count() < n:
            if time.monotonic() > end:
                return False
            time.sleep(0.02)
        return True

    def wait_acked(self, timeout: float) -> bool:
        end = Duration(seconds=max(timeout, 0.0))
        return all(
            p.wait_for_all_acked(end) for p in (self.eval_pub, self.best_pub, self.config_pub)
        )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="dles", description="seed 002: one DLES run, every record published"
    )
    p.add_argument("config", help="seed-002 experiment YAML or shipped name (one experiment)")
    p.add_argument("--rep", type=int, default=0, help="repetition r (seed + r; default 0)")
    p.add_argument(
        "--workers", type=int, default=1, help="evaluation worker processes (default 1)"
    )
    p.add_argument("--out", type=Path, help="output directory (default: runs/<name>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument(
        "--fresh", action="store_true", help="start anew instead of continuing an unfinished run"
    )
    p.add_argument(
        "--linger",
        type=float,
        default=5.0,
        help="seconds to stay up after the run for late "
        "subscribers (negative: until Ctrl-C; default 5)",
    )
    p.add_argument(
        "--wait-for-subscribers",
        type=int,
        default=0,
        metavar="N",
        help="start only when N subscribers matched /dles/evaluation; then leave as soon as all "
        "acknowledged every record (default 0: do not wait)",
    )
    p.add_argument(
        "--evaluator", help=argparse.SUPPRESS
    )  # tests: module:Class of a stand-in evaluator
    return p


def _spec(args):
    from thymio_adapt.studies.seed002.runner import dles_repetitions, expand_dles

    _, exps = expand_dles([args.config], args.overrides)
    if len(exps) != 1:
        raise ConfigError(f"dles runs one experiment; {args.config} holds {len(exps)}")
    if args.rep < 0:
        raise ConfigError(f"--rep: must be >= 0, got {args.rep}")
    if args.workers < 1:
        raise ConfigError(f"--workers: must be at least 1, got {args.workers}")
    exp = exps[0]
    out = args.out or Path("runs") / exp.name
    return dles_repetitions(exp, out, args.rep + 1)[args.rep]


def main(argv: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    from thymio_adapt.studies.seed002.runner import run_dles_experiment

    argv = sys.argv if argv is None else ["dles", *argv]
    args = build_parser().parse_args(remove_ros_args(argv)[1:])
    try:
        spec = _spec(args)
        _check_bag(spec.bag, args.fresh)
    except ConfigError as exc:
        print(f"dles: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=argv)
    node = DlesNode(spec, args.workers)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()
    thread = threading.Thread(target=_spin, args=(executor, stop), daemon=True)
    thread.start()
    log = node.get_logger()
    code = 0
    try:
        if args.wait_for_subscribers > 0:
            log.info(
                f"waiting for {args.wait_for_subscribers} subscriber(s) of {EVALUATION_TOPIC}"
            )
            if not node.wait_subscribers(args.wait_for_subscribers):
                log.warning("subscribers did not show up within 120 s; running anyway")
        log.info(
            f"{spec.experiment.name} seed {spec.experiment.seed}: {spec.evaluations} evaluations "
            f"-> {spec.bag}"
        )
        res = run_dles_experiment(
            spec,
            args.workers,
            on_record=node.publish_record,
            fresh=args.fresh,
            evaluator=args.evaluator,
        )
        if res.status == "exists":
            log.info(f"{spec.bag} is already complete; publishing its records")
            _republish(node, spec.bag)
        log.info(f"run {res.status}: {node.published} records published; bag {res.bag}")
        if args.linger < 0:
            while rclpy.ok(context=node.context):
                time.sleep(0.2)
        elif args.wait_for_subscribers > 0:
            if not node.wait_acked(args.linger):
                log.warning(
                    "not every subscriber acknowledged every record before --linger ran out"
                )
        else:
            time.sleep(args.linger)
    except KeyboardInterrupt:
        log.info("interrupted: the run continues from its last finished generation when restarted")
        code = 130
    except (ConfigError, BagReadError) as exc:
        print(f"dles: {exc}", file=sys.stderr)
        code = 2
    except ExternalShutdownException:
        pass
    finally:
        stop.set()
        thread.join(timeout=5.0)
        executor.shutdown(timeout_sec=1.0)
        exit_deadline(code=code)  # the middleware's teardown can deadlock holding the GIL
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def _check_bag(bag: Path, fresh: bool) -> None:
    """Refuse an existing bag that cannot be read: it is broken, not another configuration."""
    from thymio_adapt.studies.seed002.bag import bag_config_yaml

    if bag.exists() and not fresh and bag_config_yaml(bag) is None:
        raise ConfigError(
            f"{bag}: a bag that cannot be read is there (broken or truncated?); delete it, or "
            "rerun with --fresh to replace it"
        )


def _spin(executor, stop: threading.Event) -> None:
    """Serve the node (parameter services) until ``stop``; the main thread runs the evolution."""
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass


def _republish(node: DlesNode, bag: Path) -> None:
    """
    Publish a finished run's records again.

    In their original order (the sequence numbers of the bag: each generation's evaluations, then
    its best).
    """
    from thymio_adapt.studies.seed002.load import read_dles_run

    run = read_dles_run(bag)
    seq = 0
    for b in run.bests:
        for e in (e for e in run.evaluations if e.outer_generation == b.outer_generation):
            node.publish_record(e, seq)
            seq += 1
        node.publish_record(b, seq)
        seq += 1


if __name__ == "__main__":
    sys.exit(main())
