"""
Robot-to-robot learning, Algorithm 1 of seed 001, as one event-driven object per robot.

:class:`R2RRobot` wraps one robot's :class:`~.learner.NeatLearner` and says what happens next;
whoever drives it -- the batch runner (:mod:`thymio_adapt.studies.seed001.runner`, all robots in
one process) or, later, a ROS engine node (one robot per node) -- calls the same events in the
same order, so the protocol is written once (the same principle as seed 000's
:class:`thymio_adapt.adapt.agent.RobotAgent`)::

    while not robot.done:
        while (c := robot.next_candidate()) is not None:   # evaluate the population in order,
            fitness = evaluate(c.genome)                   # on-line, one after another
            record = robot.finish_evaluation(fitness)      # -> EvaluationRecord (publish it)
        offer = robot.offer()                              # own best of the generation, for others
        partner = robot.choose_partner()                   # random other robot, or None alone
        if partner is not None:
            genome, fit = <partner's offer for this generation>
            exchange = robot.receive(genome, fit, sender)  # -> ExchangeRecord (worst replaced?)
        robot.end_generation()                             # NEAT makes the next population

Algorithm 1 (paper sec. 3.3): every individual of the population is evaluated and its fitness
stored; the individuals are sorted; with robot-to-robot learning the robot picks a random other
robot R, receives R's best individual r1 and replaces its own worst i_n by r1 if
fitness(r1) > fitness(i_n); then NEAT creates the new population. The offered best is the
robot's best *own* evaluated individual of the generation (taken at the moment the generation
is told, before anything is received), so it does not depend on the order in which robots
exchange. After the final generation the exchange still happens (it is recorded) and no new
population is made.

Random streams, all keyed by (seed, robot index) so a robot draws the same numbers in any
process: NEAT's ``random`` state from ``SeedSequence(seed, spawn_key=(index,))`` (the engine
stream of :func:`thymio_adapt.running.seeding.robot_rng`), the partner choice from
``SeedSequence(seed, spawn_key=(PARTNER_KEY, index))``.

Genomes from elsewhere (a message) enter through :meth:`R2RRobot.receive_dict`, which checks
them with :func:`~.serialize.validate_genome_dict` (sizes, finite weights, known activations,
no dangling connections, sender ≠ self) and counts the rejects by reason.

May import numpy, neat-python and this package.
"""

from __future__ import annotations

import math
import operator
from collections import Counter
from dataclasses import dataclass

import numpy as np

from thymio_adapt.adapt.neat.learner import NeatLearner
from thymio_adapt.adapt.neat.params import NeatLearnerConfig
from thymio_adapt.adapt.neat.serialize import (
    GenomeRejected,
    genome_from_dict,
    genome_to_dict,
    validate_genome_dict,
)

#: spawn-key prefix of the partner-choice stream
PARTNER_KEY = 3_000_000


@dataclass(frozen=True)
class Candidate:
    """
    The individual to evaluate next.

    Its generation, index in evaluation order, key, genome, and whether it came from another robot
    (a received individual carried over by NEAT).
    """

    generation: int
    index: int
    key: int
    genome: object
    received: bool


@dataclass(frozen=True)
class EvaluationRecord:
    """One finished evaluation (what the bag's NeatFitnessRecord holds)."""

    robot: str
    robot_index: int
    generation: int
    individual: int
    genome_key: int
    fitness: float
    nodes: int  # node genes (outputs + hidden)
    connections: int  # enabled connection genes
    species: int
    received: bool  # this individual entered the population from another robot


@dataclass(frozen=True)
class ExchangeRecord:
    """One receipt of Algorithm 1 (what the bag's NeatGenome message holds)."""

    generation: int
    receiver: str
    sender: str
    fitness: float  # the sender's measured fitness of the offered individual
    replaced_fitness: float  # the receiver's worst fitness it was compared with
    accepted: bool  # fitness > replaced_fitness: the worst was replaced
    genome: dict  # serialize.genome_to_dict of the offered individual
    reason: str = ""  # reject code when the genome failed validation (then accepted False)


#: a connection gene's ``enabled`` flag (summed as 0/1: the enabled count of a genome)
_ENABLED = operator.attrgetter("enabled")


