"""
Seed 001's 21 NEAT parameters as a config section, and their translation into a ``neat.Config``.

The levels are the paper's appendix table (low / mid / high; copyBest and keepBestEver are
two-level). Names follow the seed's code (``EvolutionAutomator/forage.conf`` and
``NEATEvolution.configureDescriptor`` in ``ci-group/ECAL_SocialLearning``). Note: the original
``forage.conf`` ran mid levels 0.055 (pAddLink) and 0.105 (thresholdChange), the arithmetic
midpoints, where the paper's table prints 0.05 and 0.1: both are accepted (the paper's design,
``config/seed001/design_paper.csv``, uses the former; the defaults are the latter).

:data:`LIBRARY_KEYS` says which neat-python config key(s) each parameter sets (tests check each
one reaches the library; the README's table is generated from it). Numbers the paper leaves out
are in :data:`FIXED_KEYS`, each with its source. ``library_overrides`` may change those fixed
keys only; an unknown key, or a key owned by one of the 21 parameters, fails naming it.

May import pydantic, neat-python, the project's ``config`` and this package's plug-in classes.
"""

from __future__ import annotations

import math
import os
import tempfile
from typing import Literal

import neat
from pydantic import Field, field_validator

from thymio_adapt.config import ConfigError, Section
from thymio_adapt.config.registry import register

from thymio_adapt.adapt.neat.genome import SeedGenome
from thymio_adapt.adapt.neat.reproduction import SeedReproduction
from thymio_adapt.adapt.neat.speciation import SeedSpeciesSet, SeedStagnation

#: the paper's appendix: parameter -> (low, mid, high); booleans -> (True, False)
LEVELS: dict[str, tuple] = {
    "p_xover": (0.05, 0.20, 0.35),
    "p_mutation": (0.1, 0.25, 0.4),
    "p_weight_replaced": (0.0, 0.25, 0.5),
    "max_perturb": (0.25, 0.5, 0.75),
    "p_add_link": (0.01, 0.05, 0.1),
    "p_add_node": (0.01, 0.03, 0.05),
    "species_count": (3, 6, 9),
    "max_species_age": (6, 18, 30),
    "excess_coeff": (0.5, 1.0, 1.5),
    "disjoint_coeff": (0.5, 1.0, 1.5),
    "weight_coeff": (0.1, 0.4, 0.7),
    "threshold": (0.3, 0.5, 0.7),
    "threshold_change": (0.01, 0.1, 0.2),
    "species_age_threshold": (0.7, 0.75, 0.8),
    "species_youth_threshold": (0.2, 0.25, 0.3),
    "age_penalty": (0.5, 0.7, 0.9),
    "youth_boost": (1.1, 1.25, 1.4),
    "population_size": (20, 60, 100),
    "survival_threshold": (0.1, 0.45, 0.8),
    "copy_best": (True, False),
    "keep_best_ever": (True, False),
}

#: the original code's middle levels where the appendix prints rounded ones (forage.conf, e.g.
#: Parameter_setting9): accepted besides :data:`LEVELS`
ORIGINAL_LEVELS: dict[str, tuple] = {"p_add_link": (0.055,), "threshold_change": (0.105,)}

#: parameter -> the neat-python keys it sets, as "Section.key"
LIBRARY_KEYS: dict[str, tuple[str, ...]] = {
    "p_xover": ("SeedReproduction.crossover_prob",),
    "p_mutation": (
        "SeedGenome.weight_mutate_rate",
        "SeedGenome.weight_replace_rate",
        "SeedGenome.bias_mutate_rate",
        "SeedGenome.response_mutate_rate",
    ),
    "p_weight_replaced": ("SeedGenome.weight_mutate_rate", "SeedGenome.weight_replace_rate"),
    "max_perturb": (
        "SeedGenome.weight_mutate_power",
        "SeedGenome.bias_mutate_power",
        "SeedGenome.response_mutate_power",
    ),
    "p_add_link": ("SeedGenome.conn_add_prob",),
    "p_add_node": ("SeedGenome.node_add_prob",),
    "species_count": ("SeedSpeciesSet.target_species_count",),
    "max_species_age": (
        "SeedStagnation.max_species_age",
        "SeedReproduction.species_age_threshold",
        "SeedReproduction.species_youth_threshold",
    ),
    "excess_coeff": ("SeedGenome.compatibility_excess_coefficient",),
    "disjoint_coeff": ("SeedGenome.compatibility_disjoint_coefficient",),
    "weight_coeff": ("SeedGenome.compatibility_weight_coefficient",),
    "threshold": ("SeedSpeciesSet.compatibility_threshold",),
    "threshold_change": ("SeedSpeciesSet.threshold_change",),
    "species_age_threshold": ("SeedReproduction.species_age_threshold",),
    "species_youth_threshold": ("SeedReproduction.species_youth_threshold",),
    "age_penalty": ("SeedReproduction.age_penalty",),
    "youth_boost": ("SeedReproduction.youth_boost",),
    "population_size": ("NEAT.pop_size",),
    "survival_threshold": ("SeedReproduction.survival_threshold",),
    "copy_best": ("SeedReproduction.copy_best",),
    "keep_best_ever": ("SeedReproduction.keep_best_ever",),
}

