"""
The seed's NEAT genome as a neat-python genome plug-in (``genome_type`` passed to ``neat.Config``).

What differs from ``neat.DefaultGenome`` and why (all from the seed's NEAT4J code in
``ci-group/ECAL_SocialLearning``, ``JBotEvolver/src/evolutionaryrobotics/evolution/neat/``):

- weights, biases and responses are perturbed by a *uniform* step in ±maxPerturb
  (``NEATMutator.mutateLink/mutateNode``: ``MathUtils.nextClampedDouble(-perturb, perturb)``)
  instead of neat-python's Gaussian; replacement draws uniformly from [-1, 1]
  (``nextPlusMinusOne``);
- the neurons are NEAT4J's (stepped by :mod:`thymio_adapt.controllers.neat_network`): outputs
  1/(1+exp(sf·(Σ - b))) (activation ``neat4j_sigmoid``; a node's ``response`` is its sigmoid
  factor sf, its ``bias`` is b), hidden nodes tanh(Σ - b) (``neat4j_tanh``, the genome config's
  ``hidden_activation``; NEATNeuralNet.createActivationFunction, NEATNeuralNet.java:183-194);
- the first genomes link every input to every output and nothing else (neat-python adds a
  self-link to every node of a recurrent genome);
- add-link makes up to 5 attempts, each between two nodes drawn from all of them, inputs
  included, and succeeds unless the target is an input or the link exists (links from outputs,
  self-links and output→hidden links are possible);
- a genome keeps its genes in NEAT4J's chromosome order (``SeedGenome.chromosome``: after the
  pins, links and hidden nodes as the operators placed them: a new link at the end, a new node
  in the slot of the link it split, its two links at the end), and every gene has the robot's
  innovation number of first appearance (:class:`~.innovation.InnovationHistory`);
- compatibility and crossover walk two chromosomes in that order as NEAT4J does
  (``NEATSpecieManager.compatibilityScore``, ``NEATCrossover.crossOver``, both written for
  sorted arrays and run on these unsorted ones): see :func:`.distance.compatibility` and
  :meth:`SeedGenome.configure_crossover`;
- a new node splits an *enabled* connection, which leaves the child; the node takes its id from
  the global :mod:`~.innovation` registry (the seed's ``InnovationDatabase.submitNodeInnovation``),
  never from neat-python's per-Config counter, and draws its sf and bias as the seed does;
- crossover takes each gene the walk matches whole from either parent and the better parent's
  genes only, without neat-python's rule that disables a link disabled in one parent.

Everything else (the gene attributes' config keys and their parsing) is neat-python's own.

Speed without other results: genes are copied on write. A child shares its parents' gene objects
and mutation replaces only the genes it changes (the library copied every gene of every child and
then mutated each in place; at 20 000 children per run that was most of NEAT's time). Hence the
rule: nothing edits a gene of a finished genome in place; code that wants to calls
:func:`own_genes` first.

May import numpy, neat-python, :mod:`.distance` and :mod:`.innovation`.
"""

from __future__ import annotations

import random

from neat.attributes import BoolAttribute, FloatAttribute, StringAttribute
from neat.config import ConfigParameter
from neat.genes import DefaultConnectionGene, DefaultNodeGene
from neat.genome import DefaultGenome, DefaultGenomeConfig
from neat.graphs import creates_cycle
import numpy as np

from thymio_adapt.adapt.neat.distance import compatibility, pack
from thymio_adapt.adapt.neat.innovation import (
    REGISTRY,
    HistoryTracker,
    InnovationHistory,
    InnovationRegistry,
)


#: add-link attempts per child (NEATMutator.MAX_LINK_ATTEMPTS, NEATMutator.java:39)
MAX_LINK_ATTEMPTS = 5


def neat4j_sigmoid(z):
    """
    Stand in for the seed's neuron in neat-python's activation set (the genes' name for it).

    The neuron needs Σ, b and sf apart (1/(1+exp(sf·(Σ - b)))), which neat-python's networks
    never pass (they call f(bias + response·Σ)); the seed's networks are built by
    :mod:`thymio_adapt.controllers.neat_network`. Called, it refuses.
    """
    raise TypeError(
        "neat4j_sigmoid nodes are stepped by thymio_adapt.controllers.neat_network, not by "
        "neat-python's networks"
    )


