"""
Finding and expanding experiment files and study files (a list of experiments to compare).

May import the config, :mod:`thymio_adapt.share` and :mod:`.naming` only.
"""

from __future__ import annotations

import difflib

from pathlib import Path

from thymio_adapt.config import ConfigError, ExperimentConfig, config_from_dict, read_yaml

#: The study ``thymio-adapt run`` runs when no file is named.
DEFAULT_STUDY = "studies/seed000_learning.yaml"


def config_dirs() -> list[Path]:
    """
    Where shipped configs live.

    The source tree, then the installed share directory (the ament share directory of a colcon
    install, or ``<sys.prefix>/share``): :mod:`..share`.
    """
    from thymio_adapt.share import shared_dirs

    return shared_dirs("config")


def find_config(name: str | Path) -> Path:
    """
    Return a path as given.

    Else a file shipped with the package (``seed000_learning_il``,
    ``experiments/seed000_learning_il.yaml`` and ``studies/seed000_learning`` all work).
    """
    path = Path(name)
    if path.exists():
        return path
    candidates = [path] if path.suffix else [path.with_suffix(".yaml")]
    for base in config_dirs():
        for c in candidates:
            for sub in ("", "experiments", "studies"):
                p = base / sub / c
                if p.is_file():
                    return p
    hint = ""
    close = difflib.get_close_matches(path.stem, shipped_names(), n=3, cutoff=0.6)
    if close:
        hint = f"; did you mean {' or '.join(close)}? (thymio-adapt list shows them all)"
    raise ConfigError(
        f"cannot read configuration {name}: no such file (nor a shipped config of that "
        f"name){hint}"
    )


def shipped_names() -> list[str]:
    """Return the names of every shipped experiment and study (``seed000_learning_il``, ...)."""
    names = set()
    for base in config_dirs():
        for sub in ("experiments", "studies"):
            names.update(p.stem for p in (base / sub).glob("*.yaml"))
    return sorted(names)


def study_items(path: Path, data) -> list[tuple[Path, object]] | None:
    """
    (file, YAML) of every experiment a study file ``path`` (read as ``data``) names.

    Relative to it; None when ``data`` is an experiment, not a study. Shared by every seed's study
    expansion.
    """
    if isinstance(data, dict) and "experiments" in data:
        extra = set(data) - {"name", "experiments"}
        if extra:
            raise ConfigError(
                f"study {path}: unknown key(s) {sorted(extra)}; allowed: name, experiments"
            )
        items = data["experiments"]
        if not isinstance(items, list) or not items:
            raise ConfigError(f"study {path}: experiments must be a non-empty list of files")
        out = []
        for item in items:
            sub = (path.parent / str(item)).resolve()
            out.append((sub, read_yaml(sub)))
        return out
    return None


def expand(
    name: str | Path, overrides: list[str] | None = None
) -> tuple[str, list[ExperimentConfig]]:
    """
    (study name, experiment configs) for an experiment file or a study file.

    A study file has ``name`` and ``experiments`` (paths relative to the study file); overrides
    apply to every experiment.
    """
    path = find_config(name)
    data = read_yaml(path)
    items = study_items(path, data)
    if items is not None:
        configs = [_with_overrides(sub_data, overrides, str(sub)) for sub, sub_data in items]
        return str(data.get("name") or path.stem), configs
    cfg = _with_overrides(data, overrides, str(path))
    return cfg.name, [cfg]


def _with_overrides(data, overrides: list[str] | None, source: str) -> ExperimentConfig:
    """
    Return the experiment with ``overrides``.

    Renamed when they make another variant (:mod:`.naming`).
    """
    from thymio_adapt.running.naming import variant_name

    cfg = config_from_dict(data, overrides, source=source)
    if not overrides:
        return cfg
    return variant_name(config_from_dict(data, None, source=source), cfg, list(overrides))


def expand_all(
    names: list[str], overrides: list[str] | None = None
) -> tuple[str, list[ExperimentConfig]]:
    """Expand several files; the study is named after the single file, else 'comparison'."""
    if not names:
        names = [DEFAULT_STUDY]
    study, configs = None, []
    for n in names:
        s, c = expand(n, overrides)
        study = s if study is None else "comparison"
        configs.extend(c)
    seen = set()
    for c in configs:
        if c.name in seen:
            raise ConfigError(
                f"two experiments are both named {c.name!r}: variant names must differ"
            )
        seen.add(c.name)
    return study, configs


def cli_overrides(args) -> list[str]:
    """
    Return the ``--set`` list plus the flags every study honours the same way.

    ``--seed``, ``--evaluations``, ``--robots`` and ``--name`` as ``key=value`` overrides (a flag
    the command does not have, or left unset, adds nothing).
    """
    out = list(getattr(args, "overrides", []) or [])
    for flag in ("seed", "evaluations", "robots"):
        if getattr(args, flag, None) is not None:
            out.append(f"{flag}={getattr(args, flag)}")
    if getattr(args, "name", None):
        out.append(f"name={args.name}")
    return out
