"""
One validated configuration for a whole experiment; defaults are seed 000's parameter table.

Load with :func:`load_config` (YAML file + ``key=value`` overrides). Any unknown key, wrong type or
out-of-range value raises :class:`ConfigError` naming the dotted field and what is allowed, before
anything runs.

The fixed sections (timing, social, evolution) are here; the plug-in sections -- ``world``
(by ``backend``), ``task`` (by ``name``), ``learning`` (by ``type``), ``controller`` (by ``type``)
-- are discriminated unions of whatever is registered (:mod:`.registry` says how a new plug-in
registers its section model and factory). Numbers come from the seed paper (000) unless a
description says otherwise.

May import pydantic, yaml, :mod:`thymio_adapt.robots` and the plug-in modules it loads by name.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, Union

import yaml
from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator
from pydantic.fields import FieldInfo

from thymio_adapt.config.base import ConfigError, Section
from thymio_adapt.config.registry import (
    KINDS,
    PLUGINS_ENV,
    PluginKind,
    _on_change,
    choices,
    entry,
    load_plugins,
    register,
    unregister,
)


class TimingConfig(Section):
    """Evaluation timing (seed: 10.25 s = 1.5 s recovery + 8.75 s measured, at 0.05 s steps)."""

    control_period: float = Field(
        0.05,
        ge=0.001,
        le=1.0,
        description="controller step [s], 0.001..1 (our "
        "bounds: a Thymio reads its sensors at 10-100 Hz); ASSUMPTION 20 Hz: "
        "the paper gives only 1.5 s + 8.75 s; the original code runs tau=30 + "
        "evaltime=175 steps (example_parameters_original_code_ICES.py:36-37) with "
        "TIME_STEP = 0.05 s (algorithm/classes.py of the same repository)",
    )
    recovery_steps: int = Field(
        30,
        ge=0,
        le=10_000,
        description="unmeasured steps before each evaluation "
        "(seed: 1.5 s; original code: tau = 30)",
    )
    evaluation_steps: int = Field(
        175,
        ge=1,
        le=100_000,
        description="measured steps per evaluation "
        "(seed: 8.75 s; original code: evaltime = 175)",
    )
    clocks: Literal["lockstep", "phase_offsets"] = Field(
        "lockstep",
        description="robot clocks: lockstep = every robot's evaluation boundary at the same "
                    "instant (broadcasts of one instant are read at the next boundary); "
                    "phase_offsets = each robot's boundaries shifted by its own phase (uniform "
                    "over an evaluation period, seeded) plus a per-boundary jitter, as "
                    "independently started robots run (original_code_ICES.py: no shared clock); "
                    "a broadcast is read at the first boundary after it was sent. Batch runner "
                    "only: the ROS graph's lock-step tick cannot wait for same-instant broadcasts "
                    "of unknown number",
    )
    clock_jitter: float = Field(
        0.05,
        ge=0.0,
        le=1.0,
        description="sd of each boundary's jitter around the robot's phase, as a fraction of "
                    "an evaluation period (clocks: phase_offsets; ASSUMPTION: Wi-Fi latency and "
                    "scheduling on the robots' Raspberry Pis)",
    )


class SocialConfig(Section):
    """Social learning: memome broadcasts above a threshold, LIFO store, recombination."""

    enabled: bool = Field(True, description="broadcast memomes and learn from received ones")
    rate: float = Field(
        0.3, ge=0.0, le=1.0, description="chance a learning step is social (seed: 0.3)"
    )
    threshold: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="fraction of max fitness to exceed before "
        "broadcasting (seed: 0, 0.3, 0.75)",
    )
    store_size: int = Field(
        20, ge=1, le=10_000, description="memomes kept, last in first out (seed: 20)"
    )
    full_store: Literal["ignore_new", "evict_oldest"] = Field(
        "ignore_new",
        description="a full memome store ignores new arrivals (original code: "
        "original_code_ICES.py:703-706; the paper is silent) or evicts its oldest entry (an "
        "alternative kept for comparison)",
    )
    inbox_read: Literal["half_drain", "all"] = Field(
        "half_drain",
        description="what a boundary reads of the inbox: half_drain = the oldest ceil(n/2) of "
                    "the n broadcasts that arrived, the rest wait for the next boundary (the "
                    "original code: Inbox.popAll pops the list it iterates over, "
                    "original_code_ICES.py:116-124; the paper is silent); all = every one "
                    "(an alternative kept for comparison)",
    )
    message_loss: float = Field(
        0.0,
        ge=0.0,
        lt=1.0,
        description="chance that a broadcast misses a receiver, independently per receiver and "
                    "message (our choice: the paper gives no figure; 0 = a lossless channel)",
    )
    delivery_order: Literal["random", "sender"] = Field(
        "random",
        description="order in which a robot takes in the broadcasts of one instant: random = its "
                    "own seeded permutation of the senders (our choice, modelling the real "
                    "robots' shared inbox filled in network arrival order, "
                    "original_code_ICES.py:105-124, 687); sender = sender-name order for every "
                    "robot (an alternative kept for comparison)",
    )


class EvolutionConfig(Section):
    """Genome evolution and what a new individual inherits."""

    enabled: bool = Field(
        False, description="evolve the genome (the active-sensor mask in seed 000)"
    )
    lifetime: int = Field(
        100, ge=1, le=1_000_000, description="evaluations per individual (seed: 100)"
    )
    inactive_chance: float = Field(
        0.3, ge=0.0, le=1.0, description="chance a sensor starts inactive (seed: 0.3)"
    )
    tournament_size: int = Field(
        2, ge=1, le=100, description="genomes drawn per tournament (seed: 2)"
    )
    mutation_rate: float = Field(
        0.05, ge=0.0, le=1.0, description="bit-flip chance per sensor (seed: 0.05)"
    )
    store_size: int = Field(
        5,
        ge=1,
        le=128,
        description="unique genomes kept (seed paper: 5; "
        "example_parameters_original_code_ICES.py:22 has 7)",
    )
    genome_store: Literal["current_generation", "original_slots", "every_arrival"] = Field(
        "current_generation",
        description="which genomes the tournament sees: current_generation = the paper's store "
                    "(III-F): genomes of the senders' current individuals (a broadcast from a "
                    "generation before the receiver's own is not stored), each with the last "
                    "fitness heard, updated also when the store is full; original_slots = the "
                    "original code as it ran (original_code_ICES.py:530, 579, 691-701): "
                    "store_size slots keep their genomes across generations, an arrival matching "
                    "a stale slot updates it and stays out of the tournament, a full store "
                    "ignores every arrival (with store_size 7, "
                    "example_parameters_original_code_ICES.py:22); every_arrival = every "
                    "arrival in the store, full_store applying to updates too (an alternative "
                    "kept for comparison: "
                    "previous-generation genomes fill it at the boundary)",
    )
    full_store: Literal["ignore_new", "evict_oldest"] = Field(
        "ignore_new",
        description="a full genome store ignores new genomes (original code: "
                    "original_code_ICES.py:691-701; under genome_store every_arrival fitness "
                    "updates too), or a new genome evicts the one heard of longest ago (an "
                    "alternative kept for comparison); not used by genome_store original_slots",
    )
    tournament_replacement: bool = Field(
        True,
        description="tournament draws with replacement, ties to the first drawn (original code: "
        "original_code_ICES.py:556-560); false: distinct entries (an alternative kept for "
        "comparison)",
    )
    empty_store: Literal["random_genome", "mutate_own"] = Field(
        "random_genome",
        description="child genome when the store is empty: a fresh random genome (original "
        "code: original_code_ICES.py:544-550) or the own genome bit-flipped (an alternative kept "
        "for comparison)",
    )
    clear_memome_store: bool = Field(
        True,
        description="empty the memome store too when a new genome starts (original code: "
        "original_code_ICES.py:580; the paper names only the genome store; false = an "
        "alternative kept for comparison)",
    )
    boundary_genomes: Literal["new_store", "old_store"] = Field(
        "new_store",
        description="broadcasts sent at the instant a robot starts a new individual enter its "
                    "new, emptied stores (original code: it reads its inbox right after its own "
                    "send, original_code_ICES.py:676-687, then empties the stores, :579-580) or "
                    "are dropped as if read before the clearing",
    )
    initial_evaluation: Literal["uncounted", "counted"] = Field(
        "uncounted",
        description="an individual's first evaluation (also without evolution: the run's one "
                    "individual) is outside its lifetime: not in the budget 'evaluations' nor in "
                    "the age, no fitness record, no broadcast, no inbox read after it (original "
                    "code: original_code_ICES.py:597-606, 673; a learning run is 201 evaluations, "
                    "an evolution run 8 x 101); counted = an alternative kept for comparison",
    )
    genome: Literal["sensor_mask"] = Field(
        "sensor_mask", description="genome type (adapt.genome registry)"
    )
    inheritance: Literal["none", "baldwinian", "lamarckian"] = Field(
        "none",
        description="what a new individual's memome starts from: none = random (seed 000), "
        "baldwinian = the parent's inherited memome, lamarckian = the parent's learned memome",
    )


_UNION_DOCS = {
    "world": "simulated world, chosen by 'backend'",
    "task": "what is rewarded, chosen by 'name'",
    "learning": "individual learner and re-evaluation, chosen by 'type'",
    "controller": "the robot's controller, chosen by 'type'",
}


class ExperimentConfig(Section):
    """Everything a run needs. ``evaluations`` is each robot's evaluation budget."""

    name: str = Field(
        "experiment",
        min_length=1,
        max_length=200,
        pattern=r"^[A-Za-z0-9_.\-]+$",
        description="variant name (bags and figures are grouped by it)",
    )
    robots: int = Field(6, ge=1, le=64, description="robots in the swarm (seed: 6)")
    evaluations: int = Field(200, ge=1, le=1_000_000, description="evaluations per robot")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="fixes every random draw of the run")
    repetitions: int = Field(1, ge=1, le=1000, description="runs with seeds seed, seed+1, ...")
    robot: str = Field("thymio", description="robot model (thymio_adapt.robots registry)")
    timing: TimingConfig = TimingConfig()
    controller: Section = Field(None, description=_UNION_DOCS["controller"])  # rebuilt below
    learning: Section = Field(None, description=_UNION_DOCS["learning"])
    social: SocialConfig = SocialConfig()
    evolution: EvolutionConfig = EvolutionConfig()
    task: Section = Field(None, description=_UNION_DOCS["task"])
    world: Section = Field(None, description=_UNION_DOCS["world"])

    @model_validator(mode="before")
    @classmethod
    def _default_discriminators(cls, data: Any) -> Any:
        """Give a plug-in section without its discriminator the kind's default variant."""
        if isinstance(data, dict):
            for pk in KINDS.values():
                sec = data.get(pk.field)
                if isinstance(sec, dict) and pk.discriminator not in sec:
                    data = {**data, pk.field: {pk.discriminator: pk.default, **sec}}
        return data

    @model_validator(mode="after")
    def _task_and_world_agree(self) -> "ExperimentConfig":
        """Let a task that sets its world up refuse world settings it would ignore."""
        check = getattr(self.task, "check_world", None)
        if check is not None:
            check(self.world)
        return self

    @field_validator("robot")
    @classmethod
    def _known_robot(cls, v: str) -> str:
        from thymio_adapt.robots import robot_names

        if v not in robot_names():
            raise ValueError(f"unknown robot {v!r}; allowed: {', '.join(robot_names())}")
        return v

    @property
    def evaluation_seconds(self) -> float:
        return (
            self.timing.recovery_steps + self.timing.evaluation_steps
        ) * self.timing.control_period

    def robot_model(self):
        """Return the :class:`~thymio_adapt.robots.RobotModel` named by ``robot``."""
        from thymio_adapt.robots import robot_model

        return robot_model(self.robot)

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def _rebuild(pk: PluginKind) -> None:
    """Make ``ExperimentConfig.<pk.field>`` the union of the registered variants (in place)."""
    if pk.default not in pk.sections:
        return
    members = tuple(pk.sections.values())
    ann = (
        members[0]
        if len(members) == 1
        else Annotated[Union[members], Field(discriminator=pk.discriminator)]
    )
    info = FieldInfo.from_annotated_attribute(
        Annotated[ann, Field(description=_UNION_DOCS[pk.field])], pk.sections[pk.default]()
    )
    ExperimentConfig.model_fields[pk.field] = info
    ExperimentConfig.model_rebuild(force=True)


