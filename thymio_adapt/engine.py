"""The three-tier adaptation engine of one robot (seed 000, sec. III-F), driven by events.

Events in: :meth:`AdaptationEngine.finish_evaluation` ("the evaluation finished with fitness f"),
:meth:`receive_genome`, :meth:`receive_memome`. Questions out: :meth:`next_candidate` ("what to
evaluate next") and the broadcasts returned by ``finish_evaluation`` ("what to broadcast").
The engine knows nothing of time, physics or ROS: the in-process runner and the ROS nodes drive
the same object.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from . import genome as gen
from .config import ExperimentConfig
from .learning import OnePlusOneES
from .memome import MemomeStore, random_memome, recombine
from .records import (
    FitnessRecord,
    GenomeBroadcast,
    MemomeBroadcast,
    RejectedMessage,
    StepKind,
    validate_genome,
    validate_memome,
)


@dataclass(frozen=True)
class Candidate:
    """A memome to evaluate next, with the genome it runs under and why it is evaluated."""

    weights: np.ndarray
    genome: np.ndarray
    kind: StepKind


@dataclass
class Outcome:
    """What one finished evaluation produced: its record and the broadcasts to send."""

    record: FitnessRecord
    genome: GenomeBroadcast | None = None
    memome: MemomeBroadcast | None = None

    @property
    def broadcasts(self) -> list:
        return [b for b in (self.genome, self.memome) if b is not None]


@dataclass
class EngineState:
    """The robot's current individual and controller."""

    genome: np.ndarray
    weights: np.ndarray
    fitness: float | None = None   # None until the memome has been evaluated once
    generation: int = 0
    age: int = 0


class AdaptationEngine:
    """Evolution of the genome, (1+1)-ES individual learning and social learning for one robot."""

    def __init__(self, cfg: ExperimentConfig, name: str, rng: np.random.Generator):
        self.cfg = cfg
        self.name = name
        self.rng = rng
        self.es = OnePlusOneES(cfg.learning, cfg.controller.weight_range)
        self.genome_store = gen.GenomeStore(cfg.evolution.store_size)
        self.memome_store = MemomeStore(cfg.social.store_size)
        self.rejected: Counter[str] = Counter()
        self.evaluations = 0
        first = (gen.random_genome(rng, cfg.evolution.inactive_chance)
                 if cfg.evolution.enabled else gen.all_active())
        self.state = EngineState(genome=first, weights=random_memome(rng, cfg.controller.weight_range))
        self._pending: Candidate | None = None

    # -- questions -------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.evaluations >= self.cfg.evaluations

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def next_candidate(self) -> Candidate:
        """The memome to evaluate next (the same object until that evaluation is finished)."""
        if self._pending is None:
            self._pending = self._choose()
        return self._pending

    # -- events ----------------------------------------------------------------------------
    def finish_evaluation(self, fitness: float, stamp: float = 0.0) -> Outcome:
        """Score the pending candidate, update the state, age the individual, maybe reproduce."""
        if self.done:
            raise RuntimeError(f"{self.name}: evaluation budget of {self.cfg.evaluations} is used up")
        if not np.isfinite(fitness):
            raise ValueError(f"{self.name}: fitness must be finite, got {fitness}")
        cand = self.next_candidate()
        st = self.state
        accepted = False
        if cand.kind is StepKind.INITIAL:
            st.fitness = fitness
        elif cand.kind is StepKind.REEVALUATION:
            w = self.cfg.learning.reevaluation_weight
            st.fitness = w * st.fitness + (1.0 - w) * fitness
        else:
            accepted = fitness > st.fitness
            if accepted:
                st.weights, st.fitness = cand.weights, fitness
            if cand.kind is StepKind.INDIVIDUAL:
                self.es.tell(accepted)
        st.age += 1
        record = FitnessRecord(
            robot=self.name, evaluation=self.evaluations, generation=st.generation, age=st.age,
            active_sensors=tuple(bool(b) for b in cand.genome), step_kind=cand.kind,
            fitness=float(fitness), current_fitness=float(st.fitness), accepted=accepted,
            sigma=float(self.es.sigma), max_fitness=self.cfg.task.max_fitness,
            rejected_messages=self.rejected_total, stamp=stamp,
        )
        self.evaluations += 1
        self._pending = None
        outcome = Outcome(record, *self._broadcasts(stamp))
        evo = self.cfg.evolution
        if evo.enabled and st.age >= evo.lifetime and not self.done:
            self._new_individual()
        return outcome

    def receive_genome(self, msg: GenomeBroadcast) -> bool:
        """Store another robot's genome; False (and counted) if the message is rejected."""
        try:
            validate_genome(msg, self.name, self.cfg.task.max_fitness)
        except RejectedMessage as exc:
            self.rejected[f"genome: {exc}"] += 1
            return False
        if self.cfg.evolution.enabled:
            self.genome_store.add(msg.active_sensors, msg.fitness)
        return True

    def receive_memome(self, msg: MemomeBroadcast) -> bool:
        """Push another robot's memome on the LIFO store; False (and counted) if rejected."""
        try:
            validate_memome(msg, self.name, self.cfg.controller.weight_range, self.cfg.task.max_fitness)
        except RejectedMessage as exc:
            self.rejected[f"memome: {exc}"] += 1
            return False
        if self.cfg.social.enabled:
            self.memome_store.push(msg)
        return True

    # -- internals -------------------------------------------------------------------------
    def _choose(self) -> Candidate:
        st, cfg = self.state, self.cfg
        if st.fitness is None:
            return Candidate(st.weights, st.genome, StepKind.INITIAL)
        if self.rng.random() < cfg.learning.reevaluation_rate:
            return Candidate(st.weights, st.genome, StepKind.REEVALUATION)
        social = cfg.social.enabled and self.rng.random() < cfg.social.rate and len(self.memome_store) > 0
        if social:
            msg = self.memome_store.pop()
            weights = recombine(st.weights, st.genome, np.asarray(msg.weights, dtype=float),
                                np.asarray(msg.active_sensors, dtype=bool))
            return Candidate(weights, st.genome, StepKind.SOCIAL)
        return Candidate(self.es.mutate(st.weights, st.genome, self.rng), st.genome, StepKind.INDIVIDUAL)

    def _broadcasts(self, stamp: float) -> tuple[GenomeBroadcast | None, MemomeBroadcast | None]:
        st, cfg = self.state, self.cfg
        sensors = tuple(bool(b) for b in st.genome)
        genome_msg = memome_msg = None
        if cfg.evolution.enabled:
            genome_msg = GenomeBroadcast(self.name, st.generation, self.evaluations - 1, sensors,
                                         float(st.fitness), stamp)
        if cfg.social.enabled and st.fitness > cfg.social.threshold * cfg.task.max_fitness:
            memome_msg = MemomeBroadcast(self.name, st.generation, self.evaluations - 1, sensors,
                                         tuple(float(w) for w in st.weights), float(st.fitness), stamp)
        return genome_msg, memome_msg

    def _new_individual(self) -> None:
        """Tournament from the genome store, uniform crossover with the own genome, bit-flip."""
        st, evo = self.state, self.cfg.evolution
        child = st.genome
        if len(self.genome_store):
            winner = self.genome_store.tournament(evo.tournament_size, self.rng)
            child = gen.uniform_crossover(st.genome, winner, self.rng)
        child = gen.bit_flip(child, evo.mutation_rate, self.rng)
        self.genome_store.clear()
        self.es.reset()
        self.state = EngineState(
            genome=child, weights=random_memome(self.rng, self.cfg.controller.weight_range),
            generation=st.generation + 1,
        )
