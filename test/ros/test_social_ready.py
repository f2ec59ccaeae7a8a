"""
The start gate: a social node says ``social/ready`` only once every robot reads its broadcasts.

A real social node of a 2-robot run, in a ROS domain of its own; the other robot's readers and
the engine's are real subscriptions of other nodes, added one at a time.
"""

import time

import pytest

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("thymio_adapt_msgs.msg")

from conftest import new_domain  # noqa: E402
from support.node_waits import PATIENCE  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402

from thymio_adapt.ros import topics  # noqa: E402


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=new_domain())
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


def _spin(executor, seconds: float, until=lambda: False) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
        if until():
            return True
    return until()


def test_ready_only_once_the_other_robot_and_the_engine_read_what_this_robot_sends(context):
    from thymio_adapt.ros.social_node import SocialNode

    social = SocialNode(
        context=context, namespace="/thymio_0", parameter_overrides=[Parameter("robots", value=2)]
    )
    watcher = rclpy.create_node("watcher", context=context)
    said = []
    watcher.create_subscription(
        Bool, "/thymio_0/social/ready", lambda m: said.append(m.data), topics.LATCHED_QOS
    )
    executor = SingleThreadedExecutor(context=context)
    for n in (social, watcher):
        executor.add_node(n)
    nodes = []
    try:
        assert not _spin(executor, 1.5, lambda: said)  # nobody else reads: not ready
        missing = social.missing_readers()
        assert "/thymio_1: /swarm/genome" in missing and "/thymio_1: /swarm/memome" in missing
        assert any(m.startswith("engine:") for m in missing)

        other = rclpy.create_node("social", namespace="/thymio_1", context=context)
        nodes.append(other)
        for cls, topic in ((msgs.Genome, topics.GENOME), (msgs.Memome, topics.MEMOME)):
            other.create_subscription(cls, topic, lambda _m: None, topics.SWARM_READER_QOS)

        def only_the_engine_missing() -> bool:
            return all(m.startswith("engine:") for m in social.missing_readers())

        # not after a time: once the other robot's readers are matched (any machine speed) ...
        assert _spin(executor, PATIENCE, lambda: said or only_the_engine_missing())
        assert not said, "ready before the engine reads"
        assert not _spin(executor, 1.0, lambda: said)  # ... the engine does not read yet
        assert only_the_engine_missing()

        engine = rclpy.create_node("engine", namespace="/thymio_0", context=context)
        nodes.append(engine)
        for cls, topic in (
            (msgs.Genome, topics.INBOX_GENOME),
            (msgs.Memome, topics.INBOX_MEMOME),
            (msgs.SocialProgress, topics.SOCIAL_PROGRESS),
        ):
            engine.create_subscription(cls, topic, lambda _m: None, topics.RECORD_QOS)
        assert _spin(executor, PATIENCE, lambda: said)
        assert said == [True] and social.missing_readers() == []
    finally:
        executor.shutdown()
        for n in (*nodes, watcher, social):
            n.destroy_node()


def test_composed_with_its_engine_it_waits_only_for_the_swarm(context):
    from thymio_adapt.ros.social_node import SocialNode

    social = SocialNode(
        context=context, namespace="/thymio_0", parameter_overrides=[Parameter("robots", value=2)]
    )
    social.attach_engine(lambda _record: None)
    other = rclpy.create_node("social", namespace="/thymio_1", context=context)
    try:
        assert [m for m in social.missing_readers() if m.startswith("engine:")] == []
        for cls, topic in ((msgs.Genome, topics.GENOME), (msgs.Memome, topics.MEMOME)):
            other.create_subscription(cls, topic, lambda _m: None, topics.SWARM_READER_QOS)
        deadline = time.monotonic() + PATIENCE
        while social.missing_readers() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert social.missing_readers() == []
    finally:
        other.destroy_node()
        social.destroy_node()
