<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>thymio_adapt</name>
  <version>0.1.0</version>
  <description>On-line evolution, individual learning and social learning for swarms of Thymio II robots, real or simulated in pybullet.</description>
  <maintainer email="thymio-adapt@example.org">thymio_adapt developers</maintainer>
  <license>MIT</license>

  <!-- ROS 2 Jazzy: every package the nodes, the launch file and the tools import -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>thymio_adapt_msgs</exec_depend>
  <!-- rviz:=true of swarm.launch.py -->
  <exec_depend>rviz2</exec_depend>

  <!-- Python libraries with a rosdep key (rosdistro rosdep/python.yaml) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <!--
    Python libraries WITHOUT a rosdep key (none exists for them, apt or pip): rosdep cannot
    install them, so they are not listed as dependencies (an unknown key makes rosdep fail).
    Install them with pip after rosdep (versions: setup.py / constraints.txt):
      ray (parallel studies), neat-python (seed 001), pyDOE3 (seed 001 design).
  -->

  <!--
    Optional: only the HAL's ``backend:=thymio`` (a real Thymio II) needs these. pyserial has a
    rosdep key; thymiodirect and tdmclient have none (pip install thymiodirect tdmclient).
  -->
  <exec_depend>python3-serial</exec_depend>

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- the results table read back in one line (test_study_manifest) -->
  <test_depend>python3-pandas</test_depend>
  <!-- test only, no rosdep key: the independent MCAP reader (pip install mcap mcap-ros2-support) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
