"""
The seed's speciation and species lifecycle as neat-python plug-ins (species set, stagnation).

Follows NEAT4J as the seed runs it (``ci-group/ECAL_SocialLearning``,
``JBotEvolver/src/evolutionaryrobotics/evolution/``; below ``GA`` is
``neat/core/NEATGeneticAlgorithm.java``, ``Specie`` and ``Species`` are ``neat/ga/core/``'s).
One generation, in the seed's order (``GA.runEvolutionCycle``, lines 230-266):

1. Speciation of the evaluated population, received individuals in the slots of the worst they
   replaced (``NEATEvolution.java`` 281, 299), :meth:`SeedSpeciesSet.speciate`:

   - reset (``Species.resetSpecies`` 59-69, ``Specie.resetSpecie`` 76-84): a listed species
     that is not extinct becomes extinct if its fitness age reached maxSpecieAge or it had no
     members, else it takes the current threshold. Extinct species keep the threshold they had.
   - every genome, in population order, joins the FIRST listed species (creation order) whose
     representative is closer than that species' threshold (``GA.speciatePopulation`` 169-190,
     ``NEATSpecie.isCompatable`` 107-120: δ < threshold), extinct species included; a genome
     compatible with none founds a species at the end of the list with the current threshold
     (``GA.createNewSpecie`` 339-356). The representative is the fittest genome the species
     ever took, a copy with the fitness it had then: a joining genome strictly fitter replaces
     it at once, so later genomes are compared with it (``Specie.addSpecieMember`` 100-123;
     it is never reset).

2. Removal (``Species.removeExtinctSpecies`` 99-118, :meth:`SeedStagnation.update`): in list
   order, an extinct or empty species is removed, with its members, unless it holds the
   champion (the generation's best, or the best so far with keepBestEver, ``GA`` 246-251) or is
   the only one left; a kept one is reprieved (not extinct, fitness age 0).
3. Fitness age of the rest (``Species.shareFitness`` 71-82, ``Specie.ageFitness`` 51-70): reset
   when the mean age-adjusted fitness beats the species' best mean so far, else when its
   representative's fitness beats its best so far (both start at 0), else it grows by one. It
   is looked at by the next reset (1.): a species reaching maxSpecieAge still reproduces once
   and its offspring are removed a generation later.
4. Reproduction (:mod:`.reproduction`). A species given no offspring becomes extinct
   (``GA.spawn`` 322-333) and stays listed until the next removal.
5. Threshold (``GA.runEvolutionCycle`` 256-264, ``Species.validSpecieList`` 39-53): the valid
   species are the listed non-empty ones not extinct or holding the champion, i.e. those that
   got offspring plus the champion's species if it got none. More valid species than
   specieCount: the threshold rises by thresholdChange; fewer, and the threshold is above
   thresholdChange: it falls by it. No upper bound; nothing changes with thresholdChange 0.
   The next speciation uses it.

The seed has no species before its first speciation (after the first evaluation). Between
speciations a genome's species is its first parent's (``NEATCrossover.crossOver`` 96,
``NEATMutator`` 90; -1 in the first generation, ``NEATChromosome`` 22): what
:attr:`SeedSpeciesSet.genome_to_species` holds while a generation is evaluated.

Ours, where the seed's state is not kept: an extinct species spared for holding the champion
reproduces from this generation's members only (the seed's also keeps its previous
generation's members, whose fitness it had age-adjusted in place).

May import numpy, neat-python, :mod:`.distance` and :mod:`.reproduction`.
"""

from __future__ import annotations

from neat.config import ConfigParameter, DefaultClassConfig
from neat.species import DefaultSpeciesSet, Species
from neat.stagnation import DefaultStagnation
import numpy as np

from thymio_adapt.adapt.neat.distance import first_compatible
from thymio_adapt.adapt.neat.reproduction import copy_genome


