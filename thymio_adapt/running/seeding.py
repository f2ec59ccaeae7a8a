"""
Seeded random generators.

Independent streams per robot (engine, delivery order) and one for the world.

Streams are keyed, not spawned in order, so robot 3 of seed 7 draws the same numbers whether it
runs in the in-process runner or alone in its own ROS node.

May import numpy only.
"""

from __future__ import annotations

import numpy as np

WORLD_KEY = 1_000_000
DELIVERY_KEY = 2_000_000
CLOCK_KEY = 3_000_000


def robot_rng(seed: int, robot_index: int) -> np.random.Generator:
    """Return the generator for the adaptation engine of robot ``robot_index``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(robot_index,)))


def world_rng(seed: int) -> np.random.Generator:
    """Return the generator for the simulated world (start poses, sensor noise)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(WORLD_KEY,)))


def delivery_rng(seed: int, robot_index: int) -> np.random.Generator:
    """
    Return the generator of robot ``robot_index``'s delivery order.

    Generator for the order in which robot ``robot_index`` takes in the broadcasts of one instant
    (``social.delivery_order: random``); separate from its engine's stream.
    """
    return np.random.default_rng(
        np.random.SeedSequence(seed, spawn_key=(DELIVERY_KEY, robot_index))
    )


def clock_rng(seed: int, robot_index: int) -> np.random.Generator:
    """Return the generator of robot ``robot_index``'s clock (``timing.clocks: phase_offsets``)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(CLOCK_KEY, robot_index)))
