"""
Species plug-ins for neat-python.

A target species count with an adapting threshold, and the seed's species stagnation ("maximum age
of species") with champion protection. The library's speciation itself runs compiled on the packed
genomes (:func:`.distance.assign_species`), with the same outcome.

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

May import numpy, neat-python and :mod:`.distance`.
"""

from __future__ import annotations

from neat.config import ConfigParameter, DefaultClassConfig
from neat.math_util import mean, stdev
from neat.species import DefaultSpeciesSet, Species
from neat.stagnation import DefaultStagnation
import numpy as np

from thymio_adapt.adapt.neat.distance import assign_species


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
        genomes = list(population.values()) + [s.representative for s in self.species.values()]
        if all(hasattr(g, "summary") for g in genomes):
            self._speciate_packed(config, population, generation)
        else:  # genomes without a packed form: the library's own pass
            super().speciate(config, population, generation)

    def _speciate_packed(self, config, population, generation):
        """
        Run ``DefaultSpeciesSet.speciate`` with the distances compiled (``assign_species``).

        The same species, representatives, member order and new species ids (the library calls
        the genome's ``distance`` for each pair through a cache, about 360 pairs per generation
        at a population of 20, and that Python call cost more than the distance); the
        reporters' mean and deviation line is made only when someone listens.
        """
        gc = config.genome_config
        n_out = gc.num_outputs
        threshold = self.species_set_config.compatibility_threshold
        sids = sorted(self.species)
        keys = sorted(population)
        packed = [self.species[sid].representative.summary(n_out) for sid in sids]
        packed += [population[k].summary(n_out) for k in keys]
        off = np.zeros(len(packed) + 1, dtype=np.int64)
        np.cumsum([len(p) for p in packed], out=off[1:])
        rep, assign, pairs, dists = assign_species(
            np.concatenate(packed),
            off,
            len(sids),
            gc.compatibility_excess_coefficient,
            gc.compatibility_disjoint_coefficient,
            gc.compatibility_weight_coefficient,
            threshold,
        )
        if len(rep) < len(sids):
            raise ValueError("min() arg is an empty sequence")  # the library's error
        slot_ids = sids + [next(self.indexer) for _ in range(len(rep) - len(sids))]
        new_members: dict = {sid: [keys[r]] for sid, r in zip(slot_ids, rep)}
        for g, slot in enumerate(assign.tolist()):
            if keys[g] != keys[rep[slot]]:
                new_members[slot_ids[slot]].append(keys[g])
        self.genome_to_species = {}
        for sid in sorted(new_members):
            members = new_members[sid]
            s = self.species.get(sid)
            if s is None:
                s = self.species[sid] = Species(sid, generation)
            for gid in members:
                self.genome_to_species[gid] = sid
            s.update(population[members[0]], {gid: population[gid] for gid in members})
        if len(population) > 1 and self.reporters.reporters:
            cache = {}
            for (a, b), d in zip(pairs.tolist(), dists.tolist()):
                k0 = self.species[sids[-1 - a]].representative.key if a < 0 else keys[a]
                cache[k0, keys[b]] = cache[keys[b], k0] = d
            self.reporters.info(
                f"Mean genetic distance {mean(cache.values()):.3f}, "
                f"standard deviation {stdev(cache.values()):.3f}"
            )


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