def neat4j_tanh(z):
    """Stand in for the seed's hidden neuron tanh(Σ - b) (see :func:`neat4j_sigmoid`)."""
    raise TypeError(
        "neat4j_tanh nodes are stepped by thymio_adapt.controllers.neat_network, not by "
        "neat-python's networks"
    )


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


def _attribute_step(a, config):
    """
    Return ``a.mutate_value(value, config)`` with the numbers bound, or None when it never acts.

    The same random draws in the same order, and the same arithmetic, as the attribute classes'
    own methods (neat-python's ``FloatAttribute``, ``BoolAttribute``, ``StringAttribute`` and
    :class:`UniformPerturbFloatAttribute`), so a run is value for value the same; any other
    attribute class is called as it is. None only where the library draws nothing either (a
    string or bool attribute whose rates are all 0).
    """
    kind = type(a)
    rand = random.random
    if kind is UniformPerturbFloatAttribute or kind is FloatAttribute:
        rate = getattr(config, a.mutate_rate_name)
        both = rate + getattr(config, a.replace_rate_name)
        power = getattr(config, a.mutate_power_name)
        lo = getattr(config, a.min_value_name)
        hi = getattr(config, a.max_value_name)
        init = a.init_value
        if kind is UniformPerturbFloatAttribute:
            low = -power
            span = power - low  # random.uniform(a, b) is a + (b - a) * random()

            def step(v):
                r = rand()
                if r < rate:
                    return max(min(v + (low + span * rand()), hi), lo)
                if r < both:
                    return init(config)
                return v

            step.float_spec = (a.name, rate, both, lo, hi, low, span, None, init, config)
        else:
            gauss = random.gauss

            def step(v):
                r = rand()
                if r < rate:
                    return max(min(v + gauss(0.0, power), hi), lo)
                if r < both:
                    return init(config)
                return v

            step.float_spec = (a.name, rate, both, lo, hi, 0.0, 0.0, power, init, config)

        return step
    if kind is BoolAttribute:
        rate = getattr(config, a.mutate_rate_name)
        if_true = rate + getattr(config, a.rate_to_false_add_name)
        if_false = rate + getattr(config, a.rate_to_true_add_name)
        if if_true <= 0 and if_false <= 0:
            return None

        def step(v):
            m = if_true if v else if_false
            if m > 0 and rand() < m:
                return rand() < 0.5
            return v

        return step
    if kind is StringAttribute:
        rate = getattr(config, a.mutate_rate_name)
        if not rate > 0:
            return None
        options = getattr(config, a.options_name)
        choice = random.choice

        def step(v):
            return choice(options) if rand() < rate else v

        return step
    return lambda v: a.mutate_value(v, config)


_ITEM_NAMES: dict = {}


def _config_stamp(config, gene_class) -> list:
    """Return the config's values of every item of ``gene_class``'s attributes (a plan's key)."""
    names = _ITEM_NAMES.get(gene_class)
    if names is None:
        names = _ITEM_NAMES[gene_class] = [
            a.config_item_name(n) for a in gene_class._gene_attributes for n in a._config_items
        ]
    return [getattr(config, name) for name in names]


class _QuickGene:
    """
    Gene ``copy`` and ``mutate`` as neat-python's ``BaseGene``, quicker.

    ``copy`` takes the key, the innovation number of a connection gene and every gene attribute
    (nothing else), without the library's per-attribute ``getattr``/``setattr`` and constructor
    checks; ``mutate`` runs every attribute's mutation in order with the config's numbers bound
    once (:func:`_attribute_step`):
    the same draws, the same values. Reproduction copies (or crosses) and then mutates every gene
    of every parent (about 50 genes per evaluation late in a run, up to 180 in large genomes);
    these were the largest items of NEAT's time.
    """

    _copied: tuple[str, ...] = ()

    def copy(self):
        new = object.__new__(type(self))
        d = self.__dict__
        if len(d) == len(self._copied):  # only the copied names (the dict's own copy is quicker)
            new.__dict__ = d.copy()
        else:
            new.__dict__.update({name: d[name] for name in self._copied})
        return new

    @classmethod
    def mutation_plan(cls, config):
        """
        ``[(attribute name, step)]`` for ``config``, made once and remade when its numbers change.

        Kept on the config object, per gene class.
        """
        plans = config.__dict__.setdefault("_thymio_gene_plans", {})
        stamp = _config_stamp(config, cls)
        held = plans.get(cls)
        if held is None or held[0] != stamp:
            steps = [(a.name, _attribute_step(a, config)) for a in cls._gene_attributes]
            plan = _Plan((n, f) for n, f in steps if f is not None)
            specs = [getattr(f, "float_spec", None) for _, f in plan]
            if plan and None not in specs:
                plan.floats = specs
            held = plans[cls] = (stamp, plan)
        return held[1]

    def mutate(self, config):
        """
        ``BaseGene.mutate``: every attribute in order, the same random draws.

        Read and written in the instance dict; the plan is the one :meth:`SeedGenome.mutate`
        refreshed for this genome.
        """
        plans = config.__dict__.get("_thymio_gene_plans")
        held = plans.get(type(self)) if plans else None
        plan = held[1] if held is not None else self.mutation_plan(config)
        d = self.__dict__
        for name, step in plan:
            d[name] = step(d[name])


