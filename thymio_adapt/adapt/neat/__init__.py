"""
Seed 001's per-robot NEAT learner on neat-python, extended only through its plug-in classes.

- :mod:`.params`: the 21 parameters (``NeatLearnerConfig``) and the generated ``neat.Config``;
- :mod:`.genome`, :mod:`.speciation`, :mod:`.reproduction`: the seed's mechanisms neat-python
  lacks;
- :mod:`.innovation`: node ids derived from structure (global), innovation numbers per robot;
- :mod:`.learner`: ``NeatLearner`` (ask/tell, robot-to-robot exchange as Algorithm 1);
- :mod:`.serialize`: genomes as plain dicts and the checks for received ones.

ROS-free; may import numpy, neat-python and the project's ``config``.
"""

from thymio_adapt.adapt.neat.learner import NeatLearner
from thymio_adapt.adapt.neat.params import (
    NeatLearnerConfig,
    generations_for_budget,
    neat_config,
    robot_population_size,
)

__all__ = [
    "NeatLearner",
    "NeatLearnerConfig",
    "generations_for_budget",
    "neat_config",
    "robot_population_size",
]
