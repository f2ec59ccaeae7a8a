"""
Inheritable features: the active-sensor mask genome and its evolutionary operators (seed 000).

:class:`SensorMaskGenome` is the genome plug-in the engine is assembled with (``evolution.genome:
sensor_mask``): one bit per sensor of the robot model. :data:`GENOMES` maps config names to
genome types. May import numpy and :mod:`thymio_adapt.records`.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from ..records import N_SENSORS

#: what a full store does with an arrival (genome and memome stores)
FULL_STORE_POLICIES = ("ignore_new", "evict_oldest")


def all_active(n: int = N_SENSORS) -> np.ndarray:
    return np.ones(n, dtype=bool)


def random_genome(
    rng: np.random.Generator, inactive_chance: float, n: int = N_SENSORS
) -> np.ndarray:
    """Each sensor is inactive with probability ``inactive_chance``."""
    return rng.random(n) >= inactive_chance


def uniform_crossover(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Each bit from ``a`` or ``b`` with equal chance."""
    take_a = rng.random(len(a)) < 0.5
    return np.where(take_a, a, b)


def bit_flip(genome: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Flip each bit with probability ``rate``."""
    return genome ^ (rng.random(len(genome)) < rate)


class GenomeStore:
    """
    Up to ``capacity`` unique genomes with the last fitness heard for each.

    A genome already present gets its fitness replaced by the newest one (seed 000, III-F). A full
    store (``full="ignore_new"``, the original code's rule, original_code_ICES.py:691, and the
    config default) ignores every arrival -- new genomes and fitness updates alike;
    ``full="evict_oldest"`` lets a new genome evict the one heard of longest ago.
    """

    def __init__(self, capacity: int, full: str = "evict_oldest"):
        if full not in FULL_STORE_POLICIES:
            raise ValueError(
                f"full-store policy must be one of {FULL_STORE_POLICIES}, got {full!r}"
            )
        self.capacity = capacity
        self.full = full
        self._entries: OrderedDict[tuple[bool, ...], float] = OrderedDict()

    def add(self, genome, fitness: float) -> bool:
        """Store ``genome`` with ``fitness``; False when a full store ignored it."""
        key = tuple(bool(b) for b in genome)
        if len(self._entries) >= self.capacity and self.full == "ignore_new":
            return False
        if key in self._entries:
            self._entries.pop(key)
        elif len(self._entries) >= self.capacity:
            self._entries.popitem(last=False)
        self._entries[key] = float(fitness)
        return True

    def clear(self) -> None:
        self._entries.clear()

    def items(self) -> list[tuple[np.ndarray, float]]:
        return [(np.array(k, dtype=bool), f) for k, f in self._entries.items()]

    def __len__(self) -> int:
        return len(self._entries)

    def tournament(self, size: int, rng: np.random.Generator, replace: bool = False) -> np.ndarray:
        """
        Pick the fittest of ``size`` entries drawn at random and return its genome.

        ``replace``: draws with replacement, ties to the first drawn
        (original_code_ICES.py:556-560); otherwise ``size`` distinct entries (all if fewer), ties
        to the one stored first.
        """
        if not self._entries:
            raise ValueError("tournament on an empty genome store")
        entries = self.items()
        if not replace:
            picks = rng.choice(len(entries), size=min(size, len(entries)), replace=False)
            return entries[max(picks, key=lambda i: (entries[i][1], -i))][0]
        picks = rng.integers(0, len(entries), size=size)
        best = picks[0]
        for i in picks[1:]:
            if entries[i][1] > entries[best][1]:
                best = i
        return entries[best][0]


class SensorMaskGenome:
    """
    Genome operators of seed 000 for a robot with ``n_sensors`` sensors.

    Without evolution every sensor is active and nothing is stored; with it, the first genome is
    random, received genomes go to a :class:`GenomeStore`, and a child is a tournament winner
    crossed uniformly with the own genome, then bit-flipped. With an empty store the child is a
    fresh random genome (``empty_store: random_genome``, original_code_ICES.py:544-550) or the own
    genome bit-flipped (``mutate_own``).
    """

    def __init__(self, evolution, n_sensors: int):
        self.cfg = evolution
        self.n = n_sensors
        self.store = GenomeStore(evolution.store_size, evolution.full_store)

    def initial(self, rng: np.random.Generator) -> np.ndarray:
        if self.cfg.enabled:
            return random_genome(rng, self.cfg.inactive_chance, self.n)
        return all_active(self.n)

    def hear(self, genome, fitness: float) -> None:
        if self.cfg.enabled:
            self.store.add(genome, fitness)

    def child(self, own: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Return the next individual's genome (the store is emptied)."""
        cfg = self.cfg
        if len(self.store):
            winner = self.store.tournament(cfg.tournament_size, rng, cfg.tournament_replacement)
            child = bit_flip(uniform_crossover(own, winner, rng), cfg.mutation_rate, rng)
        elif cfg.empty_store == "random_genome":
            child = random_genome(rng, cfg.inactive_chance, self.n)
        else:
            child = bit_flip(own, cfg.mutation_rate, rng)
        self.store.clear()
        return child


#: genome types by ``evolution.genome``
GENOMES = {"sensor_mask": SensorMaskGenome}