class _Plan(list):
    """A gene class's ``[(attribute name, step)]``; ``floats``: their numbers if all are floats."""

    floats: list | None = None


def _mutate_float_genes(genes: dict, specs) -> None:
    """
    :func:`_mutate_genes` for plans of float attributes only (the seed's genes).

    Each step of :func:`_attribute_step` written out (uniform perturbation, or Gaussian where
    ``power`` is given): one draw decides, and a gene whose draws all leave it alone is not
    touched (most genes: the seed's mutation rates are 0.1-0.4).
    """
    rand = random.random
    gauss = random.gauss
    for key, gene in genes.items():
        new = None
        for name, rate, both, lo, hi, low, span, power, init, config in specs:
            r = rand()
            if r >= both:
                continue
            if new is None:
                new = gene.__dict__.copy()
            if r >= rate:
                new[name] = init(config)
            elif power is None:
                new[name] = max(min(new[name] + (low + span * rand()), hi), lo)
            else:
                new[name] = max(min(new[name] + gauss(0.0, power), hi), lo)
        if new is not None:
            child = object.__new__(type(gene))
            child.__dict__ = new
            genes[key] = child


def _mutate_genes(genes: dict, plan) -> None:
    """
    Mutate every gene of ``genes`` (a genome's dict) by ``plan``; copy only the genes that change.

    Each attribute's step (:func:`_attribute_step`) makes the library's draws and returns its
    value object itself when it leaves it alone; a gene with any new value is replaced in the dict
    by a new gene holding the new values, one with none is kept as it is. Genes are therefore
    shared between a parent and its children until one of them changes: nothing may edit a gene of
    a finished genome in place.
    """
    if getattr(plan, "floats", None) is not None:
        _mutate_float_genes(genes, plan.floats)
        return
    for key, gene in genes.items():
        d = gene.__dict__
        new = None
        for name, step in plan:
            v = d[name]
            nv = step(v)
            if nv is not v:
                if new is None:
                    new = d.copy()
                new[name] = nv
        if new is not None:
            child = object.__new__(type(gene))
            child.__dict__ = new
            genes[key] = child  # an existing key: the dict's size and order are unchanged


def own_genes(genome) -> None:
    """
    Give ``genome`` copies of its genes, so that code may edit them in place.

    Genes are shared between genomes until mutation changes them (:func:`_mutate_genes`); editing
    a shared gene would edit every genome holding it. Drops the packed summary too.
    """
    genome.connections = {k: g.copy() for k, g in genome.connections.items()}
    genome.nodes = {k: g.copy() for k, g in genome.nodes.items()}
    genome.__dict__.pop("_summary", None)


class SeedNodeGene(_QuickGene, DefaultNodeGene):
    _gene_attributes = _uniform(DefaultNodeGene._gene_attributes, {"bias", "response"})
    _copied = ("key",) + tuple(a.name for a in _gene_attributes)


class SeedConnectionGene(_QuickGene, DefaultConnectionGene):
    _gene_attributes = _uniform(DefaultConnectionGene._gene_attributes, {"weight"})
    _copied = ("key", "innovation") + tuple(a.name for a in _gene_attributes)


