"""
The seed-002 ``dles`` ROS node: every evaluation's record reaches an outside rclpy subscriber.

The node runs in a process of its own (``python -m thymio_adapt.studies.seed002.node``) on a ROS
domain of its own, discovery on this host only; the subscriber is a plain rclpy node of an outside
tool.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("thymio_adapt_msgs.msg")
if not hasattr(msgs, "DlesEvaluation"):
    pytest.skip(
        "thymio_adapt_msgs without the DLES messages: rebuild it (tools/build_msgs.sh)",
        allow_module_level=True,
    )

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from thymio_adapt.studies.seed002.load import read_dles_run  # noqa: E402
from thymio_adapt.studies.seed002.bag import find_dles_bags  # noqa: E402

BUDGET = {
    "outer_population": 3,
    "outer_generations": 2,
    "inner_population": 2,
    "inner_generations": 2,
}
N_EVALUATIONS = 3 * 2 * (2 * 2 + 1)


@pytest.mark.slow
def test_every_evaluation_is_published_to_an_outside_subscriber(tmp_path, ros_domain):
    cfg = tmp_path / "node.yaml"
    cfg.write_text(
        yaml.safe_dump(
            {
                "name": "node_test",
                "seed": 3,
                "repetitions": 1,
                "dles": {
                    "variant": "lamarckian",
                    "arena": "escape_room",
                    "budget": BUDGET,
                    "physics": {"evaluation_time": 3.0},
                },
            }
        )
    )
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = rclpy.create_node("outside_tool", context=context)
    qos = QoSProfile(
        depth=1000,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
    )
    evals, bests = [], []
    node.create_subscription(msgs.DlesEvaluation, "/dles/evaluation", evals.append, qos)
    node.create_subscription(msgs.DlesGenerationBest, "/dles/generation_best", bests.append, qos)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()
    spinner = threading.Thread(
        target=lambda: [executor.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
        daemon=True,
    )
    spinner.start()
    env = dict(
        os.environ, ROS_DOMAIN_ID=str(ros_domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    out = tmp_path / "runs"
    try:
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "thymio_adapt.studies.seed002.node",
                str(cfg),
                "--out",
                str(out),
                "--linger",
                "20",
                "--wait-for-subscribers",
                "1",
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert proc.returncode == 0, proc.stderr
        deadline = time.monotonic() + 20
        while (len(evals) < N_EVALUATIONS or len(bests) < 2) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        stop.set()
        spinner.join(timeout=5)
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert len(evals) == N_EVALUATIONS and len(bests) == 2
    run = read_dles_run(find_dles_bags(out)[0])
    # what the tool received is what the bag holds, record for record
    got = sorted(evals, key=lambda m: m.sequence)
    assert [
        (m.outer_generation, m.individual, m.inner_generation, m.fitness, tuple(m.descriptor))
        for m in got
    ] == [
        (
            e.outer_generation,
            e.individual,
            -1 if e.inner_generation is None else e.inner_generation,
            e.fitness,
            e.descriptor,
        )
        for e in run.evaluations
    ]
    assert {m.experiment for m in got} == {"node_test"} and {m.variant for m in got} == {
        "lamarckian"
    }
    assert [b.fitness for b in sorted(bests, key=lambda m: m.sequence)] == [
        b.fitness for b in run.bests
    ]
    assert yaml.safe_load(bests[-1].genome_json) == run.bests[-1].genome


def test_bad_config_exits_2_naming_the_field(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "thymio_adapt.studies.seed002.node",
            "seed002_escape_room_lamarckian",
            "--set",
            "dles.variant=darwin",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "dles.variant" in proc.stderr and "Traceback" not in proc.stderr
