"""
``ros2 param set`` on a running engine node.

Read-only fields refused with a reason, live ones validated by the schema and acting from the next
evaluation on; every parameter described.
"""

import time

import numpy as np
import pytest
from conftest import OutsideNode

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("thymio_adapt_msgs.msg")

from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from thymio_adapt.ros.engine_node import EngineNode  # noqa: E402
from thymio_adapt.ros.hal_node import HalNode  # noqa: E402
from thymio_adapt.ros.params import LIVE  # noqa: E402
from thymio_adapt.ros.social_node import SocialNode  # noqa: E402

#: parameters rclpy declares itself (no description of ours)
RCLPY_OWN = {"use_sim_time", "start_type_description_service"}

SHORT = [
    Parameter("timing.evaluation_steps", value=4),
    Parameter("timing.recovery_steps", value=0),
    Parameter("evaluations", value=200),
    Parameter("wait_for_start", value=False),
    Parameter("social.enabled", value=False),
    Parameter("evolution.enabled", value=False),
    Parameter("learning.reevaluation_rate", value=0.0),
]


class OutsideTool(OutsideNode):
    """``ros2 param set``: a SetParameters call from a node in a context of its own."""

    spin_period = 0.02

    def __init__(self, domain: int):
        super().__init__(domain, "ros2param")

    def setup(self, node):
        self.client = node.create_client(SetParameters, "/engine/set_parameters")

    def set_param(self, spin_engine, name: str, value):
        """
        Return the result of setting ``name``; ``spin_engine()`` lets the engine answer meanwhile.

        A request sent before DDS matched the reply path is lost (as with ``ros2 param set``):
        asked again after a while.
        """
        assert self.client.wait_for_service(timeout_sec=20.0)
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        for _ in range(10):
            future = self.client.call_async(req)
            deadline = time.monotonic() + 2.0
            while not future.done() and time.monotonic() < deadline:
                spin_engine()
            if future.done():
                return future.result().results[0]
            self.client.remove_pending_request(future)
        raise AssertionError("the engine never answered the SetParameters request")


def run_evaluations(node, n: int, sigmas: list) -> None:
    """
    Feed ``n`` evaluations of constant readings straight to the engine.

    Collect record sigmas.
    """
    steps = node.cfg.timing.evaluation_steps + node.cfg.timing.recovery_steps
    for _ in range(n * steps):
        tick = node._cmd.tick + 1 if node._stepped else 0
        node._on_proximity(msgs.Proximity(tick=tick, values=[1000.0, 0, 0, 0, 0, 0, 0]))


@pytest.fixture
def engine(ros_context):
    import os

    node = EngineNode(context=ros_context, parameter_overrides=SHORT)
    node.send_wheels = lambda cmd: None
    sigmas = []
    publish = node._publish

    def collect(outcome):
        if outcome.record is not None:
            sigmas.append(outcome.record.sigma)
        publish(outcome)

    node._publish = collect
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    tool = OutsideTool(int(os.environ["ROS_DOMAIN_ID"]))
    try:
        yield node, sigmas, (lambda: executor.spin_once(timeout_sec=0.01)), tool
    finally:
        tool.close()
        executor.remove_node(node)
        node.destroy_node()


def test_a_read_only_parameter_set_is_refused_with_a_reason(engine):
    node, _, spin, tool = engine
    result = tool.set_param(spin, "robots", 3)
    assert not result.successful and "read-only" in result.reason
    assert node.get_parameter("robots").value == 6 and node.cfg.robots == 6


def test_a_live_set_that_breaks_the_schema_is_refused_with_the_schema_message(engine):
    node, _, spin, tool = engine
    result = tool.set_param(spin, "learning.sigma_max", 0.005)  # below sigma_min = 0.01
    assert not result.successful and "sigma_min <= sigma_initial <= sigma_max" in result.reason
    assert node.engine.parts.learner.cfg.sigma_max == 4.0


def test_a_live_set_changes_the_next_evaluations(engine, ros_context):
    node, sigmas, spin, tool = engine
    # the same robot (seed, readings) without the set, for comparison
    control = EngineNode(context=ros_context, parameter_overrides=SHORT)
    control.send_wheels = lambda cmd: None
    expected = []
    publish = control._publish
    control._publish = lambda o: (
        expected.append(o.record.sigma) if o.record else None,
        publish(o),
    )
    run_evaluations(control, 120, expected)
    control.destroy_node()
    run_evaluations(node, 40, sigmas)
    n = len(sigmas)
    assert n >= 39 and sigmas == expected[:n]
    # sigma after a success: 0.01 -> 0.5 (still <= sigma_initial = 1, as the schema demands)
    result = tool.set_param(spin, "learning.sigma_min", 0.5)
    assert result.successful, result.reason
    assert node.get_parameter("learning.sigma_min").value == 0.5
    run_evaluations(node, 80, sigmas)
    after, unchanged = sigmas[n:], expected[n:len(sigmas)]
    assert 0.5 in after and 0.5 not in unchanged
    first = after.index(0.5)  # the first success after the set
    assert min(after[first:]) == 0.5  # from then on never below the new minimum ...
    assert min(unchanged[first:]) == 0.01  # ... where the unchanged robot goes back to 0.01
    assert node.cfg.learning.sigma_min == 0.5 and node.engine.parts.learner.cfg.sigma_min == 0.5


def test_every_parameter_has_a_description_and_only_live_fields_are_writable(ros_context):
    from thymio_adapt.ros.params import _leaves

    fields = {n for n, _, _ in _leaves()}
    nodes = [
        EngineNode(context=ros_context),
        SocialNode(context=ros_context),
        HalNode(context=ros_context),
    ]
    try:
        for node in nodes:
            names = [n for n in node._parameters if n not in RCLPY_OWN]
            assert len(names) > 40 or isinstance(node, HalNode)
            for d in node.describe_parameters(names):
                assert d.description.strip(), f"{node.get_name()}: {d.name} has no description"
                writable = isinstance(node, EngineNode) and d.name in LIVE
                assert d.read_only is not writable, d.name
                if d.name in fields:
                    assert ("[live" in d.description) is writable, d.name
    finally:
        for node in nodes:
            node.destroy_node()


def test_live_fields_exist_in_the_schema():
    from thymio_adapt.ros.params import _leaves

    names = {n for n, _, _ in _leaves()}
    assert set(LIVE) <= names
    assert np.all([n.split(".")[0] in ("social", "learning") for n in LIVE])
