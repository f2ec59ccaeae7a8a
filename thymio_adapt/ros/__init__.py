"""
ROS 2 adapters: thin rclpy nodes around the ROS-free agent, social filter, world and bag writer.

Nodes (each a console script and a ``ros2 run thymio_adapt <name>`` target): ``arena``,
``hal`` (backends ``sim`` and ``thymio``: :mod:`.hal_sim`, :mod:`.hal_thymio`), ``engine``,
``social``, ``supervisor``, and ``robot`` (hal + engine + social of one robot in one process).
No protocol logic lives here: the engine node drives :class:`~thymio_adapt.adapt.agent.RobotAgent`,
the social node :class:`~thymio_adapt.adapt.social.SocialFilter`.

May import rclpy and every other package of thymio_adapt.
"""
