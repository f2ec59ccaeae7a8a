"""
The fake robot's firmware loop: runs the loaded program's events as a Thymio II does.

:class:`FakeFirmware` is the part of :class:`~thymio_adapt.hardware.fake_thymio.FakeThymio` that
runs one event of the program on the :class:`~thymio_adapt.hardware.aseba_vm.AsebaVM` and then
does what the firmware does after it (motor targets), and fires the periodic events (``timer0`` /
``timer1`` every ``timer.period`` ms, ``prox`` at 10 Hz) on the fake's firmware thread.
"""

from __future__ import annotations

import logging
import time

from thymio_adapt.hardware.aseba_messages import VM_STEP_BY_STEP_MASK
from thymio_adapt.hardware.aseba_vm import EVENT_INIT
from thymio_adapt.hardware.fake_connections import POLL
from thymio_adapt.hardware.thymio_ii_firmware import LEFT_VAR, RIGHT_VAR, THYMIO_II_EVENTS

# the public module's logger: the whole fake logs under one name
log = logging.getLogger("thymio_adapt.hardware.fake_thymio")


class FakeFirmware:
    """
    The VM events and timers of a :class:`~thymio_adapt.hardware.fake_thymio.FakeThymio`.

    Uses its VM, memory and lock (``vm``, ``_vm_flags``, ``_memory``, ``_offsets``, ``_lock``,
    ``_changed``, ``_stop``, ``vm_motor_events``).
    """

    @property
    def program_running(self) -> bool:
        """Tell whether a program is loaded and the VM runs it (not stopped, paused or failed)."""
        return (
            not (self._vm_flags & VM_STEP_BY_STEP_MASK)
            and self.vm.handler(EVENT_INIT) is not None
            and self.vm.error is None
        )

    def _run_vm_event(self, event: int) -> None:
        """
        Run one event of the loaded program (caller holds the lock).

        Then do what the firmware does after it: the motor controller follows the targets.
        """
        before = (self._memory[self._offsets[LEFT_VAR]], self._memory[self._offsets[RIGHT_VAR]])
        if not self.vm.run_event(event):
            return
        if self.vm.error is not None:
            log.warning("FakeThymio VM stopped: %s", self.vm.error)
        after = (self._memory[self._offsets[LEFT_VAR]], self._memory[self._offsets[RIGHT_VAR]])
        if after != before:
            self._after_client_write({LEFT_VAR, RIGHT_VAR})
            self.vm_motor_events.append((time.monotonic(), after))
        self._version += 1
        self._changed.notify_all()

    def _local_event(self, name: str) -> int:
        return 0xFFFE - [n for n, _ in THYMIO_II_EVENTS].index(name)

    def _firmware_loop(self) -> None:
        """
        Run the firmware's periodic events.

        timer0 and timer1 every ``timer.period[0/1]`` ms (when > 0), prox at 10 Hz; each runs the
        program's handler, if any, while the VM runs.
        """
        timer_off = self._offsets["timer.period"]
        events = {
            "timer0": self._local_event("timer0"),
            "timer1": self._local_event("timer1"),
            "prox": self._local_event("prox"),
        }
        due: dict[str, float] = {}
        while not self._stop.is_set():
            now = time.monotonic()
            with self._lock:
                running = not (self._vm_flags & VM_STEP_BY_STEP_MASK)
                periods = {
                    "timer0": self._memory[timer_off] / 1000.0,
                    "timer1": self._memory[timer_off + 1] / 1000.0,
                    "prox": 0.1,
                }
                for name, period in periods.items():
                    if period <= 0 or not running:
                        due.pop(name, None)
                        continue
                    if name not in due:
                        due[name] = now + period
                    elif now >= due[name]:
                        due[name] = max(
                            due[name] + period, now
                        )  # no catch-up bursts after a stall
                        self._run_vm_event(events[name])
            wake = min(due.values(), default=now + POLL)
            self._stop.wait(max(0.0005, min(POLL, wake - time.monotonic())))
