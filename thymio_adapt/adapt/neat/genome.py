"""
The seed's NEAT genome as a neat-python genome plug-in (``genome_type`` passed to ``neat.Config``).

What differs from ``neat.DefaultGenome`` and why (all from the seed's NEAT4J code in
``ci-group/ECAL_SocialLearning``, ``JBotEvolver/src/evolutionaryrobotics/evolution/neat/``):

- weights, biases and responses are perturbed by a *uniform* step in ±maxPerturb
  (``NEATMutator.mutateLink/mutateNode``: ``MathUtils.nextClampedDouble(-perturb, perturb)``)
  instead of neat-python's Gaussian; replacement draws uniformly from [-1, 1]
  (``nextPlusMinusOne``);
- compatibility is NEAT's δ = c_excess·E/N + c_disjoint·D/N + c_weight·W̄ (``NEATSpecieManager``)
  with separate excess and disjoint coefficients (neat-python has only a disjoint one);
- a new node splits an *enabled* connection and takes its id from the global
  :mod:`~.innovation` registry (the seed's ``InnovationDatabase.submitNodeInnovation``), never from
  neat-python's per-Config counter.

Everything else (crossover by innovation number, add-connection, the gene attributes' config
keys and their parsing) is neat-python's own.

May import neat-python and :mod:`.innovation`.
"""

from __future__ import annotations

import random
from bisect import bisect_right
from operator import sub

from neat.attributes import FloatAttribute
from neat.config import ConfigParameter
from neat.genes import DefaultConnectionGene, DefaultNodeGene
from neat.genome import DefaultGenome, DefaultGenomeConfig

from .innovation import REGISTRY, InnovationRegistry


class UniformPerturbFloatAttribute(FloatAttribute):
    """
    A float gene attribute mutated by a uniform step in ±mutate_power (NEAT4J).

    Else it is replaced.
    """

    def mutate_value(self, value, config):
        mutate_rate = getattr(config, self.mutate_rate_name)
        r = random.random()
        if r < mutate_rate:
            power = getattr(config, self.mutate_power_name)
            return self.clamp(value + random.uniform(-power, power), config)
        if r < mutate_rate + getattr(config, self.replace_rate_name):
            return self.init_value(config)
        return value


def _uniform(attributes, names):
    return [UniformPerturbFloatAttribute(a.name) if a.name in names else a for a in attributes]


class _QuickGene:
    """
    A gene ``copy`` like neat-python's ``BaseGene.copy``, without its checks.

    ``copy`` as neat-python's ``BaseGene.copy`` (the key, the innovation number of a connection
    gene, every gene attribute; nothing else), without its per-attribute ``getattr``/``setattr``
    and constructor checks: reproduction copies and then mutates every gene of every parent (about
    50 genes per evaluation late in a run), and the library's copy was the largest single item of
    NEAT's time.
    """

    _copied: tuple[str, ...] = ()

    def copy(self):
        new = object.__new__(type(self))
        d = self.__dict__
        new.__dict__.update({name: d[name] for name in self._copied})
        return new

    def mutate(self, config):
        """
        ``BaseGene.mutate``.

        Every attribute in order through its ``mutate_value`` (the same random draws), read and
        written in the instance dict instead of getattr / setattr.
        """
        d = self.__dict__
        for a in self._gene_attributes:
            name = a.name
            d[name] = a.mutate_value(d[name], config)


class SeedNodeGene(_QuickGene, DefaultNodeGene):
    _gene_attributes = _uniform(DefaultNodeGene._gene_attributes, {"bias", "response"})
    _copied = ("key",) + tuple(a.name for a in _gene_attributes)


class SeedConnectionGene(_QuickGene, DefaultConnectionGene):
    _gene_attributes = _uniform(DefaultConnectionGene._gene_attributes, {"weight"})
    _copied = ("key", "innovation") + tuple(a.name for a in _gene_attributes)


class SeedGenomeConfig(DefaultGenomeConfig):
    """neat-python's genome config plus the excess coefficient; unknown keys are errors."""

    EXTRA = [ConfigParameter("compatibility_excess_coefficient", float)]

    def __init__(self, params, section_name="SeedGenome"):
        params = dict(params)
        super().__init__(params, section_name)
        for p in self.EXTRA:
            setattr(self, p.name, p.interpret(params, section_name))
        self._params = self._params + self.EXTRA
        known = {p.name for p in self._params} | {"node_gene_type", "connection_gene_type"}
        unknown = sorted(set(params) - known)
        if unknown:  # neat-python ignores unknown genome keys silently; a typo must not pass
            raise NameError(
                f"unknown configuration item(s) in [{section_name}]: {', '.join(unknown)}"
            )
        self.innovation_registry: InnovationRegistry = REGISTRY

    def get_new_node_key(self, node_dict):
        raise RuntimeError(
            "node ids come from the innovation registry (SeedGenome.mutate_add_node)"
        )