class SeedGenomeConfig(DefaultGenomeConfig):
    """
    neat-python's genome config plus the excess coefficient and the hidden nodes' activation.

    Unknown keys are errors. ``hidden_activation`` (default ``neat4j_tanh``, the seed's code)
    is the activation :meth:`SeedGenome.mutate_add_node` gives a new node; outputs keep
    ``activation_default``.
    """

    EXTRA = [
        ConfigParameter("compatibility_excess_coefficient", float),
        ConfigParameter("hidden_activation", str),
    ]

    def __init__(self, params, section_name="SeedGenome"):
        params = dict(params)
        params.setdefault("hidden_activation", "neat4j_tanh")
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
        # one robot's innovation numbers: each robot's learner parses its own config
        self.innovation_history = InnovationHistory(self.num_inputs, self.num_outputs)
        self.innovation_tracker = HistoryTracker(self.innovation_history)
        self.add_activation("neat4j_sigmoid", neat4j_sigmoid)
        self.add_activation("neat4j_tanh", neat4j_tanh)
        if not self.activation_defs.is_valid(self.hidden_activation):
            raise ValueError(
                f"[{section_name}] hidden_activation {self.hidden_activation!r} is not an "
                f"activation; known: {', '.join(sorted(self.activation_defs.functions))}"
            )

    def get_new_node_key(self, node_dict):
        raise RuntimeError(
            "node ids come from the innovation registry (SeedGenome.mutate_add_node)"
        )


def chromosome(genome, num_outputs: int) -> tuple:
    """
    Return the genome's links and hidden nodes in NEAT4J's chromosome order (after the pins).

    A genome made by hand without one (tests, old records) gets its links in dict order
    followed by its hidden nodes (nodes other than the outputs ``0..num_outputs-1``).
    """
    order = genome.__dict__.get("chromosome")
    if order is None:
        hidden = tuple(k for k in genome.nodes if not 0 <= k < num_outputs)
        order = tuple(genome.connections) + hidden
    return order