def union_variants(field_name: str) -> tuple[PluginKind, dict[str, type[Section]]] | None:
    """
    Return (plug-in kind, {key: section}) for a plug-in union field.

    (plug-in kind, {key: section}) when ``field_name`` of ExperimentConfig is a plug-in union.
    """
    for pk in KINDS.values():
        if pk.field == field_name:
            return pk, pk.sections
    return None


def format_validation_error(
    err: ValidationError, source: str, root: type[BaseModel] | None = None, prefix: str = ""
) -> str:
    """
    Return a configuration's validation errors, one line each, bounded whatever the input.

    Every configuration root (``root``: its model, default :class:`ExperimentConfig`; a study's
    own root passes its own) words its errors through here: the dotted field (``prefix`` before
    it), what is wrong, the allowed keys of an unknown one, the kind of a wrong value but never
    a file's text, and a model rule's "field: message" under that field.
    """
    from thymio_adapt.config.safe_yaml import is_name, short_repr

    root = root or ExperimentConfig
    lines = [f"invalid configuration ({str(source)[:300]}):"]
    hidden = 0
    for e in err.errors():
        loc, parent = _resolve(e["loc"], root)
        if not all(is_name(p) for p in loc):  # not a key of a config file: its text, unshown
            hidden += 1
            continue
        field = prefix + ".".join(str(p) for p in loc) if loc else "(top level)"
        msg = e["msg"]
        if e["type"] == "value_error":  # a model rule: "field: what is wrong", or a sentence
            msg = msg.removeprefix("Value error, ")
            head, sep, rest = msg.partition(": ")
            if sep and head.isidentifier():
                field = f"{field}.{head}" if loc else prefix + head
                msg = rest
        elif e["type"] == "extra_forbidden":
            msg = "unknown key"
            if parent is not None:
                msg += f"; allowed: {', '.join(parent.model_fields)}"
        elif e["type"] in ("union_tag_invalid", "union_tag_not_found"):
            hit = union_variants(str(loc[-1])) if loc else None
            if hit:
                pk, variants = hit
                msg = f"must be one of: {', '.join(variants)}"
                field += f".{pk.discriminator}"
                if isinstance(e.get("input"), dict) and pk.discriminator in e["input"]:
                    msg += f" (got {short_repr(e['input'][pk.discriminator])})"
        elif "input" in e and e["type"] not in ("missing",):
            kind = type(e["input"]).__name__
            article = "an" if kind[:1] in "aeiou" else "a"
            msg += f" (got {article} {kind})"  # the kind, never the file's text
        lines.append(f"  {field[:200]}: {msg[:600]}")
    if len(lines) > 21:
        lines = lines[:21] + [f"  ... and {len(lines) - 21} more errors"]
    if hidden:
        lines.append(f"  {hidden} key(s) that are not names (not shown): is it a config file?")
    return "\n".join(lines)