#: keys the paper does not give: value and where it comes from
FIXED_KEYS: dict[str, tuple[object, str]] = {
    "NEAT.fitness_criterion": ("max", "unused (no fitness termination)"),
    "NEAT.fitness_threshold": (1e300, "unused (no fitness termination)"),
    "NEAT.reset_on_extinction": (
        True,
        "our choice; cannot happen (a species always survives, as in the seed)",
    ),
    "NEAT.no_fitness_termination": (True, "the budget ends a run (paper Sec. 4)"),
    "SeedGenome.num_hidden": (0, "paper Sec. 3.2: feed-forward start without hidden layers"),
    "SeedGenome.feed_forward": (
        False,
        "paper Sec. 3.2: recurrent connections may form (NEATEvolution recurrencyAllowed=1)",
    ),
    "SeedGenome.initial_connection": (
        "full_direct",
        "every input to every output, no other link (InnovationDatabase.initialiseInnovations:"
        "118-126; SeedGenome drops the library's self-links of recurrent genomes)",
    ),
    "SeedGenome.conn_delete_prob": (0.0, "NEAT4J has no deletion (NEATMutator)"),
    "SeedGenome.node_delete_prob": (0.0, "NEAT4J has no deletion (NEATMutator)"),
    "SeedGenome.single_structural_mutation": (
        False,
        "NEATMutator tries add-link and add-node independently",
    ),
    "SeedGenome.structural_mutation_surer": ("false", "NEATMutator"),
    "SeedGenome.activation_default": (
        "neat4j_sigmoid",
        "outputs: NEAT4J's 1/(1+exp(sf·(Σ-b))) (NEATNeuron.java:89-90, SigmoidFunction.java:29; "
        "paper Sec. 3.2: sigmoid nodes)",
    ),
    "SeedGenome.hidden_activation": (
        "neat4j_tanh",
        "hidden nodes: tanh(Σ-b), ±1 beyond ±20 (NEATNeuralNet.java:183-194, "
        "TanhFunction.java:17-24), the seed's code; the paper's 'sigmoid' is this S-curve too; "
        "neat4j_sigmoid is the control",
    ),
    "SeedGenome.activation_options": ("neat4j_sigmoid neat4j_tanh", "NEATNeuralNet.java:183-194"),
    "SeedGenome.activation_mutate_rate": (0.0, "paper Sec. 3.2"),
    "SeedGenome.aggregation_default": ("sum", "NEATNeuron.activate: weighted sum"),
    "SeedGenome.aggregation_options": ("sum", "NEATNeuron.activate"),
    "SeedGenome.aggregation_mutate_rate": (0.0, "NEATNeuron.activate"),
    "SeedGenome.weight_init_type": (
        "uniform",
        "NEATPopulation4J: MathUtils.nextPlusMinusOne, uniform [-1, 1]",
    ),
    "SeedGenome.weight_init_mean": (
        0.0,
        "uniform [-1, 1] = mean 0 ± 2·0.5 in neat-python's uniform init",
    ),
    "SeedGenome.weight_init_stdev": (0.5, "see weight_init_mean"),
    "SeedGenome.weight_max_value": (
        100.0,
        "our choice: NEAT4J is unbounded; keeps weights finite",
    ),
    "SeedGenome.weight_min_value": (
        -100.0,
        "our choice: NEAT4J is unbounded; keeps weights finite",
    ),
    "SeedGenome.bias_init_type": (
        "uniform",
        "an output's bias b is uniform [0, 1) (NEATPopulation4J.individualFromTemplate:80, "
        "nextDouble; a hidden node's is drawn by SeedGenome.mutate_add_node)",
    ),
    "SeedGenome.bias_init_mean": (0.5, "uniform [0, 1] = mean 0.5 ± 2·0.25"),
    "SeedGenome.bias_init_stdev": (0.25, "see bias_init_mean"),
    "SeedGenome.bias_replace_rate": (0.0, "NEATMutator.mutateNode only perturbs"),
    "SeedGenome.bias_max_value": (
        100.0,
        "our choice: NEAT4J is unbounded (NEATMutator.mutateNode:156-159); keeps b finite",
    ),
    "SeedGenome.bias_min_value": (-100.0, "see bias_max_value"),
    "SeedGenome.response_init_type": (
        "uniform",
        "an output's sigmoid factor sf is uniform [-1, 1) (NEATPopulation4J."
        "individualFromTemplate:80, nextPlusMinusOne; a hidden node's is drawn by "
        "SeedGenome.mutate_add_node)",
    ),
    "SeedGenome.response_init_mean": (0.0, "see response_init_type"),
    "SeedGenome.response_init_stdev": (0.5, "see response_init_type"),
    "SeedGenome.response_replace_rate": (0.0, "NEATMutator.mutateNode only perturbs"),
    "SeedGenome.response_max_value": (
        100.0,
        "our choice: NEAT4J only starts sf in [-1, 1]; its perturbation is unbounded "
        "(NEATMutator.mutateNode:151-153); keeps sf finite",
    ),
    "SeedGenome.response_min_value": (-100.0, "see response_max_value"),
    "SeedGenome.enabled_default": ("true", "NEATPopulation4J: links start enabled"),
    "SeedGenome.enabled_mutate_rate": (0.0, "NEATEvolution pToggleLink = 0"),
}


