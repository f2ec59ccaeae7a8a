"""
Seed 002: frameworks that combine evolution and learning to design robots.

DLES, the dual-loop evolution strategy: an outer loop evolves a body CPPN and a controller CPPN
on one genome, an inner loop learns each new body's controller. Three variants (evolution only,
Baldwinian, Lamarckian) in three arenas, fitness by reaching a target. The modular robots and
their physics worlds (MuJoCo, seed 002's default, and pybullet) are the core
(:mod:`thymio_adapt.robots.modular`, :mod:`thymio_adapt.world.modular`).
"""
