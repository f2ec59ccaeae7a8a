"""
The adaptation engine of one robot, assembled from parts and driven by events (seed 000, III-F).

Parts (:class:`EngineParts`): the genome operators, the memome space, a learner, a social policy
and an inheritance rule. :func:`make_engine` assembles them from a configuration through the
registries (``learning.type``, ``evolution.genome``, ``evolution.inheritance``, the controller's
memome space); the seed-000 engine is one such assembly.

Events in: :meth:`AdaptationEngine.finish_evaluation` ("the evaluation finished with fitness f"),
:meth:`receive_genome`, :meth:`receive_memome` (already filtered: :mod:`.social`). Questions out:
:meth:`next_candidate` ("what to evaluate next") and the broadcasts returned by
``finish_evaluation`` ("what to broadcast"). The engine knows nothing of time, physics or ROS;
:class:`~.agent.RobotAgent` wraps it with the inbox and the evaluation boundary.

May import numpy, :mod:`thymio_adapt.config`, :mod:`thymio_adapt.records` and the other
``adapt`` modules.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thymio_adapt.config import ExperimentConfig, entry
from thymio_adapt.records import FitnessRecord, GenomeBroadcast, MemomeBroadcast, StepKind
from thymio_adapt.adapt.genome import GENOMES
from thymio_adapt.adapt.inheritance import INHERITANCE
from thymio_adapt.adapt.social import MemomePolicy


@dataclass(frozen=True)
class Candidate:
    """
    A memome to evaluate next, with the genome it runs under and why it is evaluated.

    ``source``: for a social step, the received memome it was recombined from.
    """

    weights: np.ndarray
    genome: np.ndarray
    kind: StepKind
    source: MemomeBroadcast | None = None


@dataclass
class Outcome:
    """
    What one finished evaluation produced: its record and the broadcasts to send.

    ``record`` is None for the first evaluation of an individual when it is outside the lifetime
    (``evolution.initial_evaluation: uncounted``, as in the original code, whose output file has
    no line for it either: original_code_ICES.py:600, 673).
    """

    record: FitnessRecord | None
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
    inherited: np.ndarray  # the memome the individual was born with
    fitness: float | None = None  # None until the memome has been evaluated once
    generation: int = 0
    age: int = 0


@dataclass
class EngineParts:
    """What an engine is assembled from."""

    genome: object  # genome operators: initial(rng), hear(genome, f), child(own, rng), store
    space: object  # memome space: random(rng), used(genome), recombine(...), n_weights
    learner: object  # adapt.learners.Learner
    social: MemomePolicy  # what to send, keep and use
    inheritance: object  # adapt.inheritance rule
    evolution: object  # the evolution section (enabled, lifetime)
    learning: object  # the learner section (reevaluation_rate, reevaluation_weight)
    max_fitness: float
    budget: int  # evaluations


def make_parts(cfg: ExperimentConfig) -> EngineParts:
    """Return the parts ``cfg`` names, from the registries."""
    robot = cfg.robot_model()
    _, controller_extras = entry("controller", cfg.controller)
    space = controller_extras["memome_space"](cfg, robot)
    learner_factory, _ = entry("learner", cfg.learning)
    return EngineParts(
        genome=GENOMES[cfg.evolution.genome](cfg.evolution, robot.n_sensors),
        space=space,
        learner=learner_factory(cfg.learning, space),
        social=MemomePolicy(cfg.social, cfg.task.max_fitness, space),
        inheritance=INHERITANCE[cfg.evolution.inheritance](),
        evolution=cfg.evolution,
        learning=cfg.learning,
        max_fitness=cfg.task.max_fitness,
        budget=cfg.evaluations,
    )


def make_engine(cfg: ExperimentConfig, name: str, rng: np.random.Generator) -> "AdaptationEngine":
    return AdaptationEngine(make_parts(cfg), name, rng)


class AdaptationEngine:
    """Evolution of the genome, individual learning and social learning for one robot."""

    def __init__(self, parts: EngineParts, name: str, rng: np.random.Generator):
        self.parts = parts
        self.name = name
        self.rng = rng
        self.learner = parts.learner
        #: evaluations counted in the budget (the index of the next fitness record)
        self.evaluations = 0
        #: sim time of the boundary at which the current individual started (None: the first)
        self.cleared_at: float | None = None
        self._initial_counted = parts.evolution.initial_evaluation == "counted"
        first = parts.genome.initial(rng)
        weights = parts.space.random(rng)
        self.state = EngineState(genome=first, weights=weights, inherited=weights)
        self._pending: Candidate | None = None

    # -- questions -------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.evaluations >= self.parts.budget

    @property
    def genome_store(self):
        return self.parts.genome.store

    @property
    def memome_store(self):
        return self.parts.social.store

    @property
    def evaluating_uncounted(self) -> bool:
        """
        Tell whether the pending evaluation is outside the individual's lifetime.

        Is the pending evaluation (chosen now if need be) an individual's first one outside its
        lifetime (no record, no broadcast, no inbox read after it: original_code_ICES.py:597-606)?
        """
        return self.next_candidate().kind is StepKind.INITIAL and not self._initial_counted

    def next_candidate(self) -> Candidate:
        """
        Return the memome to evaluate next.

        The same object until that evaluation is finished.
        """
        if self._pending is None:
            self._pending = self._choose()
        return self._pending

    # -- events ----------------------------------------------------------------------------
    def finish_evaluation(self, fitness: float, stamp: float = 0.0, rejected: int = 0) -> Outcome:
        """
        Score the pending candidate, update the state, age the individual, maybe reproduce.

        ``rejected`` is the robot's running count of rejected broadcasts, for the record.
        """
        if self.done:
            raise RuntimeError(f"{self.name}: evaluation budget of {self.parts.budget} is used up")
        if not np.isfinite(fitness):
            raise ValueError(f"{self.name}: fitness must be finite, got {fitness}")
        cand = self.next_candidate()
        uncounted = self.evaluating_uncounted
        st = self.state
        accepted = False
        if cand.kind is StepKind.INITIAL:
            st.fitness = fitness
        elif cand.kind is StepKind.REEVALUATION:
            w = self.parts.learning.reevaluation_weight
            st.fitness = w * st.fitness + (1.0 - w) * fitness
        else:
            accepted = fitness > st.fitness
            if accepted:
                st.weights, st.fitness = cand.weights, fitness
            # σ after a social step too: original_code_ICES.py:636-645
            # (learning.sigma_after_social)
            if cand.kind is StepKind.INDIVIDUAL or getattr(
                self.parts.learning, "sigma_after_social", False
            ):
                self.learner.tell(accepted)
        self._pending = None
        if uncounted:
            return Outcome(None)
        st.age += 1
        src = cand.source
        record = FitnessRecord(
            robot=self.name,
            evaluation=self.evaluations,
            generation=st.generation,
            age=st.age,
            active_sensors=tuple(bool(b) for b in cand.genome),
            step_kind=cand.kind,
            fitness=float(fitness),
            current_fitness=float(st.fitness),
            accepted=accepted,
            sigma=float(self.learner.sigma),
            max_fitness=self.parts.max_fitness,
            rejected_messages=int(rejected),
            stamp=stamp,
            source_robot=src.sender if src is not None else "",
            source_evaluation=int(src.evaluation) if src is not None else -1,
        )
        self.evaluations += 1
        outcome = Outcome(record, *self._broadcasts(stamp))
        evo = self.parts.evolution
        if evo.enabled and st.age >= evo.lifetime and not self.done:
            self._new_individual(stamp)
        return outcome

    def receive_genome(self, msg: GenomeBroadcast) -> None:
        """Take in another robot's (filtered) genome."""
        self.parts.genome.hear(msg, self.state.generation)

    def receive_memome(self, msg: MemomeBroadcast) -> None:
        """Take in another robot's (filtered) memome."""
        self.parts.social.hear(msg)

    # -- internals -------------------------------------------------------------------------
    def _choose(self) -> Candidate:
        st, parts = self.state, self.parts
        if st.fitness is None:
            return Candidate(st.weights, st.genome, StepKind.INITIAL)
        if self.rng.random() < parts.learning.reevaluation_rate:
            return Candidate(st.weights, st.genome, StepKind.REEVALUATION)
        if parts.social.wants_step(self.rng):
            weights, source = parts.social.candidate(st.weights, st.genome)
            return Candidate(weights, st.genome, StepKind.SOCIAL, source)
        return Candidate(
            self.learner.mutate(st.weights, st.genome, self.rng), st.genome, StepKind.INDIVIDUAL
        )

    def _broadcasts(self, stamp: float) -> tuple[GenomeBroadcast | None, MemomeBroadcast | None]:
        st, parts = self.state, self.parts
        sensors = tuple(bool(b) for b in st.genome)
        genome_msg = memome_msg = None
        if parts.evolution.enabled:
            genome_msg = GenomeBroadcast(
                self.name, st.generation, self.evaluations - 1, sensors, float(st.fitness), stamp
            )
        if parts.social.should_send(st.fitness):
            memome_msg = MemomeBroadcast(
                self.name,
                st.generation,
                self.evaluations - 1,
                sensors,
                tuple(float(w) for w in st.weights),
                float(st.fitness),
                stamp,
            )
        return genome_msg, memome_msg

    def _new_individual(self, stamp: float) -> None:
        """
        Start the new individual: the genome operators' child (the genome store is emptied).

        The memome store emptied too (``evolution.clear_memome_store``,
        original_code_ICES.py:579-580); the memome the inheritance rule gives it; σ reset to its
        initial value (original_code_ICES.py:597).
        """
        st, parts = self.state, self.parts
        child = parts.genome.child(st.genome, self.rng)
        if parts.evolution.clear_memome_store:
            parts.social.store.clear()
        self.cleared_at = stamp
        self.learner.reset()
        weights = parts.inheritance.memome(st, parts.space, self.rng)
        self.state = EngineState(
            genome=child, weights=weights, inherited=weights, generation=st.generation + 1
        )