def _levels_text(levels: tuple) -> str:
    return " / ".join(str(v) for v in levels)


def _field(name: str, default, description: str):
    levels = LEVELS[name]
    return Field(
        default, description=f"{description} [levels {_levels_text(levels)}; paper appendix]"
    )


class NeatLearnerConfig(Section):
    """
    Seed 001's NEAT learner.

    The 21 parameters of the paper's appendix (defaults: mid levels; copyBest/keepBestEver as the
    seed's base setting, forage.conf: copyBest=1, keepBestEver=0).
    """

    type: Literal["neat"] = "neat"  # noqa: A003
    p_xover: float = _field(
        "p_xover", 0.20, "pXover: chance a child is made by crossover (else a copy of one parent)"
    )
    p_mutation: float = _field(
        "p_mutation",
        0.25,
        "pMutation: chance to mutate each link weight, node bias and node response",
    )
    p_weight_replaced: float = _field(
        "p_weight_replaced",
        0.25,
        "pWeightReplaced: share of weight mutations that replace the weight",
    )
    max_perturb: float = _field(
        "max_perturb",
        0.5,
        "maxPerturb: largest change of a weight/bias/response in one mutation (uniform)",
    )
    p_add_link: float = _field("p_add_link", 0.05, "pAddLink: chance per child to add a link")
    p_add_node: float = _field("p_add_node", 0.03, "pAddNode: chance per child to add a node")
    species_count: int = _field(
        "species_count", 6, "specieCount: target number of species (the threshold adapts)"
    )
    max_species_age: int = _field(
        "max_species_age",
        18,
        "maxSpecieAge: generations without improvement before a species dies",
    )
    excess_coeff: float = _field(
        "excess_coeff", 1.0, "excessCoeff: weight of excess genes in compatibility"
    )
    disjoint_coeff: float = _field(
        "disjoint_coeff", 1.0, "disjointCoeff: weight of disjoint genes in compatibility"
    )
    weight_coeff: float = _field(
        "weight_coeff", 0.4, "weightCoeff: weight of the mean weight difference in compatibility"
    )
    threshold: float = _field("threshold", 0.5, "threshold: initial compatibility threshold")
    threshold_change: float = _field(
        "threshold_change", 0.1, "thresholdChange: step of the threshold towards specieCount"
    )
    species_age_threshold: float = _field(
        "species_age_threshold",
        0.75,
        "specieAgeThreshold: fraction of maxSpecieAge after which a species is old",
    )
    species_youth_threshold: float = _field(
        "species_youth_threshold",
        0.25,
        "specieYouthThreshold: fraction of maxSpecieAge before which a species is young",
    )
    age_penalty: float = _field(
        "age_penalty", 0.7, "agePenalty: fitness multiplier for members of old species"
    )
    youth_boost: float = _field(
        "youth_boost", 1.25, "youthBoost: fitness multiplier for members of young species"
    )
    population_size: int = _field(
        "population_size", 60, "size: population size of one robot (k robots: size/k each)"
    )
    survival_threshold: float = _field(
        "survival_threshold", 0.45, "survialThreshold: top share of a species that can be parents"
    )
    copy_best: bool = _field(
        "copy_best", True, "copyBest: every species carries its best member over unchanged"
    )
    keep_best_ever: bool = _field(
        "keep_best_ever",
        False,
        "keepBestEver: the best individual so far is kept (cloned back; its species protected)",
    )
    library_overrides: dict[str, float | int | bool | str] = Field(
        default_factory=dict,
        description="neat-python keys not among the 21 parameters, as 'Section.key' (see "
                    "FIXED_KEYS); our extension",
    )

    @field_validator(*[n for n in LEVELS if not isinstance(LEVELS[n][0], bool)], mode="after")
    @classmethod
    def _on_a_level(cls, value, info):
        levels = tuple(sorted(LEVELS[info.field_name] + ORIGINAL_LEVELS.get(info.field_name, ())))
        if not any(math.isclose(value, level, rel_tol=0.0, abs_tol=1e-9) for level in levels):
            raise ValueError(
                f"{info.field_name} must be one of the seed's levels {_levels_text(levels)}, got "
                f"{value}"
            )
        return (
            type(levels[0])(value)
            if isinstance(value, float) and float(value).is_integer()
            else value
        )

    @field_validator("library_overrides", mode="after")
    @classmethod
    def _known_keys(cls, overrides):
        owned = {key: name for name, keys in LIBRARY_KEYS.items() for key in keys}
        for key in overrides:
            if key in owned:
                raise ValueError(
                    f"NEAT key {key!r} is set by the parameter {owned[key]!r}; change that instead"
                )
            if key not in FIXED_KEYS:
                raise ValueError(
                    f"unknown NEAT key {key!r}; allowed: {', '.join(sorted(FIXED_KEYS))}"
                )
        return overrides


