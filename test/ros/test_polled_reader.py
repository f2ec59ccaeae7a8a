"""
The polled reader (issue 9, floods).

A bounded take per period, the excess shed by DDS, nothing run by the executor per message,
nothing lost at a swarm's own rate.

Real rclpy nodes over DDS on the session's own domain (loopback only, conftest).
"""

from __future__ import annotations

import time

import pytest
from support.node_waits import PATIENCE, all_acked, matched
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt32

from thymio_adapt.ros.polled_reader import PolledReader

TOPIC = "/test_polled/data"
QOS = QoSProfile(depth=30, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
WRITER_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _executor(node):
    """Return the executor the nodes spin on (rclpy's EventsExecutor) on the node's context."""
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    return executor


def _numbers(raws):
    from rclpy.serialization import deserialize_message

    return [deserialize_message(r, UInt32).data for r in raws]


@pytest.fixture
def pair(ros_context):
    owner = Node("polled_owner", context=ros_context)
    talker = Node("polled_talker", context=ros_context)
    pub = talker.create_publisher(UInt32, TOPIC, WRITER_QOS)
    got: list[bytes] = []
    reader = PolledReader(owner, "polled_owner_swarm", period=3600.0, per_poll=5)
    reader.add(UInt32, TOPIC, QOS, got.append)
    matched(pub, reader.entries[0].sub)  # the reader side matches the writer too
    assert pub.get_subscription_count() == 1
    try:
        yield owner, pub, reader, got
    finally:
        reader.destroy()
        talker.destroy_node()
        owner.destroy_node()


def _wait_taken(reader, got, want, timeout=PATIENCE):
    deadline = time.monotonic() + timeout
    while len(got) < want and time.monotonic() < deadline:
        reader.poll()
        time.sleep(0.02)


def test_a_poll_takes_at_most_its_budget_and_counts_the_saturation(pair):
    _, pub, reader, got = pair
    for k in range(12):
        pub.publish(UInt32(data=k))
    all_acked(pub)  # all delivered into the reader's history, at any machine speed
    assert reader.poll() == 5 and reader.saturated == 1
    assert reader.poll() == 5 and reader.saturated == 2
    assert reader.poll() == 2 and reader.saturated == 2  # the rest, then empty: not saturated
    assert reader.poll() == 0
    assert _numbers(got) == list(range(12)) and reader.taken == 12


def test_a_burst_beyond_the_history_keeps_the_newest_and_drops_the_oldest(pair):
    _, pub, reader, got = pair
    for k in range(100):  # depth 30
        pub.publish(UInt32(data=k))
    all_acked(pub)  # all delivered (the history keeps the newest 30), at any machine speed
    _wait_taken(reader, got, 30)
    assert reader.poll() == 0
    assert _numbers(got) == list(range(70, 100))


def test_the_owners_executor_never_hands_the_polled_messages_to_python(pair):
    """Spinning the owner runs its timer only: messages wait in DDS until a poll takes them."""
    owner, pub, reader, got = pair
    executor = _executor(owner)
    try:
        for k in range(3):
            pub.publish(UInt32(data=k))
        all_acked(pub)  # in the reader's history: a callback could run now
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)  # raises if the reader node's callback ran
        assert got == [] and reader.poll() == 3
    finally:
        executor.shutdown()


def test_the_timer_polls_on_the_owners_executor_and_loses_nothing_at_a_low_rate(ros_context):
    owner = Node("polled_owner2", context=ros_context)
    talker = Node("polled_talker2", context=ros_context)
    pub = talker.create_publisher(UInt32, TOPIC + "2", WRITER_QOS)
    got: list[bytes] = []
    reader = PolledReader(owner, "polled_owner2_swarm", period=0.01, per_poll=20)
    deep = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)  # room for late polls
    reader.add(UInt32, TOPIC + "2", deep, got.append)
    executor = _executor(owner)
    try:
        matched(pub, reader.entries[0].sub)
        for k in range(200):  # 1 kHz, half the budget
            pub.publish(UInt32(data=k))
            executor.spin_once(timeout_sec=0.001)
        deadline = time.monotonic() + PATIENCE
        while len(got) < 200 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        assert _numbers(got) == list(range(200))
    finally:
        executor.shutdown()
        reader.destroy()
        talker.destroy_node()
        owner.destroy_node()


def test_a_bad_budget_is_refused(ros_context):
    owner = Node("polled_owner3", context=ros_context)
    try:
        with pytest.raises(ValueError, match="per_poll"):
            PolledReader(owner, "x", per_poll=0)
        with pytest.raises(ValueError, match="period"):
            PolledReader(owner, "x", period=0.0)
    finally:
        owner.destroy_node()
