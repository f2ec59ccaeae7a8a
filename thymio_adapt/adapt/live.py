"""
Live parameter changes: what a running engine was told to change, when, and how to replay it.

``ros2 param set`` on an engine's live fields (:data:`LIVE`: ``social.threshold``, the learner's
step-size bounds, ...) acts at the end of the evaluation in progress. Each change is kept as a
:class:`ParamChange` -- the robot, the index of that evaluation, the field, its old and new value
-- on the bag topic ``/experiment/param_changes`` and in the bag's metadata, so
that ``thymio-adapt rerun`` applies the same change at the same boundary (:class:`LiveSchedule`)
and the run repeats record for record.

May import the config and :mod:`thymio_adapt.records` (where :class:`ParamChange` lives, for the
bags).
"""

from __future__ import annotations

from collections import defaultdict

from thymio_adapt.config import ConfigError, ExperimentConfig, config_from_dict
from thymio_adapt.records import LIVE, ParamChange

__all__ = ["LIVE", "LiveSchedule", "ParamChange", "apply_live", "field_value", "with_field"]


def with_field(cfg: ExperimentConfig, name: str, value) -> ExperimentConfig:
    """Return ``cfg`` with dotted field ``name`` set to ``value``, validated (ConfigError)."""
    data = cfg.to_dict()
    cursor = data
    *parents, leaf = name.split(".")
    for p in parents:
        cursor = cursor[p]
    cursor[leaf] = value
    return config_from_dict(data, source=f"live change of {name}")


def apply_live(engine, cfg: ExperimentConfig) -> None:
    """
    Give a running engine the live sections of ``cfg`` (its learner and social policy).

    The engine reads them at evaluation boundaries only, so they act from the end of the
    evaluation in progress.
    """
    parts = engine.parts
    parts.learning = cfg.learning
    if hasattr(parts.learner, "cfg"):
        parts.learner.cfg = cfg.learning
    parts.social.cfg = cfg.social


def field_value(cfg: ExperimentConfig, name: str):
    obj = cfg
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


class LiveSchedule:
    """Changes to replay, by (robot, evaluation), in the order they were made."""

    def __init__(self, changes=()):
        self.changes = list(changes)
        self._due: dict[tuple[str, int], list[ParamChange]] = defaultdict(list)
        for c in self.changes:
            self._due[(c.robot, c.evaluation)].append(c)

    def __len__(self) -> int:
        return len(self.changes)

    def apply(self, robot: str, engine, cfg: ExperimentConfig) -> tuple[ExperimentConfig, list]:
        """
        Apply the changes due for ``robot`` before the end of its evaluation in progress.

        Returns the robot's new configuration and the changes applied (ConfigError when one no
        longer validates).
        """
        due = self._due.get((robot, engine.evaluations), [])
        for c in due:
            try:
                cfg = with_field(cfg, c.name, c.new)
            except ConfigError as exc:
                raise ConfigError(f"replaying {c}: {exc}") from None
        if due:
            apply_live(engine, cfg)
        return cfg, due
