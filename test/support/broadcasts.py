"""Well-formed broadcasts of another robot for filter tests (override any field)."""

from __future__ import annotations

import numpy as np

from thymio_adapt.records import GenomeBroadcast, MemomeBroadcast


def memome(evaluation: int = 1, sender: str = "thymio_1", **kw) -> MemomeBroadcast:
    base = {
        "sender": sender,
        "generation": 0,
        "evaluation": evaluation,
        "active_sensors": (True,) * 7,
        "weights": tuple(np.linspace(-1, 1, 16)),
        "fitness": 50.0,
        "stamp": 1.0,
    }
    base.update(kw)
    return MemomeBroadcast(**base)


def genome(evaluation: int = 1, sender: str = "thymio_1", **kw) -> GenomeBroadcast:
    base = {k: v for k, v in memome(evaluation, sender).__dict__.items() if k != "weights"}
    base.update(kw)
    return GenomeBroadcast(**base)