def java_round(x: float) -> int:
    """``Math.round`` as the seed's Java code rounds (half up), not Python's half-to-even."""
    return int(math.floor(x + 0.5))


def robot_population_size(cfg: NeatLearnerConfig, robots: int) -> int:
    """
    Each robot's population.

    The one-robot size divided by the number of robots (paper Sec. 4).
    """
    if robots < 1 or cfg.population_size % robots:
        raise ConfigError(
            f"population_size {cfg.population_size} cannot be split evenly over {robots} robots "
            f"(paper Sec. 4 divides it by the number of robots)"
        )
    size = cfg.population_size // robots
    if size < 2:
        raise ConfigError(
            f"population_size {cfg.population_size} over {robots} robots leaves {size} per robot; "
            "need >= 2"
        )
    return size


def generations_for_budget(evaluations: int, cfg: NeatLearnerConfig) -> int:
    """
    Return the generations for an evaluation budget.

    Rounded up as the paper's 334 for size 60 (Sec. 4).
    """
    return math.ceil(evaluations / cfg.population_size)


def library_values(
    cfg: NeatLearnerConfig, num_inputs: int, num_outputs: int, pop_size: int
) -> dict[str, dict[str, object]]:
    """Every neat-python key by section: the 21 parameters' translation plus the fixed keys."""
    pm, wr = cfg.p_mutation, cfg.p_weight_replaced
    sections: dict[str, dict[str, object]] = {
        "NEAT": {},
        "SeedGenome": {},
        "SeedSpeciesSet": {},
        "SeedStagnation": {},
        "SeedReproduction": {},
    }
    fixed = {**{k: v for k, (v, _) in FIXED_KEYS.items()}, **cfg.library_overrides}
    for dotted, value in fixed.items():
        section, key = dotted.split(".", 1)
        sections[section][key] = value
    sections["NEAT"]["pop_size"] = pop_size
    g = sections["SeedGenome"]
    g.update(
        num_inputs=num_inputs,
        num_outputs=num_outputs,
        compatibility_excess_coefficient=cfg.excess_coeff,
        compatibility_disjoint_coefficient=cfg.disjoint_coeff,
        compatibility_weight_coefficient=cfg.weight_coeff,
        conn_add_prob=cfg.p_add_link,
        node_add_prob=cfg.p_add_node,
        # NEATMutator.mutateLink: with pMutation, replace with chance pWeightReplaced, else perturb
        weight_mutate_rate=pm * (1.0 - wr),
        weight_replace_rate=pm * wr,
        weight_mutate_power=cfg.max_perturb,
        # NEATEvolution.configureDescriptor: pMutateBias = pMutation, maxBiasPerturb = maxPerturb
        bias_mutate_rate=pm,
        bias_mutate_power=cfg.max_perturb,
        # NEATMutator.mutateNode: the sigmoid factor is perturbed with pMutation by ±maxPerturb
        response_mutate_rate=pm,
        response_mutate_power=cfg.max_perturb,
    )
    sections["SeedSpeciesSet"].update(
        compatibility_threshold=cfg.threshold,
        threshold_change=cfg.threshold_change,
        target_species_count=cfg.species_count,
    )
    sections["SeedStagnation"]["max_species_age"] = cfg.max_species_age
    sections["SeedReproduction"].update(
        survival_threshold=cfg.survival_threshold,
        crossover_prob=cfg.p_xover,
        copy_best=cfg.copy_best,
        keep_best_ever=cfg.keep_best_ever,
        species_age_threshold=java_round(cfg.max_species_age * cfg.species_age_threshold),
        species_youth_threshold=java_round(cfg.max_species_age * cfg.species_youth_threshold),
        age_penalty=cfg.age_penalty,
        youth_boost=cfg.youth_boost,
    )
    return sections


