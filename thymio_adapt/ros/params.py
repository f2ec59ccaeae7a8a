"""
The experiment configuration as ROS parameters, with the schema's ranges and descriptions.

Every leaf of :class:`~thymio_adapt.config.ExperimentConfig` becomes a parameter with a dotted name
(``learning.sigma_max``), so a ``ros__parameters`` YAML has the same nesting as an experiment
file; a plug-in section declares the fields of all its registered variants (the discriminator,
e.g. ``learning.type``, says which are used). Values are validated by the same schema as
everywhere else. A mapping-valued field (e.g. ``learning.library_overrides``) is one string
parameter holding its YAML.

Most of the configuration acts only when a node starts, so those parameters are ``read_only``:
``ros2 param set`` is refused with the reason instead of silently ignored. The engine node
declares the fields of :data:`LIVE` writable: a set is validated by the same schema (with the
rest of the running configuration, so ``sigma_min <= sigma_max`` still holds) and, if valid,
takes effect at the robot's next evaluation boundary -- where the engine reads them
(:class:`LiveConfig`).
"""

from __future__ import annotations

import json
import types
import typing
from pathlib import Path
from typing import Any

import annotated_types as at
import yaml
from pydantic import BaseModel
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)

from thymio_adapt.adapt.live import LIVE
from thymio_adapt.config import ConfigError, ExperimentConfig, config_from_dict, union_variants
from thymio_adapt.config.safe_yaml import YamlError, load_text

#: fields that may change while the engine runs: :data:`thymio_adapt.adapt.live.LIVE`
_LIVE_NOTE = " [live: a set takes effect at the next evaluation]"
_START_NOTE = " [read-only: acts at start]"

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}


def _leaves(model: type[BaseModel] = ExperimentConfig, prefix: str = ""):
    """
    (dotted name, annotation, field info) of every leaf.

    A plug-in union contributes the leaves of all its registered variants (each name once, the
    default variant first).
    """
    for name, info in model.model_fields.items():
        hit = union_variants(name) if model is ExperimentConfig else None
        ann = info.annotation
        if hit:
            seen: set[str] = set()
            for section in hit[1].values():
                for leaf in _leaves(section, f"{prefix}{name}."):
                    if leaf[0] not in seen:
                        seen.add(leaf[0])
                        yield leaf
        elif isinstance(ann, type) and issubclass(ann, BaseModel):
            yield from _leaves(ann, f"{prefix}{name}.")
        else:
            yield f"{prefix}{name}", ann, info


def _discriminator_choices(name: str) -> tuple:
    head, _, leaf = name.partition(".")
    hit = union_variants(head)
    if hit and leaf == hit[0].discriminator:
        return tuple(hit[1])
    return ()


def _is_mapping(ann) -> bool:
    """
    Return a dict/list field, or an optional one (``X | None``: a ROS parameter cannot hold None).

    One string parameter holding its YAML.
    """
    origin = typing.get_origin(ann)
    if origin in (typing.Union, types.UnionType) and type(None) in typing.get_args(ann):
        return True
    return origin in (dict, list) or ann in (dict, list)


def _optional(ann):
    """``T`` for ``T | None`` (a parameter that may be unset), else None."""
    args = typing.get_args(ann)
    if type(None) in args and len(args) == 2:
        return next(a for a in args if a is not type(None))
    return None


def _descriptor(name: str, ann, info, live: bool = False) -> ParameterDescriptor:
    inner = _optional(ann)
    ann = inner or ann
    choices = _discriminator_choices(name) or (
        typing.get_args(ann) if typing.get_origin(ann) is typing.Literal else ()
    )
    py_type = str if _is_mapping(ann) else (type(choices[0]) if choices else ann)
    description = info.description or f"configuration field {name}"
    if _is_mapping(ann):
        description += " (a YAML mapping, as a string)"
    description += _LIVE_NOTE if live else _START_NOTE
    if inner is not None:
        description += " (unset: none)"
    d = ParameterDescriptor(
        name=name, type=_TYPES[py_type], description=description, read_only=not live
    )
    if inner is not None:  # unset (None) or a value: the type is checked by the schema
        d.type = ParameterType.PARAMETER_NOT_SET
        d.dynamic_typing = True
    lo = hi = None
    for m in info.metadata:
        if isinstance(m, (at.Ge, at.Gt)):
            lo = m.ge if isinstance(m, at.Ge) else m.gt
        elif isinstance(m, (at.Le, at.Lt)):
            hi = m.le if isinstance(m, at.Le) else m.lt
    if py_type is float and lo is not None and hi is not None:
        d.floating_point_range = [
            FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
        ]
    elif py_type is int and lo is not None and hi is not None and hi <= 2**63 - 1:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    if choices:
        d.additional_constraints = "one of: " + ", ".join(map(str, choices))
    return d


