"""
Seed-002 (DLES) bags as typed runs: the records of ``adapt.dles`` and the validated experiment.

:func:`read_dles_run` turns what :func:`.bag.read_dles_bag` reads (plain
field mappings and the config YAML) into :class:`~.evolution.DlesEvaluation` /
:class:`~thymio_adapt.studies.seed002.evolution.DlesGenerationBest` records and a
:class:`~thymio_adapt.studies.seed002.experiment.DlesExperiment` (or the raw mapping, with
``config_error``, when the recorded YAML no longer validates). Used by the analysis, ``show`` and
the ROS node. May import yaml, the bags, ``adapt`` and the config.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from thymio_adapt.studies.seed002.evolution import DlesEvaluation, DlesGenerationBest
from thymio_adapt.studies.seed002.experiment import DlesExperiment, dles_experiment_from_dict
from thymio_adapt.bags.bagio import CONFIG_TOPIC, BagReadError
from thymio_adapt.studies.seed002.bag import read_dles_bag
from thymio_adapt.config import ConfigError
from thymio_adapt.config.safe_yaml import YamlError, load_text


@dataclass
class DlesRun:
    """One DLES bag; ``evaluations`` and ``bests`` in record order."""

    path: Path
    config: DlesExperiment | dict[str, Any]
    config_yaml: str
    evaluations: list[DlesEvaluation] = field(default_factory=list)
    bests: list[DlesGenerationBest] = field(default_factory=list)
    config_error: str | None = None
    #: records left out because their JSON could not be read, by topic (bag.read_dles_bag)
    rejected: dict[str, int] = field(default_factory=dict)

    @property
    def name(self) -> str:
        c = self.config
        return (
            c.name if isinstance(c, DlesExperiment) else str((c or {}).get("name", self.path.name))
        )

    @property
    def dles(self) -> dict[str, Any]:
        """
        Return the run's DLES settings as a plain mapping.

        Also for a config that failed to validate.
        """
        c = self.config
        return (
            c.dles.model_dump(mode="json")
            if isinstance(c, DlesExperiment)
            else dict((c or {}).get("dles") or {})
        )

    @property
    def generations(self) -> int:
        return len(self.bests)


def parse_config(path: Path, text: str) -> tuple[DlesExperiment | dict[str, Any], str | None]:
    try:
        data = load_text(text) or {}
    except YamlError as exc:
        raise BagReadError(f"{path}: the {CONFIG_TOPIC} message: {exc}") from None
    if not isinstance(data, dict):
        raise BagReadError(f"{path}: the {CONFIG_TOPIC} message is not a YAML mapping")
    try:
        return dles_experiment_from_dict(data, source=f"{path} {CONFIG_TOPIC}"), None
    except ConfigError as exc:
        return data, str(exc)


def read_dles_run(path: str | Path) -> DlesRun:
    """
    Read one DLES bag.

    Errors: :class:`~thymio_adapt.bags.bagio.BagReadError`, naming the path.
    """
    content = read_dles_bag(path)
    config, error = parse_config(content.path, content.config_yaml)
    return DlesRun(
        content.path,
        config,
        content.config_yaml,
        [DlesEvaluation(**e) for e in content.evaluations],
        [DlesGenerationBest(**b) for b in content.bests],
        error,
        dict(content.rejected),
    )


__all__ = ["DlesRun", "parse_config", "read_dles_run"]
