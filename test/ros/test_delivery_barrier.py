"""
The delivery barrier of a simulated robot process (``EngineNode.attach_social``).

A real engine node and social node composed in one context, as the robot process composes them,
with the swarm's sent count of the tick set by hand; the swarm traffic is real DDS from another
node.
"""

import dataclasses
import threading
import time
from types import SimpleNamespace

import pytest
from support.node_waits import PATIENCE, wait_for

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("thymio_adapt_msgs.msg")

from rclpy.parameter import Parameter  # noqa: E402

from thymio_adapt.adapt.engine import Outcome  # noqa: E402
from thymio_adapt.records import N_SENSORS, N_WEIGHTS, MemomeBroadcast  # noqa: E402
from thymio_adapt.ros import topics  # noqa: E402
from thymio_adapt.ros.convert import to_ros  # noqa: E402

TIMEOUT = 0.5  # the give-up test's delivery_timeout
#: the others': a delivery takes longer on a loaded machine, and a barrier that gives up early
#: would make the test fail for the machine's speed, not for the barrier
PATIENT = PATIENCE


def memome(sender: str, evaluation: int = 0) -> MemomeBroadcast:
    return MemomeBroadcast(
        sender, 0, evaluation, (True,) * N_SENSORS, (0.25,) * N_WEIGHTS, 10.0, stamp=0.5
    )


@pytest.fixture
def robot(ros_context):
    from thymio_adapt.ros.engine_node import EngineNode
    from thymio_adapt.ros.social_node import SocialNode

    engine = EngineNode(
        context=ros_context,
        namespace="/thymio_0",
        parameter_overrides=[Parameter("delivery_timeout", value=PATIENT)],
    )
    social = SocialNode(context=ros_context, namespace="/thymio_0")
    engine.attach_social(social)
    other = rclpy.create_node("sender", namespace="/thymio_1", context=ros_context)
    pub = other.create_publisher(msgs.Memome, topics.MEMOME, topics.RECORD_QOS)
    wait_for(lambda: pub.get_subscription_count() >= 1, what="the social node reads the swarm")
    try:
        yield SimpleNamespace(engine=engine, social=social, pub=pub)
    finally:
        for node in (other, social, engine):
            node.destroy_node()


def _take_in_with_a_late_broadcast(robot, late) -> list[float]:
    """
    Run the boundary's barrier with ``late`` sent once it waits; return when it was sent.

    Not after a time: once the barrier reads the swarm a second time. The arena's count says
    thymio_1 sent one broadcast before this tick.
    """
    drains, sent = [], []
    drain = robot.social.drain

    def counted_drain():
        drains.append(time.monotonic())
        return drain()

    robot.social.drain = counted_drain

    def send_once_waiting():
        wait_for(lambda: len(drains) >= 2, what="the barrier waiting")
        sent.append(time.monotonic())
        robot.pub.publish(to_ros(late))

    sender = threading.Thread(target=send_once_waiting, daemon=True)
    robot.engine._swarm_count = 1
    sender.start()
    try:
        robot.engine.agent.before_take_in()
    finally:
        sender.join(PATIENCE)
    return sent


@pytest.mark.moment
def test_the_boundary_waits_for_a_broadcast_the_arena_counted_but_dds_has_not_delivered(robot):
    late = memome("thymio_1")
    sent = _take_in_with_a_late_broadcast(robot, late)
    done = time.monotonic()
    assert sent, "the barrier never waited"
    assert robot.engine.agent.inbox == [late]  # in, before the take-in
    assert done > sent[0]  # waited for it ...
    assert robot.engine.lost_broadcasts == 0  # ... and ended on its delivery, not on a time-out
    assert done - sent[0] < PATIENT


def test_a_broadcast_never_delivered_is_waited_for_once_then_taken_as_lost(robot, ros_context):
    from std_msgs.msg import UInt32

    reports = []  # what the supervisor hears: the loss, latched
    watcher = rclpy.create_node("watcher", context=ros_context)
    watcher.create_subscription(
        UInt32, "/thymio_0/" + topics.LOST_BROADCASTS, reports.append, topics.LATCHED_QOS
    )
    robot.engine.delivery_timeout = TIMEOUT  # nothing comes: the time-out is what is tested
    robot.engine._swarm_count = 1
    start = time.monotonic()
    robot.engine.agent.before_take_in()
    assert TIMEOUT <= time.monotonic() - start < TIMEOUT + 0.5
    assert robot.engine.lost_broadcasts == 1 and robot.engine.agent.inbox == []
    start = time.monotonic()
    robot.engine.agent.before_take_in()  # the same count: no second wait
    # a second wait would last the whole time-out (nothing can come) and count another loss
    assert robot.engine.lost_broadcasts == 1
    assert time.monotonic() - start < TIMEOUT
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(watcher)
    try:
        end = time.monotonic() + PATIENCE
        while not reports and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert [m.data for m in reports] == [1]
    finally:
        executor.shutdown()
        watcher.destroy_node()


@pytest.mark.moment
def test_a_rejected_message_does_not_stand_in_for_a_genuine_one_not_yet_delivered(robot):
    """
    Junk cannot end the wait early: it is refused and counted, and the barrier still waits.

    With every message read counted as heard, the intruder's made the count and the boundary
    took in an inbox without the genuine broadcast: the run then depended on the traffic.
    """
    genuine = memome("thymio_1")
    robot.pub.publish(to_ros(memome("intruder")))  # not on the roster
    wait_for(lambda: robot.social.drain() or robot.social.rejected_total >= 1,
             what="the intruder's message read and refused")
    assert _take_in_with_a_late_broadcast(robot, genuine), "the barrier never waited"
    assert robot.engine.agent.inbox == [genuine]  # waited for, not replaced by the junk
    assert robot.engine.lost_broadcasts == 0
    assert robot.engine.agent.remote_rejected == robot.social.rejected_total == 1


def test_own_broadcasts_go_out_before_the_answer_and_are_counted_for_it(robot):
    answers = []
    robot.engine.send_wheels = answers.append
    own = memome("thymio_0", evaluation=2)
    own = dataclasses.replace(own, stamp=23 * 0.05)  # 1.1500000000000001 s: 1.15 on the wire
    robot.engine._publish(Outcome(None, None, own))
    robot.engine._on_proximity(msgs.Proximity(tick=1, values=[0.0] * N_SENSORS))
    assert robot.engine.sent == 1 and answers[-1].broadcasts == 1  # what the answer carries
    robot.engine._swarm_count = 1
    robot.engine.agent.before_take_in()  # its echo is the one message to hear
    assert robot.engine.lost_broadcasts == 0 and robot.engine.agent.inbox == []
    assert robot.social.rejected_total == 0  # recognised as its echo, not taken for a forgery