class SeedGenome(DefaultGenome):
    """DefaultGenome with the seed's first links, mutation, compatibility and global node ids."""

    def configure_new(self, config):
        """neat-python's new genome, its first links in NEAT4J's order (output by output)."""
        super().configure_new(config)
        self.chromosome = tuple(sorted(self.connections, key=lambda k: (k[1], -k[0])))
        for key in self.chromosome:
            config.innovation_history.label(key)

    @classmethod
    def parse_config(cls, param_dict):
        param_dict["node_gene_type"] = SeedNodeGene
        param_dict["connection_gene_type"] = SeedConnectionGene
        return SeedGenomeConfig(param_dict, cls.__name__)

    def compute_full_connections(self, config, direct):
        """
        Return the library's full connection without self-links.

        The seed's first genomes link every input to every output and nothing else
        (``InnovationDatabase.initialiseInnovations``, InnovationDatabase.java:118-126);
        neat-python adds a self-link to every node of a recurrent genome.
        """
        return [(i, o) for i, o in super().compute_full_connections(config, direct) if i != o]

    def mutate_add_connection(self, config):
        """
        Add a link as ``NEATMutator.mutateAddLink`` does (NEATMutator.java:185-217).

        Up to :data:`MAX_LINK_ATTEMPTS` attempts; each draws its source and its target from all
        nodes, inputs included (``candidateNodes``: every node gene, and inputs are node genes
        there), and succeeds unless the target is an input or the genome has that link, enabled
        or not (``linkIllegal``, lines 164-183). Self-links, links from outputs and links into
        hidden nodes from anywhere are allowed (``recurrencyAllowed`` = 1). The weight is drawn
        from [-1, 1] (``nextPlusMinusOne``: the weight's init). A feed-forward genome config
        also refuses a link closing a cycle (the seed prunes those, ``ensureLegalLinks``).
        """
        nodes = config.input_keys + list(self.nodes)
        n = len(nodes)
        rand = random.random
        for _ in range(MAX_LINK_ATTEMPTS):
            i = nodes[int(rand() * n)]
            o = nodes[int(rand() * n)]
            if o < 0 or (i, o) in self.connections:  # an input pin, or an existing link
                continue
            if config.feed_forward and creates_cycle(list(self.connections), (i, o)):
                continue
            innovation = config.innovation_history.label((i, o))
            cg = self.create_connection(config, i, o, innovation)
            self.connections[cg.key] = cg
            # appended, as mutateAddLink does
            self.chromosome = chromosome(self, config.num_outputs) + ((i, o),)
            return

    def mutate_add_node(self, config):
        """
        Split a random enabled connection; the node id is the registry's id for that split.

        The new node's sf is drawn from [0, 1) and its bias from [-1, 1)
        (``InnovationDatabase.submitNodeInnovation``, InnovationDatabase.java:221:
        ``nextDouble()``, ``nextPlusMinusOne()``), its activation is the config's
        ``hidden_activation`` (a hidden neuron is tanh in the seed's code, sf unused); its
        links weigh 1 (in) and the split link's weight (out) (``NEATMutator.mutateAddNode``,
        lines 248-249). The split link leaves the child: the new node takes its slot in the
        chromosome (line 251, ``newChromo[findChosenIndex(chosen)] = newNode``), so it no
        longer counts in compatibility, is not inherited and may be added again by add-link;
        the two links go to the end. Numbers of first appearance: the node, then the lower link,
        then the upper one (``submitNodeInnovation``, then ``submitLinkInnovation`` twice).
        """
        enabled = [cg for cg in self.connections.values() if cg.enabled]
        if not enabled:
            return
        conn = random.choice(enabled)
        i, o = conn.key
        node_id = config.innovation_registry.split_node(i, o, self.nodes)
        node = self.create_node(config, node_id)
        node.response = random.random()
        node.bias = random.uniform(-1.0, 1.0)
        node.activation = config.hidden_activation
        self.nodes[node_id] = node
        del self.connections[conn.key]  # the split link leaves the child
        history = config.innovation_history
        history.label(node_id)
        lower = history.label((i, node_id))
        upper = history.label((node_id, o))
        self.add_connection(config, i, node_id, 1.0, True, innovation=lower)
        self.add_connection(config, node_id, o, conn.weight, True, innovation=upper)
        self.chromosome = tuple(
            node_id if key == conn.key else key for key in chromosome(self, config.num_outputs)
        ) + ((i, node_id), (node_id, o))

    def mutate_delete_node(self, config):
        """neat-python's deletion (rate 0 for the seed), the chromosome kept to the genes left."""
        result = super().mutate_delete_node(config)
        self._prune_chromosome()
        return result

    def mutate_delete_connection(self):
        """neat-python's deletion (rate 0 for the seed), the chromosome kept to the genes left."""
        super().mutate_delete_connection()
        self._prune_chromosome()

    def _prune_chromosome(self):
        if "chromosome" in self.__dict__:
            self.chromosome = tuple(
                k for k in self.chromosome if k in self.connections or k in self.nodes
            )

    def mutate(self, config):
        """
        Mutate as ``NEATMutator.mutate`` (NEATMutator.java:75-103), the genes copied on write.

        Every connection gene and every node gene first (as ``BaseGene.mutate`` would), then the
        structure (:meth:`_mutate_structure`: add-link before add-node), so new genes are not
        perturbed in the generation they are made. A gene none of whose attributes changed stays
        the object it was (shared with the parent it came from, see :func:`_mutate_genes`); no
        structural mutation edits a gene in place.
        """
        # the genes' mutation plans, checked against the config's numbers once per genome
        node_plan = config.node_gene_type.mutation_plan(config)
        conn_plan = config.connection_gene_type.mutation_plan(config)
        _mutate_genes(self.connections, conn_plan)
        _mutate_genes(self.nodes, node_plan)
        self._mutate_structure(config)
        self.__dict__.pop("_summary", None)

    def _mutate_structure(self, config):
        """
        Add a link, then a node, each with its own chance (NEATMutator.java:91-92).

        Deletions (rates 0 for the seed, which has none) follow, and one structural mutation at
        most when ``single_structural_mutation`` is set, as neat-python 2.0 draws it.
        """
        rand = random.random
        if config.single_structural_mutation:
            a, b = config.node_add_prob, config.node_delete_prob
            c, d = config.conn_add_prob, config.conn_delete_prob
            div = max(1, (a + b + c + d))  # the library's sums, in its order
            r = rand()
            if r < (a / div):
                self.mutate_add_node(config)
            elif r < ((a + b) / div):
                self.mutate_delete_node(config)
            elif r < ((a + b + c) / div):
                self.mutate_add_connection(config)
            elif r < ((a + b + c + d) / div):
                self.mutate_delete_connection()
        else:
            if rand() < config.conn_add_prob:
                self.mutate_add_connection(config)
            if rand() < config.node_add_prob:
                self.mutate_add_node(config)
            if rand() < config.node_delete_prob:
                self.mutate_delete_node(config)
            if rand() < config.conn_delete_prob:
                self.mutate_delete_connection()

    def configure_crossover(self, genome1, genome2, config):
        """
        Cross two parents as ``NEATCrossover.crossOver`` does (NEATCrossover.java:33-110).

        The better parent is the fitter one; at equal fitness the one with fewer genes, the
        first one at equal length (lines 47-64). The walk (lines 68-91) goes through both
        chromosomes in their order (pins first) by innovation number, as if they were sorted:
        equal numbers are a match, the gene taken whole from either parent with one fair draw
        (``rand.nextBoolean()``, line 81); a better parent's gene with the smaller number is
        taken as it is, a worse parent's one is skipped; when the worse parent's genes run out
        the rest of the better one's follow. So the child has exactly the better parent's genes,
        in its order, and a gene that the walk passes out of order (after an add-node) is taken
        from the better parent without a draw. No rule disables a link disabled in one parent
        (neat-python's 75 %); a node's bias and sf come from one parent. The chosen genes are
        the parents' own objects (copy on write).
        """
        f1, f2 = genome1.fitness, genome2.fitness
        if f1 == f2:
            n1 = len(genome1.nodes) + len(genome1.connections)
            n2 = len(genome2.nodes) + len(genome2.connections)
            best, worst = (genome2, genome1) if n2 < n1 else (genome1, genome2)
        else:
            best, worst = (genome1, genome2) if f1 > f2 else (genome2, genome1)
        numbers = config.innovation_history.numbers
        pins = tuple(range(-1, -config.num_inputs - 1, -1)) + tuple(config.output_keys)
        b_keys = pins + chromosome(best, config.num_outputs)
        w_keys = pins + chromosome(worst, config.num_outputs)
        b_lab = numbers(b_keys)
        w_lab = numbers(w_keys)
        rand = random.random
        taken = {}  # key -> the parent whose gene the child gets
        bi = wi = 0
        nb, nw = len(b_keys), len(w_keys)
        while bi < nb:
            if wi >= nw:
                break  # the rest of the better parent's genes, as they are
            x, y = b_lab[bi], w_lab[wi]
            if x == y:
                key = b_keys[bi]
                if not (isinstance(key, int) and key < 0) and rand() >= 0.5:
                    taken[key] = worst  # inputs have no genes here (NEAT4J draws for them too)
                bi += 1
                wi += 1
            elif x > y:
                wi += 1
            else:
                bi += 1
        self.nodes = {k: taken.get(k, best).nodes[k] for k in best.nodes}
        self.connections = {k: taken.get(k, best).connections[k] for k in best.connections}
        self.chromosome = chromosome(best, config.num_outputs)
        self.__dict__.pop("_summary", None)

    def summary(self, config) -> np.ndarray:
        """
        Return the genome packed for :meth:`distance` (:func:`.distance.pack`).

        Its chromosome with the pins in front, as innovation numbers of ``config``'s history
        (the genome config), and the links' weights. Cached: speciation compares every genome
        with every representative, and genomes do not change once made (``mutate`` and
        ``configure_crossover`` drop the cache; code that edits genes by hand calls
        :func:`own_genes` first, which drops it too). A genome is only ever compared within one
        robot, whose history numbered it.
        """
        cached = self.__dict__.get("_summary")
        if cached is None:
            history = config.innovation_history
            keys = chromosome(self, config.num_outputs)
            conns = self.connections
            labels = list(range(1, history.pins + 1)) + history.numbers(keys)
            weights = [None] * history.pins + [
                conns[k].weight if isinstance(k, tuple) else None for k in keys
            ]
            cached = self._summary = pack(labels, weights)
        return cached

    def distance(self, other, config):
        """
        NEAT4J's compatibility δ of this genome (the applicant) and ``other`` (a representative).

        δ = c_excess·E/N + c_disjoint·D/N + c_weight·W̄ as ``NEATSpecieManager.compatibilityScore``
        counts them, walking both chromosomes, pins included (:func:`.distance.compatibility`).
        """
        return compatibility(
            self.summary(config),
            other.summary(config),
            config.compatibility_excess_coefficient,
            config.compatibility_disjoint_coefficient,
            config.compatibility_weight_coefficient,
        )
