"""Learnable features: the 16 controller weights, the LIFO memome store and recombination."""

from __future__ import annotations

from collections import deque

import numpy as np

from .records import N_SENSORS, N_WEIGHTS, MemomeBroadcast

LEFT_BIAS = N_SENSORS            # index 7
RIGHT_BIAS = 2 * N_SENSORS + 1   # index 15


def random_memome(rng: np.random.Generator, weight_range: float) -> np.ndarray:
    """Uniform weights in [-weight_range, weight_range]."""
    return rng.uniform(-weight_range, weight_range, N_WEIGHTS)


def used_weights(genome: np.ndarray) -> np.ndarray:
    """(16,) mask of the weights a controller with this genome uses: active sensors and biases."""
    g = np.asarray(genome, dtype=bool)
    return np.concatenate([g, [True], g, [True]])


def recombine(own: np.ndarray, own_genome: np.ndarray, received: np.ndarray,
              sender_genome: np.ndarray) -> np.ndarray:
    """Social-learning recombination (seed 000, sec. III-F).

    Start from a copy of the own weights and override those that are applicable to the own
    genome. A weight is applicable when the sender learned it too: its sensor is active in both
    genomes (a weight of a sensor the sender could not see was never shaped by the sender's
    experience), and the two biases always are.
    """
    take = used_weights(own_genome) & used_weights(sender_genome)
    return np.where(take, np.asarray(received, dtype=float), own)


class MemomeStore:
    """Last-in-first-out store of received memomes; a full store forgets its oldest entry."""

    def __init__(self, capacity: int):
        self._items: deque[MemomeBroadcast] = deque(maxlen=capacity)

    def push(self, memome: MemomeBroadcast) -> None:
        self._items.append(memome)

    def pop(self) -> MemomeBroadcast:
        return self._items.pop()

    def clear(self) -> None:
        self._items.clear()

    def __len__(self) -> int:
        return len(self._items)