def neat_seed(seed: int, index: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(int(seed), spawn_key=(int(index),))


def partner_rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng(
        np.random.SeedSequence(int(seed), spawn_key=(PARTNER_KEY, int(index)))
    )


class R2RRobot:
    """
    One robot of a seed-001 run: its NEAT population, evaluated in order, and the exchange.

    ``n_robots`` robots share the one-robot population size (each gets size / n_robots);
    ``generations`` is the run's length (:func:`~.params.generations_for_budget`).
    """

    EVALUATE, EXCHANGE, DONE = "evaluate", "exchange", "done"

    def __init__(
        self,
        cfg: NeatLearnerConfig,
        index: int,
        n_robots: int,
        num_inputs: int,
        num_outputs: int,
        *,
        seed: int,
        generations: int,
        name: str | None = None,
    ):
        if not 0 <= index < n_robots:
            raise ValueError(f"robot index {index} outside 0..{n_robots - 1}")
        if generations < 1:
            raise ValueError(f"generations must be >= 1, got {generations}")
        self.cfg = cfg
        self.index = int(index)
        self.n_robots = int(n_robots)
        self.name = name or f"robot_{index}"
        self.num_inputs, self.num_outputs = int(num_inputs), int(num_outputs)
        self.generations = int(generations)
        self.learner = NeatLearner(
            cfg, num_inputs, num_outputs, seed=neat_seed(seed, index), robots=n_robots
        )
        self._partners = partner_rng(seed, index)
        self._order: list[tuple[int, object]] = self.learner.population()
        self._fitness: list[float] = []
        self._received_keys: set[int] = set()
        self._offer: tuple[object, float] | None = None
        self._exchanged = False
        self.phase = self.EVALUATE
        self.rejected: Counter[str] = Counter()
        self.accepted_total = 0

    # ------------------------------------------------------------------ state
    @property
    def generation(self) -> int:
        return self.learner.generation

    @property
    def pop_size(self) -> int:
        return self.learner.pop_size

    @property
    def done(self) -> bool:
        return self.phase == self.DONE

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    # ------------------------------------------------------------------ evaluation
    def next_candidate(self) -> Candidate | None:
        """
        Return the next individual to evaluate.

        None once the whole generation is evaluated.
        """
        if self.phase != self.EVALUATE:
            return None
        j = len(self._fitness)
        key, genome = self._order[j]
        return Candidate(self.generation, j, key, genome, key in self._received_keys)

    def finish_evaluation(self, fitness: float) -> EvaluationRecord:
        """
        Store the fitness of the candidate just evaluated.

        The last one of the generation tells NEAT (Algorithm 1: store fitness, then sort).
        """
        if self.phase != self.EVALUATE:
            raise RuntimeError(f"{self.name}: finish_evaluation() in phase {self.phase!r}")
        fitness = float(fitness)
        if not math.isfinite(fitness):
            raise ValueError(f"{self.name}: fitness {fitness}")
        j = len(self._fitness)
        key, genome = self._order[j]
        species = self.learner.species_set.genome_to_species.get(key, -1)
        record = EvaluationRecord(
            robot=self.name,
            robot_index=self.index,
            generation=self.generation,
            individual=j,
            genome_key=int(key),
            fitness=fitness,
            nodes=len(genome.nodes),
            connections=sum(map(_ENABLED, genome.connections.values())),
            species=int(species),
            received=key in self._received_keys,
        )
        self._fitness.append(fitness)
        if len(self._fitness) == len(self._order):
            self.learner.tell(self._fitness)
            self._offer = self.learner.best()
            self.phase = self.EXCHANGE
        return record

    # ------------------------------------------------------------------ exchange
    def offer(self) -> tuple[object, float]:
        """(genome, fitness) of this robot's best own individual of the evaluated generation."""
        if self._offer is None:
            raise RuntimeError(f"{self.name}: offer() before the generation is evaluated")
        return self._offer

    def offer_dict(self) -> tuple[dict, float]:
        genome, fitness = self.offer()
        return genome_to_dict(genome), float(fitness)

    def choose_partner(self) -> int | None:
        """Return a random other robot's index (from this robot's own stream), None when alone."""
        if self.phase != self.EXCHANGE:
            raise RuntimeError(f"{self.name}: choose_partner() in phase {self.phase!r}")
        if self.n_robots < 2:
            return None
        r = int(self._partners.integers(self.n_robots - 1))
        return r if r < self.index else r + 1

    def receive(self, genome, fitness: float, sender: str) -> ExchangeRecord:
        """Algorithm 1: the received individual replaces this robot's worst if strictly fitter."""
        if self.phase != self.EXCHANGE:
            raise RuntimeError(f"{self.name}: receive() in phase {self.phase!r}")
        if self._exchanged:
            raise RuntimeError(f"{self.name}: a second receipt in generation {self.generation}")
        pop = self.learner._pop.population
        worst = min(g.fitness for g in pop.values())
        before = set(pop)
        accepted = self.learner.receive(genome, float(fitness))
        if accepted:
            self._received_keys |= set(pop) - before
            self.accepted_total += 1
        self._exchanged = True
        return ExchangeRecord(
            self.generation,
            self.name,
            str(sender),
            float(fitness),
            float(worst),
            bool(accepted),
            genome_to_dict(genome),
        )

    def receive_dict(self, d, fitness: float, sender: str) -> ExchangeRecord:
        """
        :meth:`receive` for a genome as plain data (a message): validated first.

        A reject is counted by reason and returned as a record with ``accepted`` False and its
        ``reason``.
        """
        try:
            validate_genome_dict(
                d,
                num_inputs=self.num_inputs,
                num_outputs=self.num_outputs,
                sender=sender,
                self_id=self.name,
                fitness=fitness,
            )
        except GenomeRejected as exc:
            self.rejected[exc.reason] += 1
            self._exchanged = True
            return ExchangeRecord(
                self.generation,
                self.name,
                str(sender),
                float("nan"),
                float("nan"),
                False,
                {},
                exc.reason,
            )
        genome = genome_from_dict(d, self.learner.neat_config.genome_config)
        return self.receive(genome, float(fitness), sender)

    def end_generation(self) -> None:
        """NEAT makes the next population (Algorithm 1: create new population), or the run ends."""
        if self.phase != self.EXCHANGE:
            raise RuntimeError(f"{self.name}: end_generation() in phase {self.phase!r}")
        if self.generation + 1 >= self.generations:
            self.phase = self.DONE
            return
        carried = self._received_keys
        self.learner.next_generation()
        self._order = self.learner.population()
        self._received_keys = {k for k, _ in self._order if k in carried}
        self._fitness = []
        self._offer = None
        self._exchanged = False
        self.phase = self.EVALUATE


__all__ = [
    "Candidate",
    "EvaluationRecord",
    "ExchangeRecord",
    "PARTNER_KEY",
    "R2RRobot",
    "neat_seed",
    "partner_rng",
]
