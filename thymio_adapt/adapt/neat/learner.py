"""
One robot's NEAT learner (seed 001, Algorithm 1) with an ask/tell interface over neat-python.

Per generation::

    for key, genome in learner.population():  # evaluate in this order (on-line: one after another)
        ...
    learner.tell({key: fitness, ...})
    genome, fitness = other_learner.best()    # robot-to-robot learning (Algorithm 1)
    learner.receive(genome, fitness)          # replaces own worst only if fitter
    learner.next_generation()

Randomness: neat-python draws from the global ``random`` module. Every call into the library runs
inside :class:`RandomScope`, which swaps the learner's own ``random`` state in and the caller's
back out, so learners in one process never share a stream and a learner's run depends only on its
seed (a numpy ``SeedSequence``), not on how calls of several learners interleave or which process
runs them. Not thread-safe (the global state is process-wide).

May import numpy, neat-python, the project's ``config`` and this package.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping, Sequence

import neat
import numpy as np
from neat.species import Species

from thymio_adapt.adapt.neat.params import NeatLearnerConfig, neat_config, robot_population_size
from thymio_adapt.adapt.neat.reproduction import copy_genome


class RandomScope:
    """Context manager running neat-python's global-``random`` draws on a private state."""

    def __init__(self, seed_sequence: np.random.SeedSequence):
        words = seed_sequence.generate_state(8, np.uint32)
        self.state = random.Random(int.from_bytes(words.tobytes(), "little")).getstate()
        self._outer = None

    def __enter__(self):
        self._outer = random.getstate()
        random.setstate(self.state)
        return self

    def __exit__(self, *exc):
        self.state = random.getstate()
        random.setstate(self._outer)
        self._outer = None
        return False


class NeatLearner:
    """
    NEAT for one robot of ``robots``.

    Population size = one-robot size / robots (paper Sec. 4).
    """

    def __init__(
        self,
        cfg: NeatLearnerConfig,
        num_inputs: int,
        num_outputs: int,
        *,
        seed: int | np.random.SeedSequence,
        robots: int = 1,
    ):
        self.cfg = cfg
        self.pop_size = robot_population_size(cfg, robots)
        self.neat_config: neat.Config = neat_config(cfg, num_inputs, num_outputs, self.pop_size)
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self._random = RandomScope(ss)
        with self._random:
            self._pop = neat.Population(
                self.neat_config
            )  # no seed argument: never reseeds `random`
        self._fitness: dict[int, float] | None = None
        self._best = None
        self._replaced: set[int] = set()
        self.received = 0

    # ---- state -----------------------------------------------------------------------------
    @property
    def generation(self) -> int:
        return self._pop.generation

    @property
    def species_set(self):
        return self._pop.species

    @property
    def reproduction(self):
        return self._pop.reproduction

    @property
    def compatibility_threshold(self) -> float:
        return self._pop.species.threshold

    def population(self) -> list[tuple[int, object]]:
        """(key, genome) pairs to evaluate this generation, in evaluation order."""
        return list(self._pop.population.items())

    # ---- ask / tell --------------------------------------------------------------------------
    def tell(self, fitnesses: Mapping[int, float] | Sequence[float]) -> None:
        """Fitness of every genome of :meth:`population` (a mapping by key, or a list in order)."""
        pop = self._pop.population
        if not isinstance(fitnesses, Mapping):
            if len(fitnesses) != len(pop):
                raise ValueError(f"expected {len(pop)} fitness values, got {len(fitnesses)}")
            fitnesses = dict(zip(pop, fitnesses))
        missing = set(pop) - set(fitnesses)
        extra = set(fitnesses) - set(pop)
        if missing or extra:
            raise ValueError(
                f"fitness keys do not match the population (missing {sorted(missing)}, unknown "
                f"{sorted(extra)})"
            )
        for key, value in fitnesses.items():
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"fitness of genome {key} is {value}")
            pop[key].fitness = value
        self._fitness = {k: pop[k].fitness for k in pop}
        key = max(pop, key=lambda k: (pop[k].fitness, -k))
        self._best = (copy_genome(pop[key]), pop[key].fitness)
        self._replaced = set()

    def best(self):
        """
        Return (genome copy, fitness) of this robot's best own individual.

        The individual is of the evaluated generation.
        """
        if self._best is None:
            raise RuntimeError("best() before tell()")
        return self._best

    def receive(self, genome, fitness: float) -> bool:
        """
        Algorithm 1: the received individual replaces this robot's worst if strictly fitter.

        The newcomer gets a fresh key of this population and joins the species of the one it
        replaces if that would otherwise be empty, else the closest compatible species, else a
        new one. Several receipts in one generation replace the worst, second worst, ... (as the
        seed's code). Returns whether it was taken.
        """
        if self._fitness is None:
            raise RuntimeError("receive() before tell()")
        fitness = float(fitness)
        if not math.isfinite(fitness):
            raise ValueError(f"received fitness {fitness}")
        pop = self._pop.population
        candidates = [k for k in pop if k not in self._replaced]
        if not candidates:
            return False
        worst = min(candidates, key=lambda k: (pop[k].fitness, k))
        if not fitness > pop[worst].fitness:
            return False

        newcomer = copy_genome(genome)
        newcomer.key = next(self._pop.reproduction.genome_indexer)
        newcomer.fitness = fitness
        species = self._pop.species
        sid = species.genome_to_species.pop(worst)
        old = species.species[sid]
        del old.members[worst]
        del pop[worst]
        if not old.members:
            target = sid
            old.representative = newcomer
        else:
            target = self._closest_species(newcomer)
        if target is None:
            target = next(species.indexer)
            s = Species(target, self._pop.generation)
            s.representative = newcomer
            species.species[target] = s
        species.species[target].members[newcomer.key] = newcomer
        species.genome_to_species[newcomer.key] = target
        pop[newcomer.key] = newcomer
        self._pop.reproduction.ancestors[newcomer.key] = ()
        self._replaced.add(newcomer.key)
        self._fitness = {k: pop[k].fitness for k in pop}
        self.received += 1
        return True

    def _closest_species(self, genome):
        species = self._pop.species
        gc = self.neat_config.genome_config
        best = None
        for sid in sorted(species.species):
            d = species.species[sid].representative.distance(genome, gc)
            if d < species.threshold and (best is None or d < best[0]):
                best = (d, sid)
        return None if best is None else best[1]

    def next_generation(self) -> None:
        """NEAT makes the next population from the told (and possibly received) individuals."""
        if self._fitness is None:
            raise RuntimeError("next_generation() before tell()")
        pop = self._pop
        with self._random:
            pop.population = pop.reproduction.reproduce(
                pop.config, pop.species, self.pop_size, pop.generation
            )
            if (
                not pop.species.species
            ):  # cannot happen with the seed's champion rule; neat-python's remedy
                pop.population = pop.reproduction.create_new(
                    pop.config.genome_type, pop.config.genome_config, self.pop_size
                )
            pop.species.speciate(pop.config, pop.population, pop.generation)
        pop.generation += 1
        self._fitness = None
        self._best = None
