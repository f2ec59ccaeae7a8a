"""Inheritable features: the 7-bit active-sensor mask and its evolutionary operators (seed 000)."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from .records import N_SENSORS


def all_active() -> np.ndarray:
    return np.ones(N_SENSORS, dtype=bool)


def random_genome(rng: np.random.Generator, inactive_chance: float) -> np.ndarray:
    """Each sensor is inactive with probability ``inactive_chance``."""
    return rng.random(N_SENSORS) >= inactive_chance


def uniform_crossover(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Each bit from ``a`` or ``b`` with equal chance."""
    take_a = rng.random(N_SENSORS) < 0.5
    return np.where(take_a, a, b)


def bit_flip(genome: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Flip each bit with probability ``rate``."""
    return genome ^ (rng.random(N_SENSORS) < rate)


class GenomeStore:
    """Up to ``capacity`` unique genomes with the last fitness heard for each.

    A genome already present gets its fitness replaced by the newest one; a new genome in a full
    store evicts the one heard of longest ago.
    """

    def __init__(self, capacity: int):
        self.capacity = capacity
        self._entries: OrderedDict[tuple[bool, ...], float] = OrderedDict()

    def add(self, genome, fitness: float) -> None:
        key = tuple(bool(b) for b in genome)
        if key in self._entries:
            self._entries.pop(key)
        elif len(self._entries) >= self.capacity:
            self._entries.popitem(last=False)
        self._entries[key] = float(fitness)

    def clear(self) -> None:
        self._entries.clear()

    def items(self) -> list[tuple[np.ndarray, float]]:
        return [(np.array(k, dtype=bool), f) for k, f in self._entries.items()]

    def __len__(self) -> int:
        return len(self._entries)

    def tournament(self, size: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``size`` distinct entries (all if fewer) and return the fittest one's genome."""
        if not self._entries:
            raise ValueError("tournament on an empty genome store")
        entries = self.items()
        picks = rng.choice(len(entries), size=min(size, len(entries)), replace=False)
        best = max(picks, key=lambda i: (entries[i][1], -i))
        return entries[best][0]