def _resolve(loc, root: type[BaseModel]) -> tuple[list, type[BaseModel] | None]:
    """
    Return the error location without the union tag pydantic inserts after a plug-in field.

    And the section model that holds its last key.
    """
    parts = [str(p) for p in loc]
    out: list = []
    i = 0
    while i < len(parts):
        out.append(loc[i])
        hit = union_variants(parts[i]) if len(out) == 1 and root is ExperimentConfig else None
        if hit and i + 1 < len(parts) and parts[i + 1] in hit[1]:
            i += 2
            continue
        i += 1
    return out, _model_at(out[:-1], loc, root)


def _model_at(path: list, loc, root: type[BaseModel]) -> type[BaseModel] | None:
    model: type[BaseModel] = root
    tags = [str(p) for p in loc]
    for part in path:
        part = str(part)
        hit = union_variants(part) if model is ExperimentConfig else None
        if hit:
            _, variants = hit
            idx = tags.index(part)
            tag = tags[idx + 1] if idx + 1 < len(tags) else None
            if tag in variants:
                model = variants[tag]
                continue
            return None
        info = model.model_fields.get(part)
        if info is None or not (
            isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel)
        ):
            return None
        model = info.annotation
    return model


def parse_override(text: str) -> tuple[list[str], Any]:
    """
    Split ``a.b=value`` into (['a', 'b'], value).

    The value is read as YAML (so 0.3, true, x).
    """
    if "=" not in text:
        raise ConfigError(f"override {text!r}: expected key=value, e.g. social.threshold=0.75")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not p for p in key.split(".")):
        raise ConfigError(f"override {text!r}: empty key")
    from thymio_adapt.config.safe_yaml import YamlError, load_text, short_repr

    try:
        value = load_text(raw) if raw.strip() else ""
    except YamlError as exc:
        raise ConfigError(f"override {short_repr(text)}: value is {exc}") from None
    return key.split("."), value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    data = copy.deepcopy(data)
    for text in overrides:
        path, value = parse_override(text)
        node = data
        for i, part in enumerate(path[:-1]):
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"override {text!r}: {'.'.join(path[: i + 1])} is not a section")
            node = nxt
        node[path[-1]] = value
    return data


