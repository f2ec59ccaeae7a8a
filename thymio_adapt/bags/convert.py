"""
Records ↔ messages: the field-by-field mapping shared by the bag writer/reader and the ROS nodes.

Works for rclpy messages and for rosbags' typestore messages alike (the caller builds the message
class); sequences are built with ``sequence`` (lists for rclpy, numpy arrays for rosbags).

May import numpy and :mod:`thymio_adapt.records`.
"""

from __future__ import annotations

from dataclasses import MISSING, fields

import numpy as np

from thymio_adapt.records import StepKind

_FROM_MESSAGE = {
    "str": str,
    "int": int,
    "float": float,
    "bool": bool,
    "tuple[bool, ...]": lambda v: tuple(bool(b) for b in v),
    "tuple[float, ...]": lambda v: tuple(float(x) for x in v),
    "StepKind": lambda v: StepKind(int(v)),
}


def message_fields(rec, sequence=list) -> dict:
    """
    Return a record's fields (all but ``stamp``) as keyword arguments for its message type.

    Arrays are built with ``sequence`` (lists for rclpy, numpy arrays for rosbags).
    """
    out = {}
    for f in fields(rec):
        if f.name == "stamp":
            continue
        value = getattr(rec, f.name)
        if f.type == "tuple[bool, ...]":
            value = sequence([bool(b) for b in value])
        elif f.type == "tuple[float, ...]":
            value = sequence([float(x) for x in value])
        elif f.type == "StepKind":
            value = int(value)
        out[f.name] = value
    return out


def record_from_message(cls, msg, stamp: float):
    """
    Return the record of type ``cls`` that a (rclpy or rosbags) message holds.

    A field the message lacks (a bag recorded before the field existed, e.g. ``source_robot``)
    keeps its default.
    """
    return cls(
        stamp=stamp,
        **{
            f.name: _FROM_MESSAGE[f.type](getattr(msg, f.name))
            for f in fields(cls)
            if f.name != "stamp" and (hasattr(msg, f.name) or f.default is MISSING)
        },
    )


def seconds_to_ns(stamp: float) -> int:
    """Seconds (float) to integer nanoseconds; negative or non-finite stamps are refused."""
    if not np.isfinite(stamp) or stamp < 0:
        raise ValueError(f"stamp {stamp!r} must be a finite number of seconds >= 0")
    return int(round(float(stamp) * 1e9))
