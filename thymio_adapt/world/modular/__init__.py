"""
MuJoCo and pybullet worlds of seed 002 (DLES): the three arenas and one modular body at a time.

May import numpy, pybullet, mujoco, ``robots`` and ``controllers``; never a task, ``adapt`` or
``ros``.
"""

from thymio_adapt.world.modular.arena import ArenaLayout, Box, make_layout

__all__ = ["ArenaLayout", "Box", "make_layout"]
