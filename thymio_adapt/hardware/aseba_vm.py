"""
The Aseba virtual machine of a Thymio II (for the fake robot) and the watchdog program.

The watchdog program is what the HAL loads onto real robots.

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

:data:`WATCHDOG_SOURCE` is the same program in the Aseba language, for the Thymio Device Manager,
which takes source code and compiles it itself (tdmclient's ``compile``); :func:`compile_aseba`
compiles the small part of the language it uses (``var``, assignments of sums and differences,
``if <comparison> then ... end``, ``onevent``) to the same kind of bytecode, so the fake TDM runs
what it is sent on :class:`AsebaVM`. Anything outside that part is a :class:`CompileError`
naming the line, as the TDM reports a compilation failure.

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


#: The watchdog in the Aseba language (for the TDM): the same behaviour as WATCHDOG_ASM. ``wd_age``
#: is the program's first variable; the host writes 0 to it with every command.
WATCHDOG_SOURCE = f"""# thymio_adapt robot-side watchdog: motors to zero 0.5 s after the last one
var wd_age = 0
timer.period[0] = {WATCHDOG_PERIOD_MS}

onevent timer0
    wd_age = wd_age + 1
    if wd_age >= {WATCHDOG_LIMIT} then
        motor.left.target = 0
        motor.right.target = 0
        wd_age = {WATCHDOG_LIMIT}
    end
"""
#: the variable the host resets with every command (both programs)
WATCHDOG_VARIABLE = "wd_age"


class CompileError(ValueError):
    """Source the compiler does not take; ``line`` (1-based) and ``column`` say where."""

    def __init__(self, message: str, line: int, column: int = 0):
        super().__init__(f"line {line}: {message}")
        self.message, self.line, self.column = message, line, column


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
        """Return the address of ``event``'s code, or None (no handler: nothing runs)."""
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


# -- a compiler for the part of the Aseba language the watchdog uses ------------------------------
_COMPARISONS = {"==": 10, "!=": 11, ">": 12, ">=": 13, "<": 14, "<=": 15}
_ADDITIVE = {"+": 2, "-": 3}
#: keywords of the language this compiler does not take
_UNSUPPORTED = {"while", "for", "do", "when", "else", "elseif", "call", "callsub", "sub", "emit",
                "return", "const", "step", "in", "abs", "not", "and", "or"}


def _tokens(text: str, line: int) -> list[tuple[str, int]]:
    """(token, column) of one line; ``#`` starts a comment."""
    import re

    out, pos = [], 0
    text = text.split("#", 1)[0]
    pattern = re.compile(r"\s*(?:(\d+)|([A-Za-z_][\w.]*)|(==|!=|>=|<=|[-+<>=\[\](),]))")
    while pos < len(text):
        if not text[pos:].strip():
            break
        m = pattern.match(text, pos)
        if m is None or m.end() == pos:
            raise CompileError(f"unexpected character {text[pos:].strip()[0]!r}", line, pos + 1)
        out.append((m.group(m.lastindex), m.start(m.lastindex) + 1))
        pos = m.end()
    return out