def _mapping_leaves() -> set[str]:
    return {name for name, ann, _ in _leaves() if _is_mapping(ann)}


def _defaults(defaults: ExperimentConfig) -> dict[str, Any]:
    """
    Return the default value of every leaf.

    The configuration's, else the variant section's own default.
    """
    flat: dict[str, Any] = {}
    mappings = _mapping_leaves()
    for name in ExperimentConfig.model_fields:
        hit = union_variants(name)
        if hit:
            for section in reversed(list(hit[1].values())):
                flat.update(flatten(section().model_dump(mode="json"), f"{name}.", mappings))
    flat.update(flatten(defaults.to_dict(), "", mappings))
    return flat


def declare(node, name: str, default, description: str, *, dynamic: bool = False, **kw):
    """Declare a node parameter that is read once at start: read-only, with its description."""
    d = ParameterDescriptor(description=description, read_only=True, dynamic_typing=dynamic, **kw)
    return node.declare_parameter(name, default, d).value


def declare_config(node, defaults: ExperimentConfig | None = None, *, live: bool = False) -> None:
    """
    Declare every configuration field on ``node`` (default values from ``defaults``).

    ``live``: the :data:`LIVE` fields writable (the engine node, see :class:`LiveConfig`).
    """
    defaults = defaults or ExperimentConfig()
    flat = _defaults(defaults)
    active = _active_fields(node, defaults)
    for name, ann, info in _leaves():
        head, _, rest = name.partition(".")
        if head in active and rest not in active[head]:
            continue  # a field of a plug-in this run does not use (learning.p_xover under es)
        node.declare_parameter(
            name, flat[name], _descriptor(name, ann, info, live and name in LIVE)
        )


def _active_fields(node, defaults: ExperimentConfig) -> dict[str, set[str]]:
    """
    Return {plug-in section: the fields of the variant this node runs}, to declare.

    The variant is the one the parameters file or ``-p`` names for the discriminator (e.g.
    ``learning.type``), else the defaults'. A variant no registry knows declares every field,
    so that the schema's error names the allowed ones.
    """
    overrides = getattr(node, "_parameter_overrides", None) or {}

    def variant(name, discriminator):
        key = f"{name}.{discriminator}"
        if key in overrides:
            return overrides[key].value
        return getattr(getattr(defaults, name), discriminator)

    return _variant_fields(variant, unknown=None)


def _variant_fields(variant, unknown) -> dict[str, set[str]]:
    """
    Return {plug-in section: its variant's fields} for ``variant(section, discriminator)``.

    A variant no registry knows gives ``unknown`` (a set), or leaves the section out (None).
    """
    active: dict[str, set[str]] = {}
    for name in ExperimentConfig.model_fields:
        hit = union_variants(name)
        if not hit:
            continue
        pk, variants = hit
        key = variant(name, pk.discriminator)
        if key in variants:
            active[name] = set(variants[key].model_fields) | {pk.discriminator}
        elif unknown is not None:
            active[name] = set(unknown) | {pk.discriminator}
    return active


def check_overrides(node) -> None:
    """
    Refuse a parameters-file or ``--ros-args -p`` key that names no configuration field.

    rclpy ignores an override no node declares, so ``social.treshold: 0.5`` ran silently with the
    default threshold, while the CLI refuses the same key. A dotted key whose first part is a
    configuration section (``social.``, ``world.``, ...) must be one of the fields; ConfigError
    names it, the closest fields and the section's fields.
    """
    import difflib

    overrides = getattr(node, "_parameter_overrides", None) or {}
    leaves = {name for name, _, _ in _leaves()}
    sections = set(ExperimentConfig.model_fields)
    for key in sorted(overrides):
        head, dot, _ = key.partition(".")
        if not dot or head not in sections or key in leaves:
            continue
        close = difflib.get_close_matches(key, sorted(leaves), n=2, cutoff=0.7)
        allowed = sorted(n.partition(".")[2] for n in leaves if n.startswith(head + "."))
        hint = f"; did you mean {' or '.join(close)}?" if close else ""
        raise ConfigError(
            f"parameter {key} (parameters file or --ros-args) is not a configuration "
            f"field{hint} Allowed in {head}: {', '.join(allowed)}"
        )


