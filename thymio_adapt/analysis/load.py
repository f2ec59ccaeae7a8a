"""Find and read bags and group them by variant (``config.name``); one bag = one repetition."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from thymio_adapt.bags.bagio import BagReadError, RunData, find_bags, read_run
from thymio_adapt.config import ExperimentConfig


class AnalysisError(RuntimeError):
    """Nothing (usable) to analyse."""


def _section(config: Any, name: str) -> dict[str, Any]:
    sec = config.get(name) if isinstance(config, dict) else None
    return sec if isinstance(sec, dict) else {}


def variant_name(config: ExperimentConfig | dict[str, Any]) -> str:
    """
    Return the variant a run belongs to.

    ``config.name`` (also from a raw, non-validating mapping).
    """
    if isinstance(config, ExperimentConfig):
        return config.name
    name = config.get("name") if isinstance(config, dict) else None
    return str(name) if name not in (None, "") else ExperimentConfig.model_fields["name"].default


def evolution_enabled(config: ExperimentConfig | dict[str, Any]) -> bool:
    if isinstance(config, ExperimentConfig):
        return config.evolution.enabled
    return bool(_section(config, "evolution").get("enabled", False))


def lifetime(config: ExperimentConfig | dict[str, Any]) -> int | None:
    """Return the evaluations per individual (generation length), or None when unknown."""
    if isinstance(config, ExperimentConfig):
        return config.evolution.lifetime
    value = _section(config, "evolution").get("lifetime")
    return int(value) if isinstance(value, int) and value > 0 else None


def expected_robots(config: ExperimentConfig | dict[str, Any]) -> int | None:
    if isinstance(config, ExperimentConfig):
        return config.robots
    value = config.get("robots") if isinstance(config, dict) else None
    return int(value) if isinstance(value, int) else None


@dataclass
class LoadResult:
    """Runs grouped by variant (names sorted, runs in bag-path order) plus bags that failed."""

    variants: dict[str, list[RunData]] = field(default_factory=dict)
    skipped: list[dict[str, str]] = field(default_factory=list)


def load_runs(dirs: Iterable[str | Path]) -> LoadResult:
    """
    Read every bag under ``dirs``.

    Unreadable bags are skipped with a warning and listed in ``skipped``; having no readable bag at
    all raises :class:`AnalysisError`.
    """
    dirs = [Path(d) for d in ([dirs] if isinstance(dirs, (str, Path)) else dirs)]
    bags = find_bags(dirs)
    if not bags:
        raise AnalysisError(
            f"no bags (rosbag2 directories or .mcap files) under {', '.join(map(str, dirs))}"
        )
    grouped: dict[str, list[RunData]] = {}
    skipped: list[dict[str, str]] = []
    for bag in bags:
        try:
            run = read_run(bag)
        except BagReadError as exc:
            warnings.warn(f"skipping bag: {exc}", stacklevel=2)
            skipped.append({"path": str(bag), "error": str(exc)})
            continue
        grouped.setdefault(variant_name(run.config), []).append(run)
    if not grouped:
        raise AnalysisError(
            "none of the bags could be read: " + "; ".join(s["error"] for s in skipped)
        )
    return LoadResult(variants={k: grouped[k] for k in sorted(grouped)}, skipped=skipped)
