"""The Aseba virtual machine of a Thymio II, for the fake robot -- and the watchdog program the
HAL loads onto real robots.

:class:`AsebaVM` executes Aseba bytecode as the firmware does (aseba ``vm/vm.c``): an event table
at the start of the bytecode (word 0: its size; then ``(event id, address)`` pairs; ``init`` is
0xffff, the robot's local event *i* is ``0xfffe - i``), a 16-bit word stack, and the instruction
set stop / push.s / push / load / store / load.ind / store.ind / unary / binary / jump /
conditional branch (``if`` and ``when``) / emit / callsub / ret; native calls are refused (the
VM stops with an error, as a real one does on a fault). Each event
runs to its ``stop``; a bound on steps stands in for the firmware's watchdog reset.

:data:`WATCHDOG_ASM` is the robot-side safety program (assembly for ``thymiodirect``'s
assembler): every ``timer0`` period (``WATCHDOG_PERIOD_MS``) it counts a user variable up; when
the host has not reset it to 0 for ``WATCHDOG_LIMIT`` periods (0.5 s) it sets both motor targets
to 0. The HAL resets the counter with every wheel command, so a dead HAL, controller, link or
computer stops the robot within 0.5 s -- on the robot's own timer.

Standard library only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

EVENT_INIT = 0xFFFF
WATCHDOG_PERIOD_MS = 50
WATCHDOG_LIMIT = 10      # periods: 10 x 50 ms = 0.5 s without a command -> motors to zero

#: The watchdog program (thymiodirect assembler syntax; symbols from the robot's description).
WATCHDOG_ASM = f"""
; thymio_adapt robot-side watchdog: motors to zero 0.5 s after the last command from the host
wd_age:
    equ _userdata          ; timer periods since the host's last command (the host writes 0)
    dc end_toc             ; event table: its size, then (event, address) pairs
    dc _ev.init, init
    dc _ev.timer0, tick
end_toc:
init:
    push {WATCHDOG_PERIOD_MS}
    store timer.period     ; timer0 every {WATCHDOG_PERIOD_MS} ms
    push.s 0
    store wd_age
    stop
tick:
    load wd_age
    push.s 1
    add
    store wd_age
    load wd_age
    push.s {WATCHDOG_LIMIT}
    jump.if.not lt, expired
    stop
expired:
    push.s 0
    store motor.left.target
    push.s 0
    store motor.right.target
    push.s {WATCHDOG_LIMIT}
    store wd_age           ; stays expired (no overflow) until the host writes 0
    stop