def config_from_node(node) -> ExperimentConfig:
    """
    Build the configuration from the node's parameters (raises ConfigError).

    Of a plug-in section only the fields of the variant its discriminator names are taken; an
    override that names no field is refused (:func:`check_overrides`).
    """
    check_overrides(node)
    data: dict[str, Any] = {}
    # an unknown variant: only its discriminator is read, and the schema's error names it
    active = _variant_fields(
        lambda name, discriminator: node.get_parameter(f"{name}.{discriminator}").value,
        unknown=set(),
    )
    for name, ann, _ in _leaves():
        head, _, rest = name.partition(".")
        if head in active and rest not in active[head]:
            continue
        value = node.get_parameter(name).value
        if _is_mapping(ann):
            value = _parse_mapping(name, value)
        cursor = data
        *parents, leaf = name.split(".")
        for p in parents:
            cursor = cursor.setdefault(p, {})
        cursor[leaf] = value
    return config_from_dict(data, source=f"parameters of {node.get_fully_qualified_name()}")


def _parse_mapping(name: str, text) -> Any:
    try:
        return load_text(text) if isinstance(text, str) else text
    except YamlError as exc:  # a parameter anyone on the domain may set
        raise ConfigError(f"parameter {name}: {exc}") from None


def flatten(
    data: dict, prefix: str = "", mappings: set[str] | frozenset = frozenset()
) -> dict[str, Any]:
    """
    Dotted names of the leaves of ``data``.

    A name in ``mappings`` is one leaf (its YAML as a string: a ROS parameter cannot hold a
    mapping).
    """
    out = {}
    for k, v in data.items():
        name = f"{prefix}{k}"
        if name in mappings:
            out[name] = json.dumps(v, sort_keys=True)
        elif isinstance(v, dict):
            out.update(flatten(v, f"{name}.", mappings))
        else:
            out[name] = v
    return out


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in flat.items():
        cursor = out
        *parents, leaf = name.split(".")
        for p in parents:
            cursor = cursor.setdefault(p, {})
        cursor[leaf] = value
    return out


class LiveConfig:
    """
    The engine node's writable fields (:data:`LIVE`).

    An on-set callback that validates a change with the schema, against the rest of the running
    configuration, and refuses it with the schema's message if invalid. Accepted changes go to
    ``apply(cfg)`` at once; the engine reads these fields only at evaluation boundaries, so they
    act from the next evaluation on.

    Register after every parameter is declared (declaring runs the callbacks too).
    """

    def __init__(self, node, cfg: ExperimentConfig, apply):
        self.node, self.cfg, self.apply = node, cfg, apply
        self.names = {n for n, _, _ in _leaves() if n in LIVE and node.has_parameter(n)}
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params) -> SetParametersResult:
        update = {p.name: p.value for p in params if p.name in self.names}
        if not update:
            return SetParametersResult(successful=True)
        mappings = _mapping_leaves()
        flat = flatten(self.cfg.to_dict(), "", mappings)
        flat.update(update)
        data = _nest({k: (json.loads(v) if k in mappings else v) for k, v in flat.items()})
        try:
            new = config_from_dict(
                data, source=f"parameter set on {self.node.get_fully_qualified_name()}"
            )
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.cfg = new
        self.apply(new)
        self.node.get_logger().info(
            "live parameters set, from the next evaluation on: "
            + ", ".join(f"{k}={v}" for k, v in sorted(update.items()))
        )
        return SetParametersResult(successful=True)


def params_yaml(cfg: ExperimentConfig, extra: dict[str, Any] | None = None) -> str:
    """Return a ``ros__parameters`` file giving every node of the graph this configuration."""
    mappings = _mapping_leaves()
    params = _nest(flatten(cfg.to_dict(), "", mappings)) if mappings else cfg.to_dict()
    params.update(extra or {})
    return yaml.safe_dump({"/**": {"ros__parameters": params}}, sort_keys=False)


def write_params(cfg: ExperimentConfig, path: Path, extra: dict[str, Any] | None = None) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(params_yaml(cfg, extra))
    return path


__all__ = [
    "ConfigError",
    "LIVE",
    "LiveConfig",
    "declare",
    "declare_config",
    "config_from_node",
    "params_yaml",
    "write_params",
    "flatten",
]
