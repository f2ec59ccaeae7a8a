"""
The rules a message from the swarm must meet, written once (ROS-free).

A robot's social filter (:class:`~thymio_adapt.adapt.social.SocialFilter`, what it may adopt) and
the supervisor's gate (:class:`~thymio_adapt.adapt.roster.RecordFilter`, what the bag records)
judge broadcasts by the same rules, so a message one of them takes the other never refuses for a
differently worded reason. Each rule raises :class:`Rejected` with a message (for the log) and a
named ``reason`` (what the reject is counted under; :func:`reason_of`).

May import the standard library and numpy.
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

#: longest robot / sender name accepted (characters)
MAX_NAME = 64
#: the reason under which a message whose evaluation counter does not advance is counted
STALE_COUNTER = "counter_not_increasing"


class Rejected(ValueError):
    """
    A message that must not be counted, adopted or recorded.

    ``reason``: the name it is counted under (None: the message's first word).
    """

    def __init__(self, message: str, reason: str | None = None):
        super().__init__(message)
        self.reason = reason


def reason_of(exc: BaseException) -> str:
    """Return the name a reject is counted under."""
    reason = getattr(exc, "reason", None)
    if reason:
        return str(reason)
    if isinstance(exc, Rejected):
        return (str(exc).split(" ") or ["rejected"])[0][:40]
    return "malformed"  # a TypeError/ValueError from a field of the wrong type


def is_number(x) -> bool:
    """Tell whether ``x`` is a real number (a bool or a string is not)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
        x, (bool, np.bool_)
    )


def name(field: str, value) -> str:
    """Return ``value`` if it is a non-empty string of at most :data:`MAX_NAME` characters."""
    if not isinstance(value, str) or not value:
        raise Rejected(f"{field} is empty", "bad_name")
    if len(value) > MAX_NAME:
        raise Rejected(
            f"{field} name of {len(value)} characters (at most {MAX_NAME})", "bad_name"
        )
    return value


def on_roster(sender: str, roster: Collection[str]) -> None:
    """Refuse a sender that is not one of the run's robots."""
    if sender not in roster:
        raise Rejected(f"sender {sender[:MAX_NAME]!r} is not on the roster", "not_on_roster")


def within_budget(evaluation, budget: int) -> int:
    """Return the counter if in 0..``budget`` (a broadcast may follow the last evaluation)."""
    ev = int(evaluation)
    if not 0 <= ev <= budget:
        raise Rejected(f"evaluation {ev} outside the budget 0..{budget}", "outside_budget")
    return ev


def stamp_of_run(stamp, now: float | None, tolerance: float) -> float:
    """Return a finite, non-negative time not more than ``tolerance`` s ahead of ``now``."""
    if not is_number(stamp) or not math.isfinite(stamp) or stamp < 0:
        raise Rejected(f"stamp {stamp!r} is not a time of the run", "bad_stamp")
    if now is not None and stamp > now + tolerance:
        raise Rejected(
            f"stamp {stamp:.3f} s is ahead of the run's clock ({now:.3f} s)", "stamp_ahead"
        )
    return float(stamp)


def active_sensors(active, n_sensors: int | None) -> None:
    """Refuse anything but ``n_sensors`` booleans (None: any length)."""
    if n_sensors is not None and len(active) != n_sensors:
        raise Rejected(
            f"active_sensors has {len(active)} entries, expected {n_sensors}", "bad_sensors"
        )
    if not all(isinstance(b, (bool, np.bool_)) for b in active):
        raise Rejected("active_sensors must be booleans", "bad_sensors")


def bounded(field: str, value, bound: float) -> float:
    """Return ``value`` if it is a finite number within ±``bound``."""
    if not is_number(value) or not math.isfinite(value):
        raise Rejected(f"{field} {value!r} is not a finite number", "not_finite")
    if abs(value) > bound:
        raise Rejected(f"{field} {value} outside ±{bound}", "out_of_range")
    return float(value)


def weights(values, n_weights: int | None, bound: float | None) -> None:
    """Refuse anything but ``n_weights`` finite numbers within ±``bound`` (None: not checked)."""
    if n_weights is not None and len(values) != n_weights:
        raise Rejected(f"weights has {len(values)} entries, expected {n_weights}", "bad_weights")
    if not all(is_number(x) for x in values):
        raise Rejected("weights must be numbers", "bad_weights")
    w = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(w)):
        raise Rejected("weights contain NaN or infinity", "bad_weights")
    if bound is not None and np.any(np.abs(w) > bound):
        raise Rejected(f"weights outside [-{bound}, {bound}]", "bad_weights")


def advances(last: int | None, evaluation: int, sender: str, kind: str) -> None:
    """
    Refuse a counter not above the sender's last accepted one of this kind.

    A robot sends at most one genome and one memome per evaluation, both carrying that
    evaluation's index (adapt/engine.py), and a sender's messages of one kind arrive in order
    (one reliable writer per robot and topic), so an equal or older counter is a replay.
    """
    if last is not None and evaluation <= last:
        raise Rejected(
            f"{kind} evaluation {evaluation} of {sender[:MAX_NAME]!r} is not after its "
            f"previous one ({last})",
            STALE_COUNTER,
        )