def config_text(cfg: NeatLearnerConfig, num_inputs: int, num_outputs: int, pop_size: int) -> str:
    """
    Return the neat-python configuration as INI text.

    What :func:`neat_config` parses; record it in bags.
    """
    lines = []
    for section, values in library_values(cfg, num_inputs, num_outputs, pop_size).items():
        lines.append(f"[{section}]")
        for key, value in values.items():
            if isinstance(value, bool):
                value = "true" if value else "false"
            elif isinstance(value, float):
                value = repr(value)
            lines.append(f"{key} = {value}")
        lines.append("")
    return "\n".join(lines)


def neat_config(
    cfg: NeatLearnerConfig, num_inputs: int, num_outputs: int, pop_size: int | None = None
) -> neat.Config:
    """
    Return a ``neat.Config`` with the seed's plug-in classes.

    Parsed by neat-python from generated text (:func:`config_from_text`); errors from the
    library (e.g. a bad override value) become ConfigError.
    """
    text = config_text(cfg, num_inputs, num_outputs, pop_size or cfg.population_size)
    return config_from_text(
        text, SeedGenome, SeedReproduction, SeedSpeciesSet, SeedStagnation, library_errors=True
    )


def config_from_text(
    text: str,
    genome_type,
    reproduction_type,
    species_set_type,
    stagnation_type,
    library_errors: bool = False,
) -> neat.Config:
    """
    Return the ``neat.Config`` that neat-python parses from INI ``text`` with the given classes.

    neat-python only reads files, so the text goes through a private temporary file that is
    removed at once. With ``library_errors``, what the library raises on parsing (e.g. a bad
    override value) becomes ConfigError.
    """
    fd, path = tempfile.mkstemp(prefix="neat-", suffix=".ini")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        try:
            return neat.Config(genome_type, reproduction_type, species_set_type, stagnation_type,
                               path)
        except (RuntimeError, NameError, ValueError, AssertionError) as err:
            if not library_errors:
                raise
            raise ConfigError(f"neat-python rejected the generated configuration: {err}") from err
    finally:
        os.unlink(path)


def _not_a_memome_learner(section, memome_space=None):
    """
    Refuse NEAT through the seed-000 engine's learner factory ``(section, memome_space)``.

    One memome improved by a (1+1) learner. NEAT is a population learner with its own loop
    (Algorithm 1), so ``learning.type: neat`` runs through the seed-001 study's own runner; the
    seed-000 engine asking for it gets this error.
    """
    raise ConfigError(
        "learning.type 'neat' is a population learner: run it with the seed-001 runner "
        "(thymio-adapt run seed001_...), not the seed-000 engine"
    )


register("learner", NeatLearnerConfig, _not_a_memome_learner)
