"""
Learnable features.

The perceptron's weight vector (its memome space), the LIFO memome store and social-learning
recombination (seed 000).

A memome space says how many weights a controller has, their range, and which of them a genome
uses; learners and the social policy work through it, so another controller brings its own.
May import numpy and :mod:`thymio_adapt.records`.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from thymio_adapt.records import N_WEIGHTS, MemomeBroadcast


def random_memome(
    rng: np.random.Generator, weight_range: float, n_weights: int = N_WEIGHTS
) -> np.ndarray:
    """Uniform weights in [-weight_range, weight_range]."""
    return rng.uniform(-weight_range, weight_range, n_weights)


def used_weights(genome: np.ndarray) -> np.ndarray:
    """
    (2·(n+1),) mask of the weights a perceptron with this genome uses.

    Active sensors and biases.
    """
    g = np.asarray(genome, dtype=bool)
    return np.concatenate([g, [True], g, [True]])


def recombine(
    own: np.ndarray, own_genome: np.ndarray, received: np.ndarray, sender_genome: np.ndarray
) -> np.ndarray:
    """
    Social-learning recombination (seed 000, sec. III-F).

    Start from a copy of the own weights and override those that are applicable to the own
    genome. A weight is applicable when the sender learned it too: its sensor is active in both
    genomes (a weight of a sensor the sender could not see was never shaped by the sender's
    experience), and the two biases always are.
    """
    take = used_weights(own_genome) & used_weights(sender_genome)
    return np.where(take, np.asarray(received, dtype=float), own)


class PerceptronMemomeSpace:
    """
    Weights of the two-motor perceptron over ``n_sensors`` inputs.

    Sensor weights + bias per motor, left motor first, each in [-weight_range, weight_range].
    """

    def __init__(self, n_sensors: int, weight_range: float):
        self.n_weights = 2 * (n_sensors + 1)
        self.weight_range = weight_range

    def random(self, rng: np.random.Generator) -> np.ndarray:
        return random_memome(rng, self.weight_range, self.n_weights)

    def used(self, genome: np.ndarray) -> np.ndarray:
        return used_weights(genome)

    def recombine(self, own, own_genome, received, sender_genome) -> np.ndarray:
        return recombine(own, own_genome, received, sender_genome)


class MemomeStore:
    """
    Last-in-first-out store of received memomes (seed 000, III-F).

    A full store ignores new arrivals (``full="ignore_new"``, original_code_ICES.py:703-706, the
    config default) or
    forgets its oldest entry to make room (``full="evict_oldest"``).
    """

    def __init__(self, capacity: int, full: str = "evict_oldest"):
        if full not in ("ignore_new", "evict_oldest"):
            raise ValueError(f"full-store policy must be ignore_new or evict_oldest, got {full!r}")
        self.capacity = capacity
        self.full = full
        self._items: deque[MemomeBroadcast] = deque(maxlen=capacity)

    def push(self, memome: MemomeBroadcast) -> bool:
        """Store ``memome`` on top; False when a full store ignored it."""
        if len(self._items) >= self.capacity and self.full == "ignore_new":
            return False
        self._items.append(memome)
        return True

    def pop(self) -> MemomeBroadcast:
        return self._items.pop()

    def clear(self) -> None:
        self._items.clear()

    def __len__(self) -> int:
        return len(self._items)
