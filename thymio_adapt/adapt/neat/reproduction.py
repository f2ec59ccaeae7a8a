"""
The seed's NEAT reproduction as a neat-python reproduction plug-in (``reproduction_type``).

Follows NEAT4J as run by the seed (``ci-group/ECAL_SocialLearning``,
``JBotEvolver/src/evolutionaryrobotics/evolution/neat/core/``), with neat-python's genomes,
crossover, mutation, genome indexer and reporters:

- age penalty / youth boost (``NEATSpecie.adjustFitness``): a species that has reproduced more
  than ``species_age_threshold`` times has its members' fitness multiplied by ``age_penalty``, one
  that has reproduced fewer than ``species_youth_threshold`` times by ``youth_boost`` (both
  thresholds are fractions of maxSpecieAge in the paper, rounded as ``Math.round`` in
  ``NEATEvolution.configureDescriptor``). The multiplier only steers offspring counts and
  stagnation; recorded fitness values are never changed.
- offspring per species (``Species.calcSpecieOffspringCount``): floor(mean adjusted fitness /
  sum over species · population size), the newest species taking the remainder; a species
  given none dies. Our choice where the seed divides by zero (all fitness 0, common early in
  foraging): shares proportional to species size.
- parents: the top ``survival_threshold`` of a species (at least one), two binary tournaments
  (``TournamentSelector``; the seed's ``nextInt(length - 1)`` never picks the last candidate, a
  bug we do not copy); crossover with probability ``crossover_prob`` (the paper's pXover; the
  seed's ``NEATCrossover`` stores it but always crosses over), else the child is a copy of the
  first parent; every child is mutated.
- ``copy_best`` (``NEATSpecie.produceOffspring``): every species carries its best member over
  unchanged (same key, re-evaluated next generation). The paper calls it "clone best individual
  previous generation".
- ``keep_best_ever``: the species holding the best individual so far is protected from
  stagnation (the seed's champion rule in ``runEvolutionCycle``), and, as the paper's "clone best
  individual so far" says, a copy of that individual is put into the next generation when it is
  not there already. Without it the champion is the generation's best.

Innovation numbers come from the robot's history on the genome config
(:class:`~.innovation.InnovationHistory`), node ids from the global registry.

May import neat-python.
"""

from __future__ import annotations

import math
import random

from neat.config import ConfigParameter, DefaultClassConfig
from neat.reproduction import DefaultReproduction


