"""
Inheritable features: the active-sensor mask genome and its evolutionary operators (seed 000).

:class:`SensorMaskGenome` is the genome plug-in the engine is assembled with (``evolution.genome:
sensor_mask``): one bit per sensor of the robot model. :data:`GENOMES` maps config names to
genome types. May import numpy and :mod:`thymio_adapt.records`.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from thymio_adapt.records import N_SENSORS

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


def tournament(
    entries: list[tuple[np.ndarray, float]], size: int, rng: np.random.Generator, replace: bool
) -> np.ndarray:
    """
    Pick the fittest of ``size`` entries drawn at random and return its genome.

    ``replace``: draws with replacement, ties to the first drawn (original_code_ICES.py:556-560);
    otherwise ``size`` distinct entries (all if fewer), ties to the one stored first.
    """
    if not entries:
        raise ValueError("tournament on an empty genome store")
    if not replace:
        picks = rng.choice(len(entries), size=min(size, len(entries)), replace=False)
        return entries[max(picks, key=lambda i: (entries[i][1], -i))][0]
    picks = rng.integers(0, len(entries), size=size)
    best = picks[0]
    for i in picks[1:]:
        if entries[i][1] > entries[best][1]:
            best = i
    return entries[best][0]


class _TournamentStore:
    """What both genome stores share: their entries as arrays, and a tournament over them."""

    def _keys(self) -> list[tuple[tuple[bool, ...], float]]:
        raise NotImplementedError

    def items(self) -> list[tuple[np.ndarray, float]]:
        return [(np.array(k, dtype=bool), f) for k, f in self._keys()]

    def tournament(self, size: int, rng: np.random.Generator, replace: bool = False) -> np.ndarray:
        """Run :func:`tournament` over the entries."""
        return tournament(self.items(), size, rng, replace)


class GenomeStore(_TournamentStore):
    """
    Up to ``capacity`` unique genomes with the last fitness heard for each.

    A genome already present gets its fitness replaced by the newest one (seed 000, III-F), also
    in a full store when ``update_when_full`` (the paper's rule); otherwise a full store ignores
    fitness updates too. A new genome arriving at a full store is ignored (``full="ignore_new"``,
    original_code_ICES.py:691, the config default) or evicts the genome heard of longest ago
    (``full="evict_oldest"``).
    """

    def __init__(self, capacity: int, full: str = "evict_oldest", update_when_full: bool = False):
        if full not in FULL_STORE_POLICIES:
            raise ValueError(
                f"full-store policy must be one of {FULL_STORE_POLICIES}, got {full!r}"
            )
        self.capacity = capacity
        self.full = full
        self.update_when_full = update_when_full
        self._entries: OrderedDict[tuple[bool, ...], float] = OrderedDict()

    def add(self, genome, fitness: float) -> bool:
        """Store ``genome`` with ``fitness``; False when a full store ignored it."""
        key = tuple(bool(b) for b in genome)
        full = len(self._entries) >= self.capacity
        if key in self._entries:
            if full and not self.update_when_full and self.full == "ignore_new":
                return False
            self._entries[key] = float(fitness)
            self._entries.move_to_end(key)
            return True
        if full:
            if self.full == "ignore_new":
                return False
            self._entries.popitem(last=False)
        self._entries[key] = float(fitness)
        return True

    def clear(self) -> None:
        self._entries.clear()

    def _keys(self):
        return list(self._entries.items())

    def __len__(self) -> int:
        return len(self._entries)


class SlotGenomeStore(_TournamentStore):
    """
    The original code's genome store as it ran: ``capacity`` slots that outlive a generation.

    The slots start as the all-inactive genome with fitness 0 (original_code_ICES.py:530); a new
    generation resets only the count of entries (:579), so the slots beyond it keep the previous
    generation's genomes. An arrival is looked up in every slot, stale ones too, and the first
    match gets the new fitness (:693-698); only an arrival matching no slot is entered, in the
    next free slot (:699-701). A genome heard in the previous generation therefore stays out of
    the tournament until its stale slot is overwritten. A full store ignores every arrival
    (:691).
    """

    def __init__(self, capacity: int, n_sensors: int):
        self.capacity = capacity
        self._slots: list[list] = [[(False,) * n_sensors, 0.0] for _ in range(capacity)]
        self._count = 0

    def add(self, genome, fitness: float) -> bool:
        """Take in an arrival; True when it is in the tournament's entries afterwards."""
        if self._count >= self.capacity:
            return False
        key = tuple(bool(b) for b in genome)
        for i, slot in enumerate(self._slots):
            if slot[0] == key:
                slot[1] = float(fitness)
                return i < self._count
        self._slots[self._count] = [key, float(fitness)]
        self._count += 1
        return True

    def clear(self) -> None:
        """Reset the count of entries; the slots keep their genomes."""
        self._count = 0

    def _keys(self):
        """Return the entries of this generation (the slots below the count)."""
        return self._slots[: self._count]

    def __len__(self) -> int:
        return self._count


def make_store(evolution, n_sensors: int):
    """Return the genome store ``evolution.genome_store`` names."""
    kind = evolution.genome_store
    if kind == "original_slots":
        return SlotGenomeStore(evolution.store_size, n_sensors)
    return GenomeStore(
        evolution.store_size, evolution.full_store, update_when_full=kind == "current_generation"
    )


class SensorMaskGenome:
    """
    Genome operators of seed 000 for a robot with ``n_sensors`` sensors.

    Without evolution every sensor is active and nothing is stored; with it, the first genome is
    random, received genomes go to the store ``evolution.genome_store`` names
    (:func:`make_store`), and a child is a tournament winner
    crossed uniformly with the own genome, then bit-flipped. With an empty store the child is a
    fresh random genome (``empty_store: random_genome``, original_code_ICES.py:544-550) or the own
    genome bit-flipped (``mutate_own``).
    """

    def __init__(self, evolution, n_sensors: int):
        self.cfg = evolution
        self.n = n_sensors
        self.store = make_store(evolution, n_sensors)
        #: genome broadcasts not stored because they came from an earlier generation
        self.earlier_generation = 0

    def initial(self, rng: np.random.Generator) -> np.ndarray:
        if self.cfg.enabled:
            return random_genome(rng, self.cfg.inactive_chance, self.n)
        return all_active(self.n)

    def hear(self, msg, generation: int) -> None:
        """
        Take in a genome broadcast heard by a robot in its ``generation``.

        Under ``genome_store: current_generation`` one from a sender's earlier generation is not
        stored (the tournament is among the genomes of the current individuals).
        """
        if not self.cfg.enabled:
            return
        if self.cfg.genome_store == "current_generation" and msg.generation < generation:
            self.earlier_generation += 1
            return
        self.store.add(msg.active_sensors, msg.fitness)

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
