"""
Adaptation parts.

Genome operators, memome spaces, learners, the social filter and policy, inheritance rules, the
engine assembled from them, and the robot agent.

- :mod:`.genome`, :mod:`.memome`: what is inherited and what is learned (seed 000: the sensor
  mask and the perceptron weights), with their stores and operators;
- :mod:`.learners`: individual learners (``es``, ``random_search``) behind one protocol;
- :mod:`.social`: the one social filter (validation, echoes, reject counts) and the seed's policy;
- :mod:`.inheritance`: none / Baldwinian / Lamarckian;
- :mod:`.engine`: :class:`~.engine.AdaptationEngine` assembled from the parts a config names;
- :mod:`.agent`: :class:`~.agent.RobotAgent`, the swarm protocol driven by the batch runner and
  the ROS engine node alike.

ROS-free; may import numpy, scipy, the project's ``config``, ``records`` and ``names``; never
``ros``, ``world`` or ``running``.
"""
