"""
The studies, and the one list of them that the command line dispatches through.

One package per paper reproduced, each on top of the core (adapt, world, robots, ...):

- :mod:`.seed000`: evolution, individual learning and social learning in a swarm of six Thymio II
  robots (the three-tier engine: genomes, memomes, broadcasts).
- :mod:`.seed001`: robot-to-robot learning with NEAT on foraging (Algorithm 1), 50 parameter
  settings, measured by success rate, performance and learning speed.
- :mod:`.seed002`: DLES, the dual-loop evolution strategy: bodies and brains evolved outside,
  controllers learned inside, in three variants and three arenas.

A fourth study is one package whose ``study`` module holds a :class:`~.protocol.Study` named
``STUDY``, and one line in :data:`STUDIES` (or one :func:`register` call, for a study kept
elsewhere: ``examples/toy_study`` is one). The core never imports a study; a study imports only
the core and :mod:`.protocol`. Studies are imported only when asked for.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Iterable

from thymio_adapt.config import ConfigError
from thymio_adapt.studies.protocol import Study

#: name -> module holding ``STUDY``; a config or bag no other study claims is :data:`DEFAULT`'s
STUDIES: dict[str, str] = {
    "seed000": "thymio_adapt.studies.seed000.study",
    "seed001": "thymio_adapt.studies.seed001.study",
    "seed002": "thymio_adapt.studies.seed002.study",
}
DEFAULT = "seed000"


def register(name: str, module: str) -> None:
    """
    Add a study kept outside this package (``module`` holds its ``STUDY``), e.g. a lab's own.

    It is judged before the default study, like the shipped ones.
    """
    if not name or not module:
        raise ConfigError("register: a study needs a name and the module holding its STUDY")
    STUDIES[name] = module


def get(name: str) -> Study:
    """Return the study registered under ``name``."""
    if name not in STUDIES:
        raise ConfigError(f"no study {name!r}; the studies are {', '.join(STUDIES)}")
    return importlib.import_module(STUDIES[name]).STUDY


def all_studies() -> list[Study]:
    """Every registered study, the default last (claims are tried in this order)."""
    return [get(n) for n in STUDIES if n != DEFAULT] + [get(DEFAULT)]


def for_configs(configs: Iterable[str | Path]) -> Study:
    """
    Return the study of the named experiment or study files (none: the default study).

    Every file is judged on its own; files of two studies in one command are refused by name.
    """
    configs = list(configs)
    owners: dict[str, list[str]] = {}
    for c in configs:
        owner = next((s for s in all_studies()[:-1] if s.claims_config(c)), get(DEFAULT))
        owners.setdefault(owner.name, []).append(str(c))
    if len(owners) > 1:
        parts = "; ".join(f"{get(n).title}: {', '.join(cs)}" for n, cs in owners.items())
        raise ConfigError(f"the configs belong to different studies ({parts}); run them apart")
    return get(next(iter(owners), DEFAULT))


def for_results(dirs: Iterable[str | Path]) -> Study:
    """Return the study whose bags lie under ``dirs`` (the default when no other claims any)."""
    from thymio_adapt.bags.bagio import find_bags

    dirs = [Path(d) for d in dirs]
    try:
        bags = find_bags(dirs)
    except FileNotFoundError:
        bags = []
    owners = [s for s in all_studies()[:-1] if any(s.claims_bag(b) for b in bags)]
    if len(owners) > 1:
        raise ConfigError(
            f"bags of {' and '.join(s.title for s in owners)} under "
            f"{', '.join(map(str, dirs))}; analyse them apart"
        )
    return owners[0] if owners else get(DEFAULT)


def for_bag(bag: str | Path) -> Study:
    """Return the study that recorded ``bag`` (the default when no other claims it)."""
    return next((s for s in all_studies()[:-1] if s.claims_bag(Path(bag))), get(DEFAULT))


__all__ = [
    "DEFAULT",
    "STUDIES",
    "Study",
    "all_studies",
    "for_bag",
    "for_configs",
    "for_results",
    "get",
    "register",
]
