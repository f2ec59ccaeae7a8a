r"""
Launch a simulated thymio_adapt swarm in a ROS 2 Jazzy install (``ros2 launch``).

    ros2 launch thymio_adapt swarm.launch.py robots:=6 bag:=/tmp/swarm_bag \
        params_file:=$(ros2 pkg prefix
        thymio_adapt)/share/thymio_adapt/config/ros/seed000_learning_sl75.params.yaml

Starts the arena, one ``robot`` process per robot (its hal, engine and social nodes) in namespace
``/thymio_<i>``, and the supervisor that records the bag; all on simulated time. For real robots
run ``ros2 run thymio_adapt robot`` on each robot's computer with ``-p backend:=thymio`` instead.
Outside a ROS install, ``thymio-adapt swarm`` does the same with plain processes.
Discovery is limited to this host unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is already set.

``rviz:=true`` also opens RViz with the shipped layout made for this many robots
(``rviz/swarm.rviz``: TF, the robots' URDF, their proximity ranges, the arena walls and robot
markers); ``record_all:=true`` records in the bag too what a player needs to show the swarm: TF,
/clock, the URDFs, wheel joint states, odometry, markers, diagnostics and the proximity topics.
Foxglove: ``foxglove/swarm_layout.json`` (through foxglove_bridge, or open the bag).
"""

import os
import shlex
import sys
import tempfile

from ament_index_python.packages import get_package_share_directory
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    OpaqueFunction,
    RegisterEventHandler,
    SetEnvironmentVariable,
)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from thymio_adapt.adapt.roster import new_run_id
from thymio_adapt.names import robot_name


def _nodes(context):
    robots = int(LaunchConfiguration("robots").perform(context))
    params = LaunchConfiguration("params_file").perform(context)
    bag = LaunchConfiguration("bag").perform(context)
    record_all = LaunchConfiguration("record_all").perform(context).lower() in ("1", "true", "yes")
    evaluations = LaunchConfiguration("evaluations").perform(context).strip()
    # one id for every node of the run, handed over as a parameter: it never goes on the graph,
    # so no other node can read it and stop the run
    overrides = {"use_sim_time": True, "robots": robots, "run_id": new_run_id()}
    if evaluations:
        overrides["evaluations"] = int(evaluations)
    common = [params, overrides]
    nodes = [
        Node(
            package="thymio_adapt",
            executable="arena",
            name="arena",
            parameters=common,
            output="screen",
        )
    ]
    for i in range(robots):
        nodes.append(
            Node(
                package="thymio_adapt",
                executable="robot",
                namespace=robot_name(i),
                parameters=[*common, {"robot_index": i, "wait_for_start": False}],
                output="screen",
            )
        )
    supervisor = Node(
        package="thymio_adapt",
        executable="supervisor",
        name="supervisor",
        parameters=[*common, {"bag": bag, "record_all": record_all}],
        output="screen",
    )
    nodes.append(supervisor)
    # the run is over when the supervisor has written the bag: end the launch (every process gets
    # SIGINT once, then SIGTERM after launch's grace period)
    nodes.append(
        RegisterEventHandler(
            OnProcessExit(target_action=supervisor, on_exit=_end_when_the_supervisor_exits)
        )
    )
    if LaunchConfiguration("rviz").perform(context).lower() in ("1", "true", "yes"):
        from thymio_adapt.ros.rviz_config import rviz_config

        shipped = os.path.join(get_package_share_directory("thymio_adapt"), "rviz", "swarm.rviz")
        fd, config = tempfile.mkstemp(prefix="thymio_adapt_swarm_", suffix=".rviz")
        with os.fdopen(fd, "w") as f:  # the shipped layout, for this many robots
            f.write(rviz_config(robots, shipped))
        nodes.append(
            Node(
                package="rviz2",
                executable="rviz2",
                arguments=["-d", config],
                parameters=[{"use_sim_time": True}],
                output="screen",
            )
        )
    return nodes


def _end_when_the_supervisor_exits(_event, context):
    """Shut the launch down, unless it already is (a Ctrl-C): no second Shutdown event then."""
    if context.is_shutdown:
        return None
    return [EmitEvent(event=Shutdown(reason="the supervisor ended the run"))]


def _check_domain() -> None:
    """Refuse a ROS_DOMAIN_ID Fast DDS cannot open ports for (0..232), by name."""
    value = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if value and not (value.isdigit() and int(value) <= 232):
        raise ValueError(
            f"ROS_DOMAIN_ID={value!r} is not a ROS domain id Fast DDS can use (0..232: above, "
            "its ports pass 65535)"
        )


def generate_launch_description():
    _check_domain()
    share = get_package_share_directory("thymio_adapt")
    default_params = os.path.join(share, "config", "ros", "seed000_learning_sl75.params.yaml")
    actions = [
        DeclareLaunchArgument("robots", default_value="6", description="robots in the swarm"),
        DeclareLaunchArgument(
            "evaluations",
            default_value="",
            description="evaluations per robot (default: the parameters file's)",
        ),
        DeclareLaunchArgument(
            "params_file",
            default_value=default_params,
            description="ROS parameters of every node (default: seed 000, learning, SL 75 %)",
        ),
        DeclareLaunchArgument(
            "bag", default_value="swarm_bag", description="folder of the run's bag (rosbag2)"
        ),
        DeclareLaunchArgument(
            "rviz", default_value="false", description="open RViz (rviz/swarm.rviz)"
        ),
        DeclareLaunchArgument(
            "record_all",
            default_value="false",
            description="also record TF, /clock, the URDFs, joint states, odometry, markers, "
            "diagnostics and the proximity topics",
        ),
    ]
    # the user's command line (ros2 launch ...), for the bag's provenance
    actions.append(
        SetEnvironmentVariable(
            "THYMIO_ADAPT_COMMAND", shlex.join([os.path.basename(sys.argv[0]), *sys.argv[1:]])
        )
    )
    if "ROS_AUTOMATIC_DISCOVERY_RANGE" not in os.environ:
        actions.append(SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"))
    return LaunchDescription([*actions, OpaqueFunction(function=_nodes)])
