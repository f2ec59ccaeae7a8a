"""The experiment configuration as ROS parameters, with the schema's ranges and descriptions.

Every leaf of :class:`~thymio_adapt.config.ExperimentConfig` becomes a parameter with a dotted name
(``learning.sigma_max``), so a ``ros__parameters`` YAML has the same nesting as an experiment
file. Values are validated by the same schema as everywhere else.
"""

from __future__ import annotations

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
)

from ..config import ConfigError, ExperimentConfig, config_from_dict

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def _leaves(model: type[BaseModel], prefix: str = ""):
    for name, info in model.model_fields.items():
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            yield from _leaves(ann, f"{prefix}{name}.")
        else:
            yield f"{prefix}{name}", ann, info


def _descriptor(name: str, ann, info) -> ParameterDescriptor:
    choices = typing.get_args(ann) if typing.get_origin(ann) is typing.Literal else ()
    py_type = type(choices[0]) if choices else ann
    d = ParameterDescriptor(name=name, type=_TYPES[py_type], description=info.description or "")
    lo = hi = None
    for m in info.metadata:
        if isinstance(m, (at.Ge, at.Gt)):
            lo = m.ge if isinstance(m, at.Ge) else m.gt
        elif isinstance(m, (at.Le, at.Lt)):
            hi = m.le if isinstance(m, at.Le) else m.lt
    if py_type is float and lo is not None and hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    elif py_type is int and lo is not None and hi is not None and hi <= 2**63 - 1:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    if choices:
        d.additional_constraints = "one of: " + ", ".join(map(str, choices))
    return d


def declare_config(node, defaults: ExperimentConfig | None = None) -> None:
    """Declare every configuration field on ``node`` (default values from ``defaults``)."""
    flat = flatten((defaults or ExperimentConfig()).to_dict())
    for name, ann, info in _leaves(ExperimentConfig):
        node.declare_parameter(name, flat[name], _descriptor(name, ann, info))


def config_from_node(node) -> ExperimentConfig:
    """Build the configuration from the node's parameters (raises ConfigError)."""
    data: dict[str, Any] = {}
    for name, _, _ in _leaves(ExperimentConfig):
        value = node.get_parameter(name).value
        cursor = data
        *parents, leaf = name.split(".")
        for p in parents:
            cursor = cursor.setdefault(p, {})
        cursor[leaf] = value
    return config_from_dict(data, source=f"parameters of {node.get_fully_qualified_name()}")


def flatten(data: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in data.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def params_yaml(cfg: ExperimentConfig, extra: dict[str, Any] | None = None) -> str:
    """A ``ros__parameters`` file giving every node of the graph this configuration."""
    params = cfg.to_dict()
    params.update(extra or {})
    return yaml.safe_dump({"/**": {"ros__parameters": params}}, sort_keys=False)


def write_params(cfg: ExperimentConfig, path: Path, extra: dict[str, Any] | None = None) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(params_yaml(cfg, extra))
    return path


__all__ = ["ConfigError", "declare_config", "config_from_node", "params_yaml", "write_params", "flatten"]