"""


class VMError(RuntimeError):
    """The program did something the VM refuses (the real one stops and reports it)."""


def _s16(v: int) -> int:
    return ((v + 0x8000) & 0xFFFF) - 0x8000


def _s12(v: int) -> int:
    v &= 0x0FFF
    return v - 0x1000 if v & 0x0800 else v


def _binary(op: int, a: int, b: int) -> int:
    if op == 0:
        return _s16(a << (b & 0xF))
    if op == 1:
        return _s16(a >> (b & 0xF))
    if op == 2:
        return _s16(a + b)
    if op == 3:
        return _s16(a - b)
    if op == 4:
        return _s16(a * b)
    if op in (5, 6):
        if b == 0:
            raise VMError("division by zero")
        q = int(a / b)                      # C truncation
        return _s16(q if op == 5 else a - q * b)
    if op == 7:
        return _s16(a | b)
    if op == 8:
        return _s16(a ^ b)
    if op == 9:
        return _s16(a & b)
    comparisons = {10: a == b, 11: a != b, 12: a > b, 13: a >= b, 14: a < b, 15: a <= b,
                   16: bool(a) or bool(b), 17: bool(a) and bool(b)}
    if op in comparisons:
        return int(comparisons[op])
    raise VMError(f"unknown binary operator {op}")


@dataclass
class AsebaVM:
    """One node's VM over ``memory`` (the variable words, shared with the host protocol)."""

    memory: list[int]
    bytecode: list[int] = field(default_factory=lambda: [0] * 1534)
    stack_size: int = 32
    max_steps: int = 20_000
    on_emit: Callable[[int, list[int]], None] | None = None
    error: str | None = None
    executed_events: int = 0

    def load(self, address: int, words: list[int]) -> None:
        for i, w in enumerate(words):
            if 0 <= address + i < len(self.bytecode):
                self.bytecode[address + i] = w & 0xFFFF
        self.error = None

    def handler(self, event: int) -> int | None:
        """The address of ``event``'s code, or None (no handler: nothing runs)."""
        size = self.bytecode[0]
        if not 1 <= size <= len(self.bytecode):
            return None
        for i in range(1, size - 1, 2):
            if self.bytecode[i] == event:
                return self.bytecode[i + 1]
        return None

    def run_event(self, event: int) -> bool:
        """Run ``event``'s handler to its ``stop``. Returns whether something ran."""
        pc = self.handler(event)
        if pc is None or self.error is not None:
            return False
        try:
            self._run(pc)
        except VMError as exc:
            self.error = str(exc)
        self.executed_events += 1
        return True

    def _run(self, pc: int) -> None:
        mem, code = self.memory, self.bytecode
        stack: list[int] = []

        def push(v: int) -> None:
            if len(stack) >= self.stack_size:
                raise VMError("stack overflow")
            stack.append(_s16(v))

        def pop() -> int:
            if not stack:
                raise VMError("stack underflow")
            return stack.pop()

        def addr(a: int) -> int:
            if not 0 <= a < len(mem):
                raise VMError(f"data address {a} out of range")
            return a

        for _ in range(self.max_steps):
            if not 0 <= pc < len(code):
                raise VMError(f"pc {pc} out of the bytecode")
            ins = code[pc]
            kind, arg = ins >> 12, ins & 0x0FFF
            if kind == 0x0:                       # stop
                return
            if kind == 0x1:                       # push.s
                push(_s12(arg))
                pc += 1
            elif kind == 0x2:                     # push (next word)
                push(code[pc + 1])
                pc += 2
            elif kind == 0x3:                     # load
                push(mem[addr(arg)])
                pc += 1
            elif kind == 0x4:                     # store
                mem[addr(arg)] = pop()
                pc += 1
            elif kind == 0x5:                     # load.ind (size in the next word)
                index, size = pop(), code[pc + 1]
                if not 0 <= index < size:
                    raise VMError(f"array index {index} out of 0..{size - 1}")
                push(mem[addr(arg + index)])
                pc += 2
            elif kind == 0x6:                     # store.ind
                index, size = pop(), code[pc + 1]
                value = pop()
                if not 0 <= index < size:
                    raise VMError(f"array index {index} out of 0..{size - 1}")
                mem[addr(arg + index)] = value
                pc += 2
            elif kind == 0x7:                     # unary
                v = pop()
                push(-v if arg == 0 else abs(v) if arg == 1 else ~v)
                pc += 1
            elif kind == 0x8:                     # binary: second from top (op) top
                b, a = pop(), pop()
                push(_binary(arg & 0xFF, a, b))
                pc += 1
            elif kind == 0x9:                     # jump (relative)
                pc += _s12(arg)
            elif kind == 0xA:                     # conditional branch (if / when)
                b, a = pop(), pop()
                result = _binary(ins & 0xFF, a, b)
                is_when, was_true = bool(ins & 0x100), bool(ins & 0x200)
                disp = _s16(code[pc + 1])
                here = pc
                pc = pc + 2 if result and not (is_when and was_true) else pc + disp
                if is_when:
                    code[here] = (ins | 0x200) if result else (ins & ~0x200)
            elif kind == 0xB:                     # emit id, address, size
                start, size = code[pc + 1], code[pc + 2]
                data = [mem[addr(start + i)] for i in range(size)]
                if self.on_emit is not None:
                    self.on_emit(arg, data)
                pc += 3
            elif kind == 0xC:                     # native call: none is provided by this VM
                raise VMError(f"native function {arg} is not available")
            elif kind == 0xD:                     # callsub
                push(pc + 1)
                pc = arg
            elif kind == 0xE:                     # ret
                pc = pop() & 0xFFFF
            else:
                raise VMError(f"unknown instruction 0x{ins:04x} at {pc}")
        raise VMError(f"event did not stop within {self.max_steps} steps")