class SeedReproduction(DefaultReproduction):
    """Seed-001 NEAT generation step over neat-python's species (see module docstring)."""

    @classmethod
    def parse_config(cls, param_dict):
        return DefaultClassConfig(
            param_dict,
            [
                ConfigParameter("survival_threshold", float),
                ConfigParameter("crossover_prob", float),
                ConfigParameter("copy_best", bool),
                ConfigParameter("keep_best_ever", bool),
                ConfigParameter("species_age_threshold", int),
                ConfigParameter("species_youth_threshold", int),
                ConfigParameter("age_penalty", float),
                ConfigParameter("youth_boost", float),
            ],
            cls.__name__,
        )

    def __init__(self, config, reporters, stagnation):
        super().__init__(config, reporters, stagnation)
        self.best_ever = (
            None  # a snapshot: the live genome's fitness is overwritten when re-evaluated
        )
        self.best_ever_key: int | None = None
        self.best_ever_species: int | None = None
        self.crossovers = 0
        self.clones = 0

    def create_new(self, genome_type, genome_config, num_genomes):
        # the library sets its own tracker on the genome config; keep the robot's history's
        self.innovation_tracker = genome_config.innovation_tracker
        return super().create_new(genome_type, genome_config, num_genomes)

    def fitness_multiplier(self, species) -> float:
        cfg = self.reproduction_config
        age = getattr(species, "reproductions", 0)
        if age > cfg.species_age_threshold:
            return cfg.age_penalty
        if age < cfg.species_youth_threshold:
            return cfg.youth_boost
        return 1.0

    def reproduce(self, config, species, pop_size, generation):
        cfg = self.reproduction_config

        members = [g for s in species.species.values() for g in s.members.values()]
        gen_best = max(members, key=lambda g: (g.fitness, -g.key))
        if self.best_ever is None or gen_best.fitness >= self.best_ever.fitness:
            self.best_ever = copy_genome(gen_best)
            self.best_ever_key = gen_best.key
            self.best_ever_species = species.get_species_id(gen_best.key)
        champion = (
            self.best_ever_species if cfg.keep_best_ever else species.get_species_id(gen_best.key)
        )

        for s in species.species.values():
            s.fitness_multiplier = self.fitness_multiplier(s)
        self.stagnation.champion_species = champion
        remaining = []
        for sid, s, stagnant in self.stagnation.update(species, generation):
            if stagnant:
                self.reporters.species_stagnant(sid, s)
            else:
                remaining.append(s)
        if not remaining:  # the last species is never removed (Species.removeExtinctSpecies)
            remaining = [species.species[species.get_species_id(gen_best.key)]]

        counts = self._allocate(remaining, pop_size)
        reinsert = cfg.keep_best_ever and not self._carried(remaining, counts, self.best_ever_key)
        if reinsert:
            counts = self._allocate(remaining, pop_size - 1)
            if self._carried(remaining, counts, self.best_ever_key):
                reinsert = False
                counts[-1] += 1

        new_population = {}
        species.species = {}
        for count, s in zip(counts, remaining):
            if count <= 0:
                continue
            ranked = sorted(s.members.items(), key=lambda kv: (kv[1].fitness, kv[0]), reverse=True)
            s.members = {}
            s.reproductions = getattr(s, "reproductions", 0) + 1
            species.species[s.key] = s
            if cfg.copy_best:
                key, best = ranked[0]
                new_population[key] = best
                count -= 1
            parents = [
                g for _, g in ranked[: max(1, math.ceil(cfg.survival_threshold * len(ranked)))]
            ]
            for _ in range(count):
                p1, p2 = self._tournament(parents), self._tournament(parents)
                gid = next(self.genome_indexer)
                child = config.genome_type(gid)
                if random.random() < cfg.crossover_prob:
                    child.configure_crossover(p1, p2, config.genome_config)
                    self.ancestors[gid] = (p1.key, p2.key)
                    self.crossovers += 1
                else:
                    _copy_genes(p1, child)
                    self.ancestors[gid] = (p1.key,)
                    self.clones += 1
                child.mutate(config.genome_config)
                new_population[gid] = child

        if reinsert:
            gid = next(self.genome_indexer)
            clone = config.genome_type(gid)
            _copy_genes(self.best_ever, clone)
            new_population[gid] = clone
            self.ancestors[gid] = (self.best_ever_key,)
        return new_population

    @staticmethod
    def _tournament(candidates):
        a, b = random.choice(candidates), random.choice(candidates)
        return a if a.fitness >= b.fitness else b

    @staticmethod
    def _allocate(remaining, pop_size):
        """
        Return the seed's offspring counts.

        Floor of the fitness share, the last species the remainder.
        """
        shares = [
            s.fitness_multiplier * sum(s.get_fitnesses()) / len(s.members) for s in remaining
        ]
        total = sum(shares)
        if total <= 0:
            shares, total = [float(len(s.members)) for s in remaining], float(
                sum(len(s.members) for s in remaining)
            )
        counts = [int(math.floor(share / total * pop_size)) for share in shares[:-1]]
        counts.append(pop_size - sum(counts))
        return counts

    def _carried(self, remaining, counts, key) -> bool:
        """Whether genome ``key`` survives unchanged as some species' copied best member."""
        if not self.reproduction_config.copy_best or key is None:
            return False
        for count, s in zip(counts, remaining):
            if count > 0:
                best_key = max(s.members.items(), key=lambda kv: (kv[1].fitness, kv[0]))[0]
                if best_key == key:
                    return True
        return False


def copy_genome(genome):
    """
    Return a copy whose gene dicts are its own.

    The genes themselves are shared: genes of a finished genome are never edited in place, and
    mutation replaces the genes it changes (copy on write, :meth:`.genome.SeedGenome.mutate`).
    """
    clone = type(genome)(genome.key)
    _copy_genes(genome, clone)
    clone.fitness = genome.fitness
    return clone


def _copy_genes(source, target) -> None:
    """Give ``target`` ``source``'s genes: new dicts, the same (immutable) gene objects."""
    target.nodes = dict(source.nodes)
    target.connections = dict(source.connections)
    order = source.__dict__.get("chromosome")
    if order is not None:
        target.chromosome = order