class SeedSpeciesSet(DefaultSpeciesSet):
    """
    The seed's species list: first-compatible speciation, threshold steered to a species count.

    ``species`` holds the listed species that have genomes of the population, ``dormant`` the
    other listed ones (extinct for want of offspring, or spared while empty), tried again at the
    next speciation. ``last_members`` is the last speciation's members of every species,
    ``valid_count`` the valid species the threshold was last steered by.
    """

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
        # the parsed config's threshold is the initial one; this view reads the live one
        self.species_set_config = _ThresholdView(config, self)
        self.dormant: dict[int, Species] = {}
        self.last_members: dict[int, tuple[int, ...]] = {}
        self.valid_count: int | None = None
        # written by SeedStagnation.update for reproduced(): the species given to reproduction
        # and the champion's species
        self.spawning: dict[int, Species] = {}
        self.champion: int | None = None

    def adapt_threshold(self, valid_count: int) -> None:
        """Steer the threshold by one step towards the target count (``GA`` 258-264)."""
        cfg = self._threshold_config
        change = cfg.threshold_change
        if change <= 0:
            return
        if valid_count > cfg.target_species_count:
            self.threshold += change
        elif valid_count < cfg.target_species_count and self.threshold > change:
            self.threshold -= change

    def speciate(self, config, population, generation):
        """
        Assign the evaluated ``population`` (in its order) to the listed species (module step 1).

        neat-python also calls this for the unevaluated first population: the seed has no
        species then, so nothing is assigned.
        """
        genomes = list(population.values())
        if any(g.fitness is None for g in genomes):
            self.genome_to_species = {}
            return
        listed = sorted({**self.species, **self.dormant}.items())
        for sid, s in listed:
            if not s.extinct:
                if s.aged_out or sid in self.dormant:  # dormant and not extinct: spared empty
                    s.extinct = True
                else:
                    s.threshold = self.threshold
            s.members = {}
        self.dormant = {}
        order = [s for _, s in listed]
        if all(hasattr(g, "summary") for g in genomes + [s.representative for s in order]):
            slot, new_rep = _first_compatible_packed(order, genomes, config, self.threshold)
        else:  # genomes without a packed form
            slot, new_rep = first_compatible_reference(order, genomes, config, self.threshold)
        for _ in range(len(new_rep) - len(order)):
            order.append(_new_species(next(self.indexer), generation, self.threshold))
        for s, g in zip(order, new_rep):
            if g >= 0:
                s.representative = copy_genome(genomes[g])
        keys = list(population)
        self.genome_to_species = {}
        for key, genome, j in zip(keys, genomes, slot):
            s = order[j]
            s.members[key] = genome
            self.genome_to_species[key] = s.key
        self.species = {s.key: s for s in order}
        self.last_members = {s.key: tuple(s.members) for s in order}

    def reproduced(self, population, ancestors, known_species=None) -> None:
        """
        Finish a generation after reproduction (module steps 4 and 5).

        List the species given no offspring as extinct, steer the threshold, and give every new
        genome its first parent's species.

        ``ancestors`` maps a new genome's key to its parents' keys (the reproduction's);
        ``known_species`` gives the species of parents outside the last speciation (a clone of
        the best so far).
        """
        for sid, s in self.spawning.items():
            if sid not in self.species:  # given no offspring: GA.spawn 332
                s.extinct = True
                s.members = {}
                self.dormant[sid] = s
        self.valid_count = len(self.species) + (
            self.champion in self.spawning and self.champion not in self.species
        )
        self.adapt_threshold(self.valid_count)
        labels = {**(known_species or {}), **self.genome_to_species}
        self.genome_to_species = {}
        for s in self.species.values():
            s.members = {}
        for key, genome in population.items():
            parents = ancestors.get(key, ())
            sid = labels.get(key, labels.get(parents[0], -1) if parents else -1)
            self.genome_to_species[key] = sid
            if sid in self.species:
                self.species[sid].members[key] = genome
        self.spawning = {}


def _new_species(sid: int, generation: int, threshold: float) -> Species:
    s = Species(sid, generation)
    s.threshold = threshold
    s.extinct = False
    s.aged_out = False
    s.fitness_age, s.best_mean, s.best_raw = 0, 0.0, 0.0
    return s


def _first_compatible_packed(order, genomes, config, threshold):
    """:func:`.distance.first_compatible` on the listed species and the population."""
    gc = config.genome_config
    packed = [s.representative.summary(gc) for s in order] + [g.summary(gc) for g in genomes]
    off = np.zeros(len(packed) + 1, dtype=np.int64)
    np.cumsum([len(p) for p in packed], out=off[1:])
    slot, new_rep = first_compatible(
        np.concatenate(packed),
        off,
        [s.threshold for s in order],
        [s.representative.fitness for s in order],
        [g.fitness for g in genomes],
        gc.compatibility_excess_coefficient,
        gc.compatibility_disjoint_coefficient,
        gc.compatibility_weight_coefficient,
        threshold,
    )
    return slot.tolist(), new_rep.tolist()


def first_compatible_reference(order, genomes, config, threshold):
    """
    Run the pass of :func:`.distance.first_compatible` with the genomes' own ``distance``.

    ``order``: the listed species (``threshold``, ``representative`` with its fitness).
    """
    gc = config.genome_config
    reps = [(s.representative, s.representative.fitness, s.threshold) for s in order]
    new_rep = [-1] * len(reps)
    slot = []
    for g, genome in enumerate(genomes):
        for j, (rep, fit, thr) in enumerate(reps):
            if genome.distance(rep, gc) < thr:
                if genome.fitness > fit:
                    reps[j] = (genome, genome.fitness, thr)
                    new_rep[j] = g
                break
        else:
            j = len(reps)
            reps.append((genome, genome.fitness, threshold))
            new_rep.append(g)
        slot.append(j)
    return slot, new_rep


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
    """The seed's removal of extinct and empty species and its fitness age (module steps 2, 3)."""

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
        Return (sid, species, removed) for every listed species, in list order.

        Removed: what ``Species.removeExtinctSpecies`` removes, and an empty species it spares
        (kept listed in ``species_set.dormant``, with nothing to reproduce). The others get their
        fitness age; ``species.fitness_multiplier`` (set by the reproduction) is the age
        penalty or youth boost the seed's ``adjustFitness`` applies first.
        """
        max_age = self.stagnation_config.max_species_age
        champion = self.champion_species
        listed = sorted(species_set.species.items())
        left = len(listed)
        result, spawning = [], {}
        for sid, s in listed:
            if s.extinct or not s.members:
                if sid != champion and left > 1:
                    left -= 1
                    result.append((sid, s, True))
                    continue
                s.extinct, s.fitness_age = False, 0  # Specie.reprieve 138-141
                if not s.members:
                    species_set.dormant[sid] = s
                    result.append((sid, s, True))
                    continue
            fitnesses = s.get_fitnesses()
            mean_adjusted = getattr(s, "fitness_multiplier", 1.0) * sum(fitnesses) / len(fitnesses)
            if mean_adjusted > s.best_mean:
                s.fitness_age, s.best_mean = 0, mean_adjusted
            elif s.representative.fitness > s.best_raw:
                s.fitness_age, s.best_raw = 0, s.representative.fitness
            else:
                s.fitness_age += 1
            s.aged_out = s.fitness_age >= max_age
            s.fitness = mean_adjusted
            s.fitness_history.append(mean_adjusted)
            if s.fitness_age == 0:
                s.last_improved = generation
            spawning[sid] = s
            result.append((sid, s, False))
        species_set.spawning = spawning
        species_set.champion = champion
        return result
