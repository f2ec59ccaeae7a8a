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

from thymio_adapt.adapt.neat.genome import chromosome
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

        The newcomer's genes get this robot's innovation numbers (:func:`adopt_genome`). It
        gets a fresh key of this population and takes the replaced one's place in
        the population's order, so it is speciated with the rest at :meth:`next_generation`, as
        the seed's received individual is (``NEATEvolution.java`` 281, 299). The worst is the
        first in population order of the lowest fitness, as the seed's stable sort gives
        (252-256); several receipts in one generation replace the worst, second worst, ...
        Returns whether it was taken.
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
        worst = min(candidates, key=lambda k: pop[k].fitness)
        if not fitness > pop[worst].fitness:
            return False

        newcomer = adopt_genome(copy_genome(genome), self.neat_config.genome_config)
        newcomer.key = next(self._pop.reproduction.genome_indexer)
        newcomer.fitness = fitness
        items = [(newcomer.key, newcomer) if k == worst else (k, g) for k, g in pop.items()]
        pop.clear()
        pop.update(items)
        species = self._pop.species
        sid = species.genome_to_species.pop(worst, None)
        if sid in species.species:
            species.species[sid].members.pop(worst, None)
        self._pop.reproduction.ancestors[newcomer.key] = ()
        self._replaced.add(newcomer.key)
        self._fitness = {k: pop[k].fitness for k in pop}
        self.received += 1
        return True

    def next_generation(self) -> None:
        """
        NEAT makes the next population from the told (and possibly received) individuals.

        As the seed's ``runEvolutionCycle``: speciate them, reproduce, steer the threshold
        (:mod:`.speciation`).
        """
        if self._fitness is None:
            raise RuntimeError("next_generation() before tell()")
        pop = self._pop
        rep = pop.reproduction
        with self._random:
            # the seed speciates the evaluated population, then reproduces (runEvolutionCycle)
            pop.species.speciate(pop.config, pop.population, pop.generation)
            pop.population = rep.reproduce(pop.config, pop.species, self.pop_size, pop.generation)
            if not pop.population:  # cannot happen with the seed's champion rule
                pop.population = rep.create_new(
                    pop.config.genome_type, pop.config.genome_config, self.pop_size
                )
            known = {} if rep.best_ever_key is None else {rep.best_ever_key: rep.best_ever_species}
            pop.species.reproduced(pop.population, rep.ancestors, known)
        pop.generation += 1
        self._fitness = None
        self._best = None


def adopt_genome(genome, genome_config):
    """
    Give a genome from another robot this robot's innovation numbers; return it.

    Genes this robot has seen keep its numbers; the others are numbered now, in the genome's
    chromosome order (:meth:`.innovation.InnovationHistory.numbers`). A connection gene whose
    number changes is replaced by a copy (genes are shared, never edited in place).
    """
    order = chromosome(genome, genome_config.num_outputs)
    for key, number in zip(order, genome_config.innovation_history.numbers(order)):
        if isinstance(key, tuple):
            gene = genome.connections[key]
            if gene.innovation != number:
                gene = gene.copy()
                gene.innovation = number
                genome.connections[key] = gene
    genome.__dict__.pop("_summary", None)
    return genome