M = TypeVar("M", bound=BaseModel)


def validate_mapping(
    root: type[M], data: Any, overrides: list[str] | None = None, source: str = "dict"
) -> M:
    """
    Validate a configuration mapping (plus ``key=value`` overrides) into ``root``.

    The one way every configuration root is read: a mapping at the top, the overrides applied,
    errors as one :class:`ConfigError` (:func:`format_validation_error`).
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"invalid configuration ({source}): top level must be a mapping, got "
            f"{type(data).__name__}"
        )
    data = apply_overrides(data, overrides or [])
    try:
        return root.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(err, source, root)) from None


def config_from_dict(
    data: Any, overrides: list[str] | None = None, source: str = "dict"
) -> ExperimentConfig:
    return validate_mapping(ExperimentConfig, data, overrides, source)


def read_yaml(path: str | Path) -> Any:
    """
    Return a configuration file's YAML, with bounded size, aliases and nesting, no duplicate keys.

    UTF-8 only (:mod:`.safe_yaml`); any problem is a short ConfigError.
    """
    from thymio_adapt.config.safe_yaml import YamlError, load_file

    try:
        return load_file(path)
    except YamlError as exc:
        text = str(exc)
        raise ConfigError(
            text if text.startswith("cannot read") else f"configuration {path}: {text}"
        ) from None


def load_config(
    path: str | Path | None = None, overrides: list[str] | None = None
) -> ExperimentConfig:
    """Read a YAML experiment file (or the defaults when ``path`` is None) and apply overrides."""
    data = read_yaml(path) if path is not None else {}
    return config_from_dict(data, overrides, source=str(path) if path else "defaults")


_on_change.append(_rebuild)
load_plugins()
for _pk in KINDS.values():
    if _pk.default not in _pk.sections:
        raise ImportError(f"no default {_pk.kind} plug-in {_pk.default!r} registered")

__all__ = [
    "format_validation_error",
    "validate_mapping",
    "ConfigError",
    "EvolutionConfig",
    "ExperimentConfig",
    "PLUGINS_ENV",
    "Section",
    "SocialConfig",
    "TimingConfig",
    "apply_overrides",
    "choices",
    "config_from_dict",
    "entry",
    "load_config",
    "load_plugins",
    "parse_override",
    "read_yaml",
    "register",
    "unregister",
]
