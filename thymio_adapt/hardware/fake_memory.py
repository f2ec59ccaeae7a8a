"""
The fake robot's variable memory: what clients and tests read and write, and the write log.

:class:`FakeMemory` is the part of :class:`~thymio_adapt.hardware.fake_thymio.FakeThymio` that
reads and writes the one memory both protocols share (signed 16-bit words at the firmware's
offsets), logs client writes as :class:`VariableWrite`, lets tests wait for a change, and plays
the firmware's motor controller (the measured speed follows the target).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Callable, Sequence, TYPE_CHECKING

from thymio_adapt.hardware.aseba_messages import int16
from thymio_adapt.hardware.fake_connections import POLL
from thymio_adapt.hardware.thymio_ii_firmware import (
    LEFT_VAR,
    PROX_VAR,
    RIGHT_VAR,
    THYMIO_II_VARIABLES,
)

if TYPE_CHECKING:
    from thymio_adapt.hardware.fake_thymio import FakeThymio

# the public module's logger: the whole fake logs under one name
log = logging.getLogger("thymio_adapt.hardware.fake_thymio")


@dataclass(frozen=True)
class VariableWrite:
    """One variable written by a client (a SET_VARIABLES span is split per variable)."""

    t: float  # time.monotonic() at reception
    name: str
    values: tuple[int, ...]
    protocol: str  # "aseba" or "tdm"


class FakeMemory:
    """
    The robot state of a :class:`~thymio_adapt.hardware.fake_thymio.FakeThymio`.

    Uses the memory and lock its ``__init__`` sets up (``_memory``, ``_offsets``, ``_sizes``,
    ``_lock``, ``_changed``, ``_writes``, ``_version``, ``_tdm``).
    """

    def set_proximity(self, values: Sequence[float]) -> None:
        """
        Set ``prox.horizontal`` (7 values; a real robot reads 0 ... ~4500).

        The values: left, center-left, center, center-right, right, rear-left, rear-right.
        """
        vals = [int16(v) for v in values]
        if len(vals) != self._sizes[PROX_VAR]:
            raise ValueError(f"prox.horizontal has 7 values, got {len(vals)}")
        self._set(PROX_VAR, vals, log_write=False)

    @property
    def proximity(self) -> tuple[int, ...]:
        return tuple(self.get_variable(PROX_VAR))

    @property
    def motor_targets(self) -> tuple[int, int]:
        """(``motor.left.target``, ``motor.right.target``) as last written by a client."""
        with self._lock:
            return (self._memory[self._offsets[LEFT_VAR]], self._memory[self._offsets[RIGHT_VAR]])

    @property
    def writes(self) -> list[VariableWrite]:
        """Every variable written by a client, oldest first (a copy)."""
        with self._lock:
            return list(self._writes)

    def clear_writes(self) -> None:
        with self._lock:
            self._writes.clear()

    def get_variable(self, name: str) -> list[int]:
        """Return a named variable of the robot, or of the loaded program."""
        with self._lock:
            if name in self.program_variables and name not in self._offsets:
                off, size = self.program_variables[name]
                return list(self._memory[off:off + size])
            off = self._offsets[name]
            return list(self._memory[off:off + self._sizes[name]])

    def set_variable(self, name: str, values: Sequence[float] | float) -> None:
        """Set any named variable from the robot's side (not logged as a client write)."""
        vals = [int16(v) for v in (values if isinstance(values, (list, tuple)) else [values])]
        if len(vals) != self._sizes[name]:
            raise ValueError(f"{name} has {self._sizes[name]} values, got {len(vals)}")
        self._set(name, vals, log_write=False)

    @property
    def variable_names(self) -> list[str]:
        return [n for n, _ in THYMIO_II_VARIABLES]

    def wait_for(self, predicate: Callable[["FakeThymio"], bool], timeout: float = 2.0) -> bool:
        """
        Wait until ``predicate(self)`` holds (re-checked on every memory change).

        False on time-out.
        """
        deadline = time.monotonic() + timeout
        with self._changed:
            while not predicate(self):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._changed.wait(min(left, POLL))
        return True

    def _set(self, name: str, vals: list[int], *, log_write: bool, protocol: str = "") -> None:
        with self._lock:
            off = self._offsets[name]
            self._memory[off:off + len(vals)] = vals
            if log_write:
                self._writes.append(VariableWrite(time.monotonic(), name, tuple(vals), protocol))
                self._after_client_write({name})
            self._version += 1
            self._changed.notify_all()
        if self._tdm is not None:
            self._tdm.variables_changed([name])

    def _write_span(self, start: int, words: list[int], protocol: str) -> None:
        """
        Update memory with the ``words`` a client wrote at ``start``.

        Log them per named variable.
        """
        with self._lock:
            end = min(start + len(words), self.variables_size)
            if start >= end:
                return
            self._memory[start:end] = [int16(w) for w in words[: end - start]]
            now = time.monotonic()
            touched = set()
            for var_name, size in THYMIO_II_VARIABLES:
                off = self._offsets[var_name]
                lo, hi = max(off, start), min(off + size, end)
                if lo < hi:
                    touched.add(var_name)
                    self._writes.append(
                        VariableWrite(now, var_name, tuple(self._memory[lo:hi]), protocol)
                    )
            self._after_client_write(touched)
            self._version += 1
            self._changed.notify_all()
        log.debug("client wrote %d word(s) at %d: %s", end - start, start, sorted(touched))

    def _after_client_write(self, names: set[str]) -> None:
        # the firmware's motor controller: the measured speed follows the target (ideal motors)
        for side in ("left", "right"):
            if f"motor.{side}.target" in names:
                target = self._memory[self._offsets[f"motor.{side}.target"]]
                self._memory[self._offsets[f"motor.{side}.speed"]] = target
