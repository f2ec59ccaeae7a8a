"""
Bags: runs written to and read from rosbag2 (MCAP) with ``rosbags`` alone, no rclpy needed.

- :mod:`.bagio`: :class:`~.bagio.BagRecorder`, :func:`~.bagio.read_run`, :func:`~.bagio.find_bags`;
- :mod:`.convert`: the record ↔ message field mapping (shared with the ROS nodes).

Topic and robot names come from :mod:`thymio_adapt.names`. May import numpy, yaml, rosbags, the
config, ``names`` and ``records``; never ``ros``, ``adapt`` or ``running``.
"""
