"""
Species plug-ins for neat-python.

A target species count with an adapting threshold, and the seed's species stagnation ("maximum age
of species") with champion protection.

Both follow the seed's NEAT4J code (``ci-group/ECAL_SocialLearning``,
``JBotEvolver/src/evolutionaryrobotics/evolution/neat/``):

- ``NEATGeneticAlgorithm.runEvolutionCycle``: after reproduction, if more valid species than
  ``specieCount`` exist the compatibility threshold rises by ``thresholdChange``; if fewer, and
  the threshold is above ``thresholdChange``, it falls by it. Here the count is that of the
  species that reproduced, and the new threshold is used for the very next speciation, as there.
- ``Specie.ageFitness``/``resetSpecie``: a species' "fitness age" is reset when its mean
  (age-adjusted) fitness beats its best mean so far, or its best raw fitness beats its best so far
  (both start at 0); otherwise it grows by one; at ``maxSpecieAge`` the species dies, unless it
  holds the champion (``Species.removeExtinctSpecies``).

May import neat-python.
"""

from __future__ import annotations

from neat.config import ConfigParameter, DefaultClassConfig
from neat.species import DefaultSpeciesSet
from neat.stagnation import DefaultStagnation


class SeedSpeciesSet(DefaultSpeciesSet):
    """neat-python speciation with a compatibility threshold steered towards a target count."""

    @classmethod
    def parse_config(cls, param_dict):
        return DefaultClassConfig(
            param_dict,
            [
                ConfigParameter("compatibility_threshold", float),
                ConfigParameter("threshold_change", float),
                ConfigParameter("target_species_count", int),
            ],
            cls.__name__,
        )

    def __init__(self, config, reporters):
        super().__init__(config, reporters)
        self.threshold = config.compatibility_threshold
        self._threshold_config = config
        # DefaultSpeciesSet.speciate reads species_set_config.compatibility_threshold; give it a
        # per-population view whose threshold this species set owns (the parsed config stays as
        # is).
        self.species_set_config = _ThresholdView(config, self)

    def adapt_threshold(self, species_count: int) -> None:
        cfg = self._threshold_config
        change = cfg.threshold_change
        if change <= 0:
            return
        if species_count > cfg.target_species_count:
            self.threshold += change
        elif species_count < cfg.target_species_count and self.threshold > change:
            self.threshold -= change

    def speciate(self, config, population, generation):
        if self.species:
            # after reproduction (not the first speciation): the species that reproduced are
            # the seed's "valid species"
            self.adapt_threshold(len(self.species))
        super().speciate(config, population, generation)


class _ThresholdView:
    """Attribute view of the parsed species-set config with a live ``compatibility_threshold``."""

    def __init__(self, config, owner):
        self._config = config
        self._owner = owner

    @property
    def compatibility_threshold(self):
        return self._owner.threshold

    def __getattr__(self, name):
        if name.startswith("_"):  # not set yet (e.g. while unpickling)
            raise AttributeError(name)
        return getattr(self._config, name)


class SeedStagnation(DefaultStagnation):
    """Species die after ``max_species_age`` generations without improvement, champion excepted."""

    @classmethod
    def parse_config(cls, param_dict):
        return DefaultClassConfig(
            param_dict, [ConfigParameter("max_species_age", int)], cls.__name__
        )

    def __init__(self, config, reporters):
        self.stagnation_config = config
        self.reporters = reporters
        self.champion_species: int | None = None

    def update(self, species_set, generation):
        """
        (sid, species, stagnant) for every species, in id order.

        Reads ``species.fitness_multiplier`` (the age penalty/youth boost the reproduction set) as
        the seed does, whose fitness age is computed on age-adjusted fitness.
        """
        result = []
        for sid in sorted(species_set.species):
            s = species_set.species[sid]
            fitnesses = s.get_fitnesses()
            mean_adjusted = getattr(s, "fitness_multiplier", 1.0) * sum(fitnesses) / len(fitnesses)
            best_raw = max(fitnesses)
            if not hasattr(s, "fitness_age"):
                s.fitness_age, s.best_mean, s.best_raw = 0, 0.0, 0.0
            if mean_adjusted > s.best_mean:
                s.fitness_age, s.best_mean = 0, mean_adjusted
            elif best_raw > s.best_raw:
                s.fitness_age, s.best_raw = 0, best_raw
            else:
                s.fitness_age += 1
            s.fitness = mean_adjusted
            s.fitness_history.append(mean_adjusted)
            if s.fitness_age == 0:
                s.last_improved = generation
            stagnant = (
                s.fitness_age >= self.stagnation_config.max_species_age
                and sid != self.champion_species
            )
            result.append((sid, s, stagnant))
        if result and all(stagnant for _, _, stagnant in result):
            # the seed always keeps at least one species (removeExtinctSpecies: size() > 1)
            best = max(range(len(result)), key=lambda k: (result[k][1].fitness, -result[k][0]))
            result[best] = (result[best][0], result[best][1], False)
        return result
