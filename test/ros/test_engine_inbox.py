"""
An engine in a process of its own (``--process-per-node``) checks its social inbox again.

``social/inbox/*`` is an ordinary topic any node of the domain can write to. A real engine node,
a real publisher in another node, real DDS: a NaN, an infinite or an out-of-range memome, a
genome of the wrong size and a replayed counter are refused and counted, never enter the inbox
and never count as delivered; a valid one after them is taken in. Before, a NaN memome there
ended every robot at its next boundary ("fitness must be finite").
"""

import dataclasses

import pytest
from support.node_waits import wait_for

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("thymio_adapt_msgs.msg")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from thymio_adapt.records import N_SENSORS, N_WEIGHTS, GenomeBroadcast, MemomeBroadcast  # noqa
from thymio_adapt.ros import topics  # noqa: E402
from thymio_adapt.ros.convert import to_ros  # noqa: E402

GOOD = MemomeBroadcast("thymio_1", 0, 3, (True,) * N_SENSORS, (0.25,) * N_WEIGHTS, 10.0, 0.5)
HOSTILE = [
    dataclasses.replace(GOOD, fitness=float("nan")),
    dataclasses.replace(GOOD, fitness=float("inf")),
    dataclasses.replace(GOOD, fitness=1e300),
    dataclasses.replace(GOOD, weights=(float("nan"),) * N_WEIGHTS),
    dataclasses.replace(GOOD, weights=(0.25,) * (N_WEIGHTS + 3)),
    dataclasses.replace(GOOD, sender="intruder"),
]


@pytest.fixture
def engine(ros_context):
    from thymio_adapt.ros.engine_node import EngineNode

    node = EngineNode(context=ros_context, namespace="/thymio_0")
    other = rclpy.create_node("intruder", context=ros_context)
    memome_pub = other.create_publisher(msgs.Memome, "/thymio_0/" + topics.INBOX_MEMOME,
                                        topics.RECORD_QOS)
    genome_pub = other.create_publisher(msgs.Genome, "/thymio_0/" + topics.INBOX_GENOME,
                                        topics.RECORD_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(other)
    wait_for(lambda: memome_pub.get_subscription_count() >= 1
             and genome_pub.get_subscription_count() >= 1, what="the engine reads its inbox")
    try:
        yield node, memome_pub, genome_pub, executor
    finally:
        executor.shutdown()
        other.destroy_node()
        node.destroy_node()


def _spin_until(executor, condition):
    wait_for(lambda: executor.spin_once(timeout_sec=0.02) or condition(), what="the inbox")


def test_hostile_broadcasts_on_the_inbox_are_refused_counted_and_not_delivered(engine):
    node, memome_pub, genome_pub, executor = engine
    for rec in HOSTILE:
        memome_pub.publish(to_ros(rec))
    bad_genome = GenomeBroadcast("thymio_1", 0, 2, (True,) * (N_SENSORS - 1), 10.0, 0.5)
    genome_pub.publish(to_ros(bad_genome))
    total = len(HOSTILE) + 1
    _spin_until(executor, lambda: node.inbox_filter.rejected_total >= total)
    assert node.inbox_filter.rejected_total == total
    assert node.agent.inbox == [] and node.inbox_received == 0
    memome_pub.publish(to_ros(GOOD))
    _spin_until(executor, lambda: node.inbox_received == 1)
    assert node.agent.inbox == [GOOD]
    memome_pub.publish(to_ros(GOOD))  # the same counter again: a replay
    _spin_until(executor, lambda: node.inbox_filter.rejected_total == total + 1)
    assert node.agent.inbox == [GOOD] and node.inbox_received == 1
    assert any("counter" in reason for reason in node.inbox_filter.rejected)
