<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>tf2_msgs/TFMessage only (the definition of ROS 2 Jazzy's tf2_msgs), built for a venv of the PyPI ROS 2 wheels, which have no tf2_msgs. A ROS 2 install has the real package (apt: ros-jazzy-tf2-msgs); never build this there.</description>
  <maintainer email="thymio-adapt@example.org">thymio_adapt developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
