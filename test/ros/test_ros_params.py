"""Engine parameters as ROS parameters: ranges, the shipped ros__parameters file, bad values."""

import py_compile
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("thymio_adapt_msgs.msg")

from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from thymio_adapt.config import ConfigError  # noqa: E402
from thymio_adapt.ros.engine_node import EngineNode  # noqa: E402
from thymio_adapt.ros.params import params_yaml  # noqa: E402
from thymio_adapt.running.study import expand  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "config" / "ros" / "seed000_learning_sl75.params.yaml"


@pytest.fixture
def context(ros_context):
    return ros_context


def test_every_parameter_is_declared_with_its_range(context):
    node = EngineNode(context=context)
    try:
        d = node.describe_parameters(
            ["learning.sigma_max", "robots", "social.threshold", "world.sensing"]
        )
        assert (
            d[0].floating_point_range[0].from_value == 0.0
            and d[0].floating_point_range[0].to_value == 100.0
        )
        assert (d[1].integer_range[0].from_value, d[1].integer_range[0].to_value) == (1, 64)
        assert d[2].floating_point_range[0].to_value == 1.0
        assert "analytic" in d[3].additional_constraints
        assert node.get_parameter("learning.reevaluation_weight").value == 0.8
    finally:
        node.destroy_node()


def test_shipped_ros_parameters_file_loads_into_a_node_and_matches_the_experiment(context):
    _, (expected,) = expand("seed000_learning_sl75")
    assert SHIPPED.read_text().split("\n", 1)[1] == params_yaml(expected)
    node = EngineNode(context=context, cli_args=["--ros-args", "--params-file", str(SHIPPED)])
    try:
        assert node.cfg == expected
        assert node.engine.parts.social.cfg.threshold == 0.75
    finally:
        node.destroy_node()


def test_out_of_range_parameter_is_refused(context):
    with pytest.raises(InvalidParameterValueException, match="social.threshold"):
        EngineNode(context=context, parameter_overrides=[Parameter("social.threshold", value=1.5)])


def test_inconsistent_parameters_fail_validation_with_the_field_named(context):
    with pytest.raises(ConfigError, match="sigma_min <= sigma_initial"):
        EngineNode(
            context=context, parameter_overrides=[Parameter("learning.sigma_min", value=2.0)]
        )


def test_launch_file_compiles():
    py_compile.compile(str(ROOT / "launch" / "swarm.launch.py"), doraise=True)


def test_a_parameter_that_names_no_field_is_refused_with_the_closest_ones(context, tmp_path):
    from thymio_adapt.config import ConfigError

    with pytest.raises(ConfigError, match=r"parameter social\.treshold .* did you mean "
                                          r"social\.threshold\? Allowed in social: "):
        EngineNode(context=context, cli_args=["--ros-args", "-p", "social.treshold:=0.5"])
    typo = tmp_path / "typo.params.yaml"
    typo.write_text(SHIPPED.read_text().replace("      sensor_period:", "      sensor_perod:"))
    with pytest.raises(ConfigError, match=r"parameter world\.sensor_perod .*world\.sensor_period"):
        EngineNode(context=context, cli_args=["--ros-args", "--params-file", str(typo)])
    # keys of no configuration section (node parameters, ROS's own) are not judged here
    node = EngineNode(context=context, cli_args=["--ros-args", "-p", "use_sim_time:=true",
                                                 "-p", "qos_overrides./x.publisher.depth:=5"])
    node.destroy_node()
