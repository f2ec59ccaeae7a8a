"""
Readable variant labels for legends and tables.

Derived from a run's configuration (never from a table of variant names): "individual learning",
"social learning, threshold 75 %", "evolution + social learning, threshold 30 %", "robot-to-robot
learning, 4 robots".

Works on a validated config object (anything with ``model_dump()``) or a plain mapping, so a bag
with an old or partial configuration still gets a label. An explicit top-level ``label`` field
wins. May import the standard library only.
"""

from __future__ import annotations

from typing import Any, Mapping


def _as_mapping(config: Any) -> dict[str, Any]:
    if config is None:
        return {}
    if hasattr(config, "model_dump"):
        return config.model_dump()
    return dict(config) if isinstance(config, Mapping) else {}


def _section(cfg: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    sec = cfg.get(name)
    return sec if isinstance(sec, Mapping) else {}


def percent(fraction: float) -> str:
    """0.75 → "75 %", 0.333 → "33.3 %" (at most one decimal, none when whole)."""
    value = round(100.0 * float(fraction), 1)
    text = f"{value:.1f}".rstrip("0").rstrip(".")
    return f"{text} %"


def variant_label(config: Any, fallback: str = "") -> str:
    """
    Return the readable label of the variant a configuration describes.

    Rules, in order: an explicit ``label``; seed 001 style configs (a ``neat`` section) →
    "individual learning" / "robot-to-robot learning, N robots"; seed 000 style (``social``
    section) → "individual learning" / "social learning, threshold T %"; with
    ``evolution.enabled`` the learning part is prefixed by "evolution + " ("evolution without
    selection + " with a tournament of one, the neutral control). Nothing to go by →
    ``fallback`` (usually the variant's name).
    """
    cfg = _as_mapping(config)
    explicit = cfg.get("label")
    if isinstance(explicit, str) and explicit.strip():
        return explicit.strip()
    robots = cfg.get("robots")
    if "neat" in cfg:
        exchange = (
            _section(cfg, "exchange") or _section(cfg, "robot_to_robot") or _section(cfg, "social")
        )
        enabled = exchange.get("enabled", isinstance(robots, int) and robots > 1)
        if enabled and isinstance(robots, int) and robots > 1:
            return f"robot-to-robot learning, {robots} robots"
        return "individual learning"
    if "social" not in cfg and "evolution" not in cfg:
        return fallback
    social = _section(cfg, "social")
    if social.get("enabled", False):
        threshold = social.get("threshold")
        learning = "social learning"
        if isinstance(threshold, (int, float)):
            learning += f", threshold {percent(threshold)}"
    else:
        learning = "individual learning"
    evolution = _section(cfg, "evolution")
    if evolution.get("enabled", False):
        if _without_selection(evolution):
            return f"evolution without selection + {learning}"
        return f"evolution + {learning}"
    return learning


def _without_selection(evolution: Mapping[str, Any]) -> bool:
    """Tell whether a tournament of one makes the winner a random stored genome."""
    return evolution.get("tournament_size", 2) == 1


#: what a variant is in the trend comparisons of seed 000 (:func:`variant_role`)
ROLES = ("neutral control", "individual learning", "social learning")


def variant_role(config: Any) -> str | None:
    """
    Return the variant's part in the seed-000 trend comparisons, or None outside them.

    "neutral control": evolution with a tournament of one, so the winner is a random stored
    genome (no selection); otherwise "individual learning" or "social learning" by
    ``social.enabled``. Variants without evolution have no trends: None.
    """
    cfg = _as_mapping(config)
    evolution = _section(cfg, "evolution")
    if "neat" in cfg or not evolution.get("enabled", False):
        return None
    if _without_selection(evolution):
        return ROLES[0]
    return ROLES[2] if _section(cfg, "social").get("enabled", False) else ROLES[1]


def unique_labels(configs: Mapping[str, Any]) -> dict[str, str]:
    """
    Label per variant name.

    Variants whose configs give the same label are told apart by their name in parentheses (so two
    legends never read alike).
    """
    labels = {name: variant_label(cfg, fallback=name) for name, cfg in configs.items()}
    seen: dict[str, int] = {}
    for label in labels.values():
        seen[label] = seen.get(label, 0) + 1
    return {
        name: (f"{label} ({name})" if seen[label] > 1 and label != name else label)
        for name, label in sorted(labels.items())
    }


__all__ = ["ROLES", "percent", "unique_labels", "variant_label", "variant_role"]
