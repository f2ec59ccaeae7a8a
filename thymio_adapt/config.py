"""One validated configuration for a whole experiment; defaults are seed 000's parameter table.

Load with :func:`load_config` (YAML file + ``key=value`` overrides). Any unknown key, wrong type or
out-of-range value raises :class:`ConfigError` naming the dotted field and what is allowed, before
anything runs.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the field and the allowed values."""


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class TimingConfig(Section):
    """Evaluation timing (seed: 10.25 s = 1.5 s recovery + 8.75 s measured, at 0.05 s steps)."""

    control_period: float = Field(0.05, gt=0.0, le=1.0, description="controller step [s]")
    recovery_steps: int = Field(30, ge=0, le=10_000, description="unmeasured steps before each evaluation")
    evaluation_steps: int = Field(175, ge=1, le=100_000, description="measured steps per evaluation")


class ControllerConfig(Section):
    """Perceptron controller m = m_max·tanh(Σ w·s), s = (v − offset)/scale."""

    max_speed: float = Field(300.0, gt=0.0, le=500.0, description="m_max in Thymio units (hardware max 500)")
    weight_range: float = Field(4.0, gt=0.0, le=100.0, description="weights lie in [-r, r]")
    sensor_offset: float = Field(2250.0, ge=0.0, le=5000.0)
    sensor_scale: float = Field(2250.0, gt=0.0, le=5000.0)


class LearningConfig(Section):
    """(1+1)-ES individual learning and re-evaluation."""

    sigma_initial: float = Field(1.0, gt=0.0, le=100.0)
    sigma_min: float = Field(0.01, gt=0.0, le=100.0)
    sigma_max: float = Field(4.0, gt=0.0, le=100.0)
    reevaluation_rate: float = Field(0.2, ge=0.0, le=1.0, description="chance the current memome is re-evaluated")
    reevaluation_weight: float = Field(0.8, ge=0.0, le=1.0, description="weight of the old fitness")

    @model_validator(mode="after")
    def _sigma_order(self):
        if not self.sigma_min <= self.sigma_initial <= self.sigma_max:
            raise ValueError(
                f"need sigma_min <= sigma_initial <= sigma_max, got {self.sigma_min}, "
                f"{self.sigma_initial}, {self.sigma_max}"
            )
        return self


class SocialConfig(Section):
    """Social learning: memome broadcasts above a threshold, LIFO store, recombination."""

    enabled: bool = True
    rate: float = Field(0.3, ge=0.0, le=1.0, description="chance a learning step is social")
    threshold: float = Field(0.0, ge=0.0, le=1.0, description="fraction of max fitness to exceed before broadcasting")
    store_size: int = Field(20, ge=1, le=10_000)


class EvolutionConfig(Section):
    """Genome (active-sensor mask) evolution."""

    enabled: bool = False
    lifetime: int = Field(100, ge=1, le=1_000_000, description="evaluations per individual")
    inactive_chance: float = Field(0.3, ge=0.0, le=1.0, description="chance a sensor starts inactive")
    tournament_size: int = Field(2, ge=1, le=100)
    mutation_rate: float = Field(0.05, ge=0.0, le=1.0, description="bit-flip chance per sensor")
    store_size: int = Field(5, ge=1, le=128, description="unique genomes kept")


class TaskConfig(Section):
    """Obstacle-avoidance fitness f = Σ s_trans·(1 − s_rot)·(1 − v_sens)."""

    name: Literal["obstacle_avoidance"] = "obstacle_avoidance"
    max_fitness: float = Field(105_000.0, gt=0.0, le=1e9, description="theoretical maximum (2·m_max·steps)")
    sensor_max: float = Field(4500.0, gt=0.0, le=10_000.0, description="raw reading mapped to v_sens = 1")


class WorldConfig(Section):
    """Simulated arena."""

    backend: Literal["pybullet"] = "pybullet"
    arena: Literal["seed000"] = "seed000"
    physics_substeps: int = Field(2, ge=1, le=50, description="physics steps per control period")
    sensor_period: float = Field(0.1, gt=0.0, le=1.0, description="prox.horizontal refresh [s] (Thymio: 0.1)")
    sensing: Literal["analytic", "raytest"] = "analytic"
    ir_noise_sd: float = Field(10.0, ge=0.0, le=1000.0, description="Gaussian noise on IR readings [units]")
    body_shape: Literal["sphere", "cylinder"] = Field(
        "sphere", description="robot collision shape; same disc in plan view, sphere contacts are cheaper"
    )


class ExperimentConfig(Section):
    """Everything a run needs. ``evaluations`` is each robot's evaluation budget."""

    name: str = Field("experiment", min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.\-]+$")
    robots: int = Field(6, ge=1, le=64)
    evaluations: int = Field(200, ge=1, le=1_000_000, description="evaluations per robot")
    seed: int = Field(0, ge=0, le=2**32 - 1)
    repetitions: int = Field(1, ge=1, le=1000)
    timing: TimingConfig = TimingConfig()
    controller: ControllerConfig = ControllerConfig()
    learning: LearningConfig = LearningConfig()
    social: SocialConfig = SocialConfig()
    evolution: EvolutionConfig = EvolutionConfig()
    task: TaskConfig = TaskConfig()
    world: WorldConfig = WorldConfig()

    @property
    def evaluation_seconds(self) -> float:
        return (self.timing.recovery_steps + self.timing.evaluation_steps) * self.timing.control_period

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def _format_error(err: ValidationError, source: str) -> str:
    lines = [f"invalid configuration ({source}):"]
    for e in err.errors():
        field = ".".join(str(p) for p in e["loc"]) or "(top level)"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
            parent = _section_model(e["loc"][:-1])
            if parent is not None:
                msg += f"; allowed: {', '.join(parent.model_fields)}"
        elif "input" in e and e["type"] not in ("missing",):
            msg += f" (got {e['input']!r})"
        lines.append(f"  {field}: {msg}")
    return "\n".join(lines)


def _section_model(loc) -> type[BaseModel] | None:
    model: type[BaseModel] = ExperimentConfig
    for part in loc:
        info = model.model_fields.get(str(part))
        if info is None or not (isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel)):
            return None
        model = info.annotation
    return model


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``a.b=value`` into (['a', 'b'], value); the value is read as YAML (so 0.3, true, x)."""
    if "=" not in text:
        raise ConfigError(f"override {text!r}: expected key=value, e.g. social.threshold=0.75")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not p for p in key.split(".")):
        raise ConfigError(f"override {text!r}: empty key")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise ConfigError(f"override {text!r}: value is not valid YAML: {exc}") from None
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


def config_from_dict(data: Any, overrides: list[str] | None = None, source: str = "dict") -> ExperimentConfig:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"invalid configuration ({source}): top level must be a mapping, got {type(data).__name__}")
    data = apply_overrides(data, overrides or [])
    try:
        return ExperimentConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_error(err, source)) from None


def read_yaml(path: str | Path) -> Any:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read configuration {path}: {exc.strerror or exc}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"configuration {path} is not valid YAML: {exc}") from None


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> ExperimentConfig:
    """Read a YAML experiment file (or the defaults when ``path`` is None) and apply overrides."""
    data = read_yaml(path) if path is not None else {}
    return config_from_dict(data, overrides, source=str(path) if path else "defaults")
