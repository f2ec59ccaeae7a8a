"""ROS 2 adapters: thin rclpy nodes around the ROS-free engine, world and bag writer.

Nodes (each a console script and a ``ros2 run thymio_adapt <name>`` target): ``arena``,
``hal``, ``engine``, ``social``, ``supervisor``, and ``robot`` (hal + engine + social of one
robot in one process).
"""