class SeedGenome(DefaultGenome):
    """DefaultGenome with the seed's mutation steps, compatibility measure and global node ids."""

    @classmethod
    def parse_config(cls, param_dict):
        param_dict["node_gene_type"] = SeedNodeGene
        param_dict["connection_gene_type"] = SeedConnectionGene
        return SeedGenomeConfig(param_dict, cls.__name__)

    def mutate_add_node(self, config):
        """Split a random enabled connection; the node id is the registry's id for that split."""
        enabled = [cg for cg in self.connections.values() if cg.enabled]
        if not enabled:
            return
        conn = random.choice(enabled)
        i, o = conn.key
        node_id = config.innovation_registry.split_node(i, o, self.nodes)
        node = self.create_node(config, node_id)
        node.bias = 0.0  # as neat-python: the split starts close to the connection it replaces
        self.nodes[node_id] = node
        conn.enabled = False
        tracker = config.innovation_tracker
        self.add_connection(
            config, i, node_id, 1.0, True, innovation=tracker.get_innovation_number(i, node_id)
        )
        self.add_connection(
            config,
            node_id,
            o,
            conn.weight,
            True,
            innovation=tracker.get_innovation_number(node_id, o),
        )

    def mutate(self, config):
        super().mutate(config)
        self.__dict__.pop("_summary", None)

    def configure_crossover(self, genome1, genome2, config):
        super().configure_crossover(genome1, genome2, config)
        self.__dict__.pop("_summary", None)

    def summary(self, num_outputs: int):
        """
        Return the genome's summary for :meth:`distance`.

        A tuple (innovation -> weight, hidden node ids, largest number, gene count, sorted
        innovations, sorted hidden ids).

        Cached: speciation compares every genome with every representative, and genomes do not
        change once made (``mutate`` and ``configure_crossover`` drop the cache; code that edits
        genes by hand must call ``genome.__dict__.pop("_summary", None)``).
        """
        cached = self.__dict__.get("_summary")
        if cached is None:
            weights = {cg.innovation: cg.weight for cg in self.connections.values()}
            hidden = frozenset(k for k in self.nodes if k >= num_outputs)
            top = max(max(weights, default=-1), max(hidden, default=-1))
            cached = self._summary = (
                weights,
                hidden,
                top,
                len(weights) + len(self.nodes),
                sorted(weights),
                sorted(hidden),
            )
        return cached

    def distance(self, other, config):
        """
        NEAT compatibility δ over connection genes (by innovation) and hidden node genes (by id).

        N is the larger genome's gene count (the seed's NEAT4J normalises by it, without NEAT's
        N = 1 rule for small genomes); W̄ is the mean |Δweight| of matching connection genes.
        A gene of one genome is excess when its number is beyond the other's largest, else
        disjoint; the numbers beyond the other's largest are counted by bisection in the sorted
        numbers (none of them can match), the rest are the unmatched ones minus those.
        """
        wa, na, top_a, size_a, sa, ha = self.summary(config.num_outputs)
        wb, nb, top_b, size_b, sb, hb = other.summary(config.num_outputs)
        matching = wa.keys() & wb.keys()
        m = len(matching)
        shared = len(na & nb)
        beyond = (
            (len(sa) - bisect_right(sa, top_b))
            + (len(sb) - bisect_right(sb, top_a))
            + (len(ha) - bisect_right(ha, top_b))
            + (len(hb) - bisect_right(hb, top_a))
        )
        unmatched = (len(wa) - m) + (len(wb) - m) + (len(na) - shared) + (len(nb) - shared)
        excess = beyond
        disjoint = unmatched - beyond
        # the same additions, in the same (the set's) order, as
        # sum([abs(wa[k] - wb[k]) for k in matching]), without the Python-level loop
        diffs = map(sub, map(wa.__getitem__, matching), map(wb.__getitem__, matching))
        w_bar = sum(map(abs, diffs)) / m if matching else 0.0
        n = max(size_a, size_b, 1)
        return (
            config.compatibility_excess_coefficient * excess / n
            + config.compatibility_disjoint_coefficient * disjoint / n
            + config.compatibility_weight_coefficient * w_bar
        )
