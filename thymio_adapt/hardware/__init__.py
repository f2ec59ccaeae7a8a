"""
Hardware: the link to real Thymio II robots and a fake robot speaking their protocols.

- :mod:`thymio_adapt.hardware.thymio_link`: :func:`connect` / :class:`ThymioLink` /
  :class:`RobotUnavailable`, the link to one robot (``thymiodirect`` over USB serial or TCP, or
  ``tdmclient`` through the Thymio Device Manager).
- :mod:`thymio_adapt.hardware.fake_thymio`: :class:`FakeThymio`, a local TCP server speaking the
  real protocols, for tests and dry runs without a robot.

Both are public faces over smaller modules: ``link_*`` (the link's error and hints, backend
interface, streams, thymiodirect and TDM backends) and ``fake_*`` with ``aseba_messages`` and
``thymio_ii_firmware`` (the fake's memory, Aseba and TDM sides, firmware loop, connections, and
the protocol's and robot's tables); :mod:`.aseba_vm` is the Aseba VM and compiler both use.

Names are imported lazily, so ``import thymio_adapt.hardware`` needs neither client library.
May import numpy and the client libraries only (no ROS); the HAL node's ``thymio`` backend uses it.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "RobotUnavailable": "thymio_link",
    "ThymioLink": "thymio_link",
    "connect": "thymio_link",
    "clip_target": "thymio_link",
    "KINDS": "thymio_link",
    "FakeThymio": "fake_thymio",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
