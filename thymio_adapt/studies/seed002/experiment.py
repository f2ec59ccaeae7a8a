"""
One seed-002 experiment as a configuration file.

A name, a seed, repetitions and a ``dles`` section.

An experiment YAML of seed 002 is recognised by its ``dles`` section (or ``kind: dles``)::

    name: seed002_escape_amphitheatre_lamarckian
    seed: 0
    repetitions: 20          # P Sec. V: 20 replicates (5 in the ablation)
    dles:
      variant: lamarckian
      arena: escape_amphitheatre
      budget: setup1         # or {outer_population: .., outer_generations: .., ...}

Repetition r runs with seed + r. Validation errors name the dotted field (``dles.budget.
outer_population``) and what is allowed, as :class:`~thymio_adapt.config.ConfigError`, before
anything runs. May import pydantic, yaml, the project's ``config`` and :mod:`.config`.
"""

from __future__ import annotations

from typing import Any, Literal

import yaml
from pydantic import Field

from thymio_adapt.config import Section, validate_mapping

from thymio_adapt.studies.seed002.config import DlesConfig

KIND = "dles"
#: P Sec. I: evolution only / learning, controller not inherited / learning, controller inherited
VARIANT_LABELS = {
    "evolution_only": "evolution only",
    "baldwinian": "Baldwinian (not inherited)",
    "lamarckian": "Lamarckian (inherited)",
}


class DlesExperiment(Section):
    """Everything a seed-002 run needs: the DLES settings plus name, seed and repetitions."""

    kind: Literal["dles"] = Field(
        KIND, description="experiment kind: seed 002 (dual-loop evolution)"
    )
    name: str = Field(
        "dles",
        min_length=1,
        max_length=200,
        pattern=r"^[A-Za-z0-9_.\-]+$",
        description="variant name (bags and figures are grouped by it)",
    )
    label: str = Field(
        "",
        max_length=200,
        description="readable label for legends (default: from variant, " "arena and budget)",
    )
    seed: int = Field(0, ge=0, le=2**32 - 1, description="fixes every random draw of the run")
    repetitions: int = Field(
        20,
        ge=1,
        le=1000,
        description="P Sec. V: 20 replicates (5 in the ablation); "
        "repetition r runs with seed + r",
    )
    dles: DlesConfig = Field(
        DlesConfig(), description="the DLES settings (studies/seed002/config.py)"
    )

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

    def repetition(self, r: int) -> "DlesExperiment":
        """Return repetition ``r``: seed + r, a single repetition, so its bag re-runs alone."""
        return self.model_copy(update={"seed": self.seed + r, "repetitions": 1})


def is_dles_data(data: Any) -> bool:
    """Whether a parsed YAML mapping is a seed-002 experiment."""
    return isinstance(data, dict) and (data.get("kind") == KIND or "dles" in data)


def dles_experiment_from_dict(
    data: Any, overrides: list[str] | None = None, source: str = "dict"
) -> DlesExperiment:
    """Validate a mapping (plus ``key=value`` overrides, e.g. ``dles.budget=setup3``)."""
    return validate_mapping(DlesExperiment, data, overrides, source)


def dles_label(exp: DlesExperiment | dict) -> str:
    """
    Readable label.

    The explicit one, else 'Lamarckian (escape amphitheatre)' plus the budget when it is not Table
    I's.
    """
    d = exp.to_dict() if isinstance(exp, DlesExperiment) else dict(exp or {})
    if str(d.get("label") or "").strip():
        return str(d["label"]).strip()
    dl = d.get("dles") or {}
    variant = VARIANT_LABELS.get(dl.get("variant"), str(dl.get("variant", "?")))
    text = f"{variant}, {str(dl.get('arena', '?')).replace('_', ' ')}"
    b = dl.get("budget") or {}
    default = DlesConfig().budget.model_dump()
    if isinstance(b, dict) and b and b != default:
        text += (
            f", budget {b.get('outer_population')}/{b.get('outer_generations')}/"
            f"{b.get('inner_population')}/{b.get('inner_generations')}"
        )
    return text


__all__ = ["DlesExperiment", "dles_experiment_from_dict", "dles_label", "is_dles_data", "KIND"]
