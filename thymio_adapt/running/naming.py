"""
A variant changed on the command line gets a name of its own, so results cannot be mislabelled.

``--set social.enabled=true --set social.threshold=0.3`` on ``seed000_learning_il`` makes a
social-learning run: it is named ``seed000_learning_il__social.enabled-true__social.threshold-0.3``
(its bags, folder and summary say so), unless the overrides name it themselves (``--name``, i.e.
``--set name=...``). Overrides that only size or repeat a run (:data:`SAME_VARIANT`) keep the name.

May import the config only.
"""

from __future__ import annotations

import re

from thymio_adapt.config import ConfigError

#: fields that do not make another variant: which repetition, how long, how many robots
#: (--evaluations, --robots: a quick look keeps the name), the name itself
SAME_VARIANT = frozenset({"name", "seed", "repetitions", "evaluations", "robots"})
_MAX = 200  # ExperimentConfig.name's max_length


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _token(value) -> str:
    text = str(value).lower() if isinstance(value, bool) else str(value)
    return re.sub(r"[^A-Za-z0-9_.\-]", "-", text)


def _kept(key: str, same) -> bool:
    return any(key == s or key.startswith(s + ".") for s in same)


def changed_fields(base, cfg, same=SAME_VARIANT) -> dict:
    """
    Return the fields (dotted) whose value ``cfg`` changes from ``base``.

    Except those under ``same`` (dotted prefixes; default :data:`SAME_VARIANT`).
    """
    a, b = _flat(base.to_dict()), _flat(cfg.to_dict())
    keys = list(b) + [k for k in a if k not in b]
    return {k: b.get(k) for k in keys if a.get(k) != b.get(k) and not _kept(k, same)}


def variant_name(base, cfg, overrides: list[str], same=SAME_VARIANT):
    """
    Return ``cfg``, renamed if the overrides made another variant.

    ``cfg`` (``base`` with ``overrides``; any study's pydantic experiment with ``name``) renamed if
    the overrides made another variant and did not name it; ConfigError when the derived name
    would be too long (then ``--name`` is needed). ``same``: the fields that only size or repeat
    a run, as dotted prefixes.
    """
    if any(o.split("=", 1)[0].strip() == "name" for o in overrides):
        return cfg
    changed = changed_fields(base, cfg, same)
    if not changed:
        return cfg
    name = base.name + "".join(f"__{k}-{_token(v)}" for k, v in changed.items())
    if len(name) > _MAX:
        raise ConfigError(
            f"--set changes {len(changed)} fields of {base.name} ({', '.join(changed)}): the "
            "derived variant name is too long; name the variant with --name NAME"
        )
    return cfg.model_copy(update={"name": name})
