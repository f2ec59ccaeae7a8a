"""Sim-time clocks driven by the arena's ticks (thymio_adapt.ros.topics.clocks_from_ticks)."""

import os

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402

from thymio_adapt.ros import topics  # noqa: E402


@pytest.fixture
def context():
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _node(context, name, sim_time):
    return rclpy.create_node(
        name,
        context=context,
        parameter_overrides=[Parameter("use_sim_time", value=sim_time)],
        enable_rosout=False,
        start_parameter_services=False,
    )


def test_sim_time_nodes_follow_the_ticks_without_a_clock_subscription(context):
    sim, wall = _node(context, "sim", True), _node(context, "wall", False)
    assert topics.CLOCK in [s.topic_name for s in sim.subscriptions]
    set_time = topics.clocks_from_ticks([sim, wall])
    assert topics.CLOCK not in [s.topic_name for s in sim.subscriptions]
    set_time(12, 345)
    assert sim.get_clock().now().nanoseconds == 12 * 10**9 + 345
    set_time(13, 0)
    assert sim.get_clock().now().nanoseconds == 13 * 10**9
    assert wall.get_clock().now().nanoseconds > 10**18  # still the system's time
    sim.destroy_node()
    wall.destroy_node()


def test_no_sim_time_node_means_nothing_to_drive(context):
    wall = _node(context, "wall", False)
    assert topics.clocks_from_ticks([wall]) is None
    wall.destroy_node()