@dataclass
class _Compiler:
    variables: dict[str, tuple[int, int]]
    events: dict[str, int]
    user_start: int
    user_size: int
    code: list[int] = field(default_factory=list)
    user: dict[str, tuple[int, int]] = field(default_factory=dict)

    def address(self, toks: list, i: int, line: int) -> tuple[int, int]:
        """
        Return the address of the variable (or constant-indexed element) at ``toks[i]``.

        Also return the index of the token after it.
        """
        name, col = toks[i]
        known = self.user.get(name) or self.variables.get(name)
        if known is None:
            raise CompileError(f"{name!r} is not a variable", line, col)
        offset, size = known
        if i + 1 < len(toks) and toks[i + 1][0] == "[":
            if i + 3 >= len(toks) or not toks[i + 2][0].isdigit() or toks[i + 3][0] != "]":
                raise CompileError("only constant array indices are supported", line, col)
            index = int(toks[i + 2][0])
            if not 0 <= index < size:
                raise CompileError(f"index {index} out of {name}[0..{size - 1}]", line, col)
            return offset + index, i + 4
        if size != 1:
            raise CompileError(f"{name!r} is an array of {size}: give an index", line, col)
        return offset, i + 1

    def push(self, value: int, line: int) -> None:
        if not -32768 <= value <= 65535:
            raise CompileError(f"constant {value} does not fit in 16 bits", line)
        if -2048 <= value <= 2047:
            self.code.append(0x1000 | (value & 0x0FFF))
        else:
            self.code.extend([0x2000, value & 0xFFFF])

    def operand(self, toks: list, i: int, line: int) -> int:
        tok, col = toks[i] if i < len(toks) else ("end of line", 0)
        if tok.isdigit():
            self.push(int(tok), line)
            return i + 1
        if tok == "(":
            i = self.expression(toks, i + 1, line)
            if i >= len(toks) or toks[i][0] != ")":
                raise CompileError("missing ')'", line, col)
            return i + 1
        if tok[0].isalpha() or tok[0] == "_":
            addr, i = self.address(toks, i, line)
            self.code.append(0x3000 | addr)
            return i
        raise CompileError(f"unexpected {tok!r}", line, col)

    def expression(self, toks: list, i: int, line: int) -> int:
        i = self.operand(toks, i, line)
        while i < len(toks) and toks[i][0] in _ADDITIVE:
            op = _ADDITIVE[toks[i][0]]
            i = self.operand(toks, i + 1, line)
            self.code.append(0x8000 | op)
        return i

    def statement(self, toks: list, line: int, blocks: list) -> None:
        head, col = toks[0]
        if head in _UNSUPPORTED:
            raise CompileError(f"{head!r} is not supported by this compiler", line, col)
        if head == "var":
            if len(toks) < 2 or toks[1][0] in self.user or toks[1][0] in self.variables:
                raise CompileError("var needs a new name", line, col)
            name = toks[1][0]
            if self.user_start + len(self.user) >= self.user_start + self.user_size:
                raise CompileError("no room left for variables", line, col)
            self.user[name] = (self.user_start + len(self.user), 1)
            if len(toks) > 2:
                if toks[2][0] != "=":
                    raise CompileError("expected '=' after the variable's name", line, toks[2][1])
                self._assign(self.user[name][0], toks, 3, line)
            return
        if head == "if":
            cmp = next((k for k, (t, _) in enumerate(toks) if t in _COMPARISONS), None)
            if cmp is None or toks[-1][0] != "then":
                raise CompileError("only 'if <a> <comparison> <b> then' is supported", line, col)
            if self.expression(toks, 1, line) != cmp \
                    or self.expression(toks, cmp + 1, line) != len(toks) - 1:
                raise CompileError("malformed condition", line, col)
            # branch when false; its displacement is set at 'end'
            self.code.extend([0xA000 | _COMPARISONS[toks[cmp][0]], 0])
            blocks.append(len(self.code) - 2)
            return
        if head == "end":
            if not blocks or len(toks) != 1:
                raise CompileError("'end' without 'if'", line, col)
            branch = blocks.pop()
            self.code[branch + 1] = (len(self.code) - branch) & 0xFFFF
            return
        addr, i = self.address(toks, 0, line)
        if i >= len(toks) or toks[i][0] != "=":
            raise CompileError("expected an assignment", line, col)
        self._assign(addr, toks, i + 1, line)

    def _assign(self, addr: int, toks: list, i: int, line: int) -> None:
        if self.expression(toks, i, line) != len(toks):
            raise CompileError(f"unexpected {toks[-1][0]!r}", line, toks[-1][1])
        self.code.append(0x4000 | addr)


def compile_aseba(source: str, variables: dict[str, tuple[int, int]], events: dict[str, int],
                  user_start: int, user_size: int) -> tuple[list[int], dict[str, tuple[int, int]]]:
    """
    Bytecode of ``source`` and its own variables ``{name: (address, size)}``.

    ``variables``: the robot's ``{name: (address, size)}``; ``events``: its local events ``{name:
    id}``; the program's variables are placed from ``user_start`` (``user_size`` words). The code
    layout is the Aseba compiler's: the event table, then the init code (statements before the
    first ``onevent``), then each handler, each ending with ``stop``.
    """
    sections: list[tuple[int, list]] = [(EVENT_INIT, [])]
    for n, text in enumerate(source.splitlines(), start=1):
        toks = _tokens(text, n)
        if not toks:
            continue
        if toks[0][0] == "onevent":
            if len(toks) != 2 or toks[1][0] not in events:
                what = " ".join(t for t, _ in toks[1:])
                raise CompileError(f"unknown event {what!r}", n, toks[0][1])
            if any(ev == events[toks[1][0]] for ev, _ in sections):
                raise CompileError(f"a second handler of {toks[1][0]!r}", n, toks[0][1])
            sections.append((events[toks[1][0]], []))
            continue
        sections[-1][1].append((n, toks))
    c = _Compiler(variables, events, user_start, user_size)
    table = 1 + 2 * len(sections)
    c.code = [0] * table
    c.code[0] = table
    for k, (event, lines) in enumerate(sections):
        c.code[1 + 2 * k], c.code[2 + 2 * k] = event, len(c.code)
        blocks: list[int] = []
        for n, toks in lines:
            c.statement(toks, n, blocks)
        if blocks:
            raise CompileError("'if' without 'end'", lines[-1][0] if lines else 1)
        c.code.append(0x0000)
    return c.code, dict(c.user)
