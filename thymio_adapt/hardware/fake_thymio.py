"""
A fake Thymio II on a local TCP port that speaks the robot's real protocols.

:class:`FakeThymio` lets the real client libraries, unmodified, talk to "a robot" on a machine
without one: the tests of :mod:`thymio_adapt.hardware.thymio_link`, and dry runs of the HAL node
(``python -m thymio_adapt.hardware.fake_thymio --port 33333``). It binds 127.0.0.1 only.

Two protocols, chosen with ``protocol=``:

``"aseba"`` (default)
    The Aseba binary protocol, as a Thymio II node behind a TCP Aseba switch (asebaswitch, the
    Thymio simulator) would speak it; this is what ``thymiodirect`` uses (its ``Connection.tcp``
    / ``Thymio(use_tcp=True, ...)``; over USB it is the same protocol on a serial port). Frames:
    ``uint16 payload length, uint16 source node, uint16 message type, payload``, little endian.
    Handled, as the Aseba VM firmware handles them (``AsebaVMDebugMessage``):

    ==========================  =================================================================
    request                     reply (source = the fake's node id)
    ==========================  =================================================================
    LIST_NODES 0xa011           NODE_PRESENT 0x900c (protocol version)
    GET_DESCRIPTION 0xa000      full description, only if the asked version is <= 4 (as firmware)
    GET_NODE_DESCRIPTION 0xa010 DESCRIPTION 0x9000, then one NAMED_VARIABLE_DESCRIPTION 0x9001 per
                                variable, LOCAL_EVENT_DESCRIPTION 0x9002 per event,
                                NATIVE_FUNCTION_DESCRIPTION 0x9003 per native function
    GET_NODE_DESCRIPTION_       the head (fragment < 0), everything (-2) or the n-th item
    FRAGMENT 0xa015
    GET_DEVICE_INFO 0xa012      DEVICE_INFO 0x900d for UUID (1) and NAME (2)
    GET_VARIABLES 0xa00b        VARIABLES 0x9005 (start, words), split into <= 257-word messages
    SET_VARIABLES 0xa00c        none (variables written, logged in :attr:`FakeThymio.writes`)
    RESET/RUN/PAUSE/STEP/STOP/  EXECUTION_STATE_CHANGED 0x900a (pc 0, VM flags)
    GET_EXECUTION_STATE,
    SET_BYTECODE (loaded into
    the VM; RESET sets up init,
    RUN runs it)
    ==========================  =================================================================

    The loaded program runs as on the robot: :class:`~thymio_adapt.hardware.aseba_vm.AsebaVM`
    executes its bytecode on this variable memory, its ``init`` event on RUN after a RESET, and
    the firmware's periodic events (``timer0``/``timer1`` every ``timer.period[0/1]`` ms, ``prox``
    at 10 Hz) on a thread of the fake; motor targets the program writes are the robot's
    (:attr:`FakeThymio.vm_motor_events` logs them). That is how the HAL's watchdog program
    (``aseba_vm.WATCHDOG_ASM``) stops the fake's motors when the HAL dies.

    Commands addressed to another node id are ignored, like the firmware does; user events
    (type < 0x8000), breakpoints and GET_CHANGED_VARIABLES (v7) are ignored. Replies go to every
    connected client (a switch broadcasts the bus). The node description is the Thymio II
    firmware's (variable table, local events, native functions; see :data:`THYMIO_II_VARIABLES`),
    so variable offsets are the real robot's.

``"tdm"``
    The Thymio Device Manager's protocol (FlatBuffers packets with a uint32 length prefix on TCP),
    what ``tdmclient`` speaks. Requests are answered by ``tdmclient``'s own reference server logic
    (:class:`tdmclient.ServerHandler`: handshake, nodes changed, VM description, lock/unlock,
    watch, set variables, ...) wrapped here with a localhost-only listener, clean shutdown, a lock
    that is released when its client disconnects, and VARIABLES_CHANGED pushed to watching clients
    when :meth:`FakeThymio.set_proximity` changes the sensors. COMPILE_AND_LOAD_CODE_ON_VM compiles
    the Aseba source as the TDM does (:func:`~thymio_adapt.hardware.aseba_vm.compile_aseba`, the
    part of the language the watchdog uses; anything else is a compilation failure sent back with
    its line) and loads it into the same VM; SET_VM_EXECUTION_STATE run / stop / reset drive it,
    and the program's own variables can be set by name. Needs ``tdmclient`` installed.

With ``serial=True`` (Aseba only, POSIX) the fake also opens a pseudo-terminal and serves the same
node on it, point to point like a robot on USB: :attr:`FakeThymio.serial_port` (``/dev/pts/N``) is
the port to give ``thymiodirect`` / pyserial.

Values live in one variable memory shared by both protocols (signed 16-bit words): set the
proximity sensors with :meth:`FakeThymio.set_proximity`, read what clients wrote with
:attr:`FakeThymio.motor_targets` and :attr:`FakeThymio.writes`. ``responsive = False`` makes the
fake accept connections and then ignore everything (a robot switched off behind its switch, or a
hung one): the way to test client time-outs.
"""

from __future__ import annotations

import argparse
import collections
import errno
import logging
import os
import select
import signal
import socket
import struct
import threading
import time
import uuid
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

from thymio_adapt.hardware.aseba_vm import EVENT_INIT, AsebaVM, CompileError, compile_aseba

log = logging.getLogger(__name__)

HOST = "127.0.0.1"
DEFAULT_ASEBA_PORT = 33333  # ASEBA_DEFAULT_PORT (asebaswitch, simulators)
DEFAULT_TDM_PORT = 8596  # tdmclient.Client.DEFAULT_TDM_PORT

#: Thymio II named variables (name, size in words), in firmware order (aseba-target-thymio2,
#: skel-usb-user.c), so that offsets are those of a real robot.
THYMIO_II_VARIABLES: tuple[tuple[str, int], ...] = (
    ("_id", 1),
    ("event.source", 1),
    ("event.args", 32),
    ("_fwversion", 2),
    ("_productId", 1),
    ("buttons._raw", 5),
    ("button.backward", 1),
    ("button.left", 1),
    ("button.center", 1),
    ("button.forward", 1),
    ("button.right", 1),
    ("buttons._mean", 5),
    ("buttons._noise", 5),
    ("prox.horizontal", 7),
    ("prox.comm.rx._payloads", 7),
    ("prox.comm.rx._intensities", 7),
    ("prox.comm.rx", 1),
    ("prox.comm.tx", 1),
    ("prox.ground.ambiant", 2),
    ("prox.ground.reflected", 2),
    ("prox.ground.delta", 2),
    ("motor.left.target", 1),
    ("motor.right.target", 1),
    ("_vbat", 2),
    ("_imot", 2),
    ("motor.left.speed", 1),
    ("motor.right.speed", 1),
    ("motor.left.pwm", 1),
    ("motor.right.pwm", 1),
    ("_integrator", 2),
    ("acc", 3),
    ("leds.top", 3),
    ("leds.bottom.left", 3),
    ("leds.bottom.right", 3),
    ("leds.circle", 8),
    ("temperature", 1),
    ("rc5.address", 1),
    ("rc5.command", 1),
    ("mic.intensity", 1),
    ("mic.threshold", 1),
    ("mic._mean", 1),
    ("timer.period", 2),
    ("acc._tap", 1),
    ("sd.present", 1),
)

#: Thymio II local events (name, description).
THYMIO_II_EVENTS: tuple[tuple[str, str], ...] = (
    ("button.backward", "Backward button status changed"),
    ("button.left", "Left button status changed"),
    ("button.center", "Center button status changed"),
    ("button.forward", "Forward button status changed"),
    ("button.right", "Right button status changed"),
    ("buttons", "Buttons values updated"),
    ("prox", "Proximity values updated"),
    ("prox.comm", "Data received on the proximity communication"),
    ("tap", "A tap is detected"),
    ("acc", "Accelerometer values updated"),
    ("mic", "Fired when microphone intensity is above threshold"),
    ("sound.finished", "Fired when the playback of a user initiated sound is finished"),
    ("temperature", "Temperature value updated"),
    ("rc5", "RC5 message received"),
    ("motor", "Motor timer"),
    ("timer0", "Timer 0"),
    ("timer1", "Timer 1"),
)

#: Thymio II native functions (name, parameter sizes; -1 = any size, as in the firmware).
THYMIO_II_NATIVES: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("_system_reboot", ()),
    ("_system_settings_read", (1, 1)),
    ("_system_settings_write", (1, 1)),
    ("_system_settings_flash", ()),
    ("math.copy", (-1, -1)),
    ("math.fill", (-1, 1)),
    ("math.addscalar", (-1, -1, 1)),
    ("math.add", (-1, -1, -1)),
    ("math.sub", (-1, -1, -1)),
    ("math.mul", (-1, -1, -1)),
    ("math.div", (-1, -1, -1)),
    ("math.min", (-1, -1, -1)),
    ("math.max", (-1, -1, -1)),
    ("math.clamp", (-1, -1, -1, -1)),
    ("math.dot", (1, -1, -1, 1)),
    ("math.stat", (-1, 1, 1, 1)),
    ("math.argbounds", (-1, 1, 1)),
    ("math.sort", (-1,)),
    ("math.muldiv", (-1, -1, -1, -1)),
    ("math.atan2", (-1, -1, -1)),
    ("math.sin", (-1, -1)),
    ("math.cos", (-1, -1)),
    ("math.rot2", (2, 2, 1)),
    ("math.sqrt", (-1, -1)),
    ("math.rand", (-1,)),
    ("_leds.set", (1, 1)),
    ("sound.record", (1,)),
    ("sound.play", (1,)),
    ("sound.replay", (1,)),
    ("sound.system", (1,)),
    ("leds.circle", (1, 1, 1, 1, 1, 1, 1, 1)),
    ("leds.top", (1, 1, 1)),
    ("leds.bottom.left", (1, 1, 1)),
    ("leds.bottom.right", (1, 1, 1)),
    ("sound.freq", (1, 1)),
    ("leds.buttons", (1, 1, 1, 1)),
    ("leds.prox.h", (1, 1, 1, 1, 1, 1, 1, 1)),
    ("leds.prox.v", (1, 1)),
    ("leds.rc", (1,)),
    ("leds.sound", (1,)),
    ("leds.temperature", (1, 1)),
    ("sound.wave", (142,)),
    ("prox.comm.enable", (1,)),
    ("sd.open", (1, 1)),
    ("sd.write", (-1, 1)),
    ("sd.read", (-1, 1)),
    ("sd.seek", (1, 1)),
    ("_rf.nodeid", (1,)),
    ("_poweroff", ()),
)

PROX_VAR = "prox.horizontal"
LEFT_VAR = "motor.left.target"
RIGHT_VAR = "motor.right.target"

# Aseba message types (aseba/common/consts.h)
MSG_DESCRIPTION = 0x9000
MSG_NAMED_VARIABLE_DESCRIPTION = 0x9001
MSG_LOCAL_EVENT_DESCRIPTION = 0x9002
MSG_NATIVE_FUNCTION_DESCRIPTION = 0x9003
MSG_VARIABLES = 0x9005
MSG_EXECUTION_STATE_CHANGED = 0x900A
MSG_NODE_PRESENT = 0x900C
MSG_DEVICE_INFO = 0x900D
MSG_GET_DESCRIPTION = 0xA000
MSG_SET_BYTECODE = 0xA001
MSG_RESET = 0xA002
MSG_RUN = 0xA003
MSG_PAUSE = 0xA004
MSG_STEP = 0xA005
MSG_STOP = 0xA006
MSG_GET_EXECUTION_STATE = 0xA007
MSG_GET_VARIABLES = 0xA00B
MSG_SET_VARIABLES = 0xA00C
MSG_GET_NODE_DESCRIPTION = 0xA010
MSG_LIST_NODES = 0xA011
MSG_GET_DEVICE_INFO = 0xA012
MSG_GET_NODE_DESCRIPTION_FRAGMENT = 0xA015

_MSG_NAMES = {
    MSG_GET_DESCRIPTION: "GET_DESCRIPTION",
    MSG_SET_BYTECODE: "SET_BYTECODE",
    MSG_RESET: "RESET",
    MSG_RUN: "RUN",
    MSG_PAUSE: "PAUSE",
    MSG_STEP: "STEP",
    MSG_STOP: "STOP",
    MSG_GET_EXECUTION_STATE: "GET_EXECUTION_STATE",
    0xA008: "BREAKPOINT_SET",
    0xA009: "BREAKPOINT_CLEAR",
    0xA00A: "BREAKPOINT_CLEAR_ALL",
    MSG_GET_VARIABLES: "GET_VARIABLES",
    MSG_SET_VARIABLES: "SET_VARIABLES",
    0xA00D: "WRITE_BYTECODE",
    0xA00E: "REBOOT",
    0xA00F: "SUSPEND_TO_RAM",
    MSG_GET_NODE_DESCRIPTION: "GET_NODE_DESCRIPTION",
    MSG_LIST_NODES: "LIST_NODES",
    MSG_GET_DEVICE_INFO: "GET_DEVICE_INFO",
    0xA013: "SET_DEVICE_INFO",
    0xA014: "GET_CHANGED_VARIABLES",
    MSG_GET_NODE_DESCRIPTION_FRAGMENT: "GET_NODE_DESCRIPTION_FRAGMENT",
}

DEVICE_INFO_UUID = 1
DEVICE_INFO_NAME = 2
VM_STEP_BY_STEP_MASK = 0x2
MAX_VARIABLES_PER_MESSAGE = 257  # ASEBA_MAX_EVENT_ARG_COUNT - 1 (start word): payload <= 516 bytes
ASEBA_PID_THYMIO2 = 8

_POLL = 0.05  # seconds: how often blocked server threads look at the stop flag


@dataclass(frozen=True)
class VariableWrite:
    """One variable written by a client (a SET_VARIABLES span is split per variable)."""

    t: float  # time.monotonic() at reception
    name: str
    values: tuple[int, ...]
    protocol: str  # "aseba" or "tdm"


def _int16(v: Any) -> int:
    """Return a Python number as a signed 16-bit word (wrapping like the robot's memory)."""
    v = int(round(float(v)))
    return ((v + 0x8000) & 0xFFFF) - 0x8000


class _Conn:
    """One accepted client: its socket, a send lock (replies and pushes come from two threads)."""

    def __init__(self, sock: Any, peer: Any, index: int, is_pty: bool = False):
        self.sock = sock
        self.peer = peer
        self.index = index
        self.is_pty = is_pty
        self.send_lock = threading.Lock()
        self.thread: threading.Thread | None = None
        self.alive = True
        self.state: dict[str, Any] = {}

    def send(self, data: bytes) -> None:
        with self.send_lock:
            if not self.alive:
                return
            try:
                self.sock.sendall(data)
            except OSError:
                self.alive = False


class _PtyEnd:
    """
    The master side of a pseudo-terminal with the socket methods :class:`_Conn` uses.

    Writes never block (bytes nobody reads are dropped, like on a serial line); the slave stays
    open here, so that clients may open and close the port at will.
    """

    def __init__(self) -> None:
        import tty

        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self._closed = False

    def recv(self, n: int) -> bytes:
        if self._closed:
            raise OSError(errno.EBADF, "pty closed")
        ready, _, _ = select.select([self.master], [], [], _POLL)
        if not ready:
            raise socket.timeout()
        try:
            return os.read(self.master, n)
        except BlockingIOError:
            raise socket.timeout() from None

    def sendall(self, data: bytes) -> None:
        view = memoryview(data)
        while view and not self._closed:
            try:
                view = view[os.write(self.master, view):]
            except BlockingIOError:
                return  # nobody reads the port: drop, like a serial line

    def shutdown(self, how: int) -> None:
        self._closed = True

    def close(self) -> None:
        self._closed = True
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


class FakeThymio:
    """
    A fake Thymio II on ``127.0.0.1:port`` (``port=0``: an ephemeral port, see :attr:`port`).

    ``protocol``: ``"aseba"`` (what ``thymiodirect`` speaks) or ``"tdm"`` (what ``tdmclient``
    speaks). ``node_id`` is the Aseba node id (``_id``); ``name`` the robot's name (Aseba device
    info, TDM node name). ``proximity``: initial ``prox.horizontal`` (7 values). ``serial``: also
    serve the node on a pseudo-terminal, :attr:`serial_port` (Aseba only).
    """

    def __init__(
        self,
        port: int = 0,
        *,
        protocol: str = "aseba",
        node_id: int = 52_006,
        name: str = "fake-thymio",
        protocol_version: int = 7,
        proximity: Sequence[float] | None = None,
        responsive: bool = True,
        serial: bool = False,
    ):
        if protocol not in ("aseba", "tdm"):
            raise ValueError(f"protocol must be 'aseba' or 'tdm', not {protocol!r}")
        if serial and protocol != "aseba":
            raise ValueError(
                "serial=True needs protocol='aseba' (the TDM is reached over TCP only)"
            )
        self.serial = serial
        self.serial_port: str | None = None  # the pty's path once started with serial=True
        if not 0 < node_id < 0xFFFF:
            raise ValueError(f"node_id must be in 1..65534, not {node_id}")
        self.protocol = protocol
        self.node_id = node_id
        self.name = name
        self.protocol_version = protocol_version
        self.uuid = uuid.uuid4()
        self.responsive = responsive
        self._requested_port = port

        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._offsets: dict[str, int] = {}
        self._sizes: dict[str, int] = {}
        offset = 0
        for var_name, size in THYMIO_II_VARIABLES:
            self._offsets[var_name] = offset
            self._sizes[var_name] = size
            offset += size
        self.named_size = offset
        self.variables_size = max(620, offset)  # the firmware's VM variable memory (words)
        self._memory = [0] * self.variables_size
        self._memory[self._offsets["_id"]] = _int16(node_id)
        self._memory[self._offsets["_fwversion"]:self._offsets["_fwversion"] + 2] = [14, 0]
        self._memory[self._offsets["_productId"]] = ASEBA_PID_THYMIO2
        self._memory[self._offsets["temperature"]] = 250  # 25.0 degrees C
        self._memory[self._offsets["timer.period"]:self._offsets["timer.period"] + 2] = [0, 0]
        self._writes: list[VariableWrite] = []
        self._version = 0  # bumps on every memory change (TDM variable snapshot cache)
        self._snapshot_cache: tuple[int, dict[str, list[int]]] | None = None
        self._vm_flags = VM_STEP_BY_STEP_MASK
        # the robot's Aseba VM: runs what a client loads (SET_BYTECODE, RESET, RUN), on the
        # firmware's timers (aseba_vm.AsebaVM; timer0/timer1 from timer.period, prox at 10 Hz)
        self.vm = AsebaVM(self._memory, on_emit=self._emit)
        #: the loaded program's own variables {name: (address, size)} (TDM: compiled source)
        self.program_variables: dict[str, tuple[int, int]] = {}
        #: the Aseba source the TDM side last compiled and loaded (None: none)
        self.program_source: str | None = None
        self._init_pending = False
        self._firmware_thread: threading.Thread | None = None
        #: (time.monotonic(), (left, right)) each time the program changed the motor targets
        self.vm_motor_events: list[tuple[float, tuple[int, int]]] = []
        self.received: collections.Counter[str] = collections.Counter()

        self._stop = threading.Event()
        self._listener: socket.socket | None = None
        self._accept_thread: threading.Thread | None = None
        self._conns: list[_Conn] = []
        self._conn_count = 0
        self._tdm: _TDMSide | None = None
        if proximity is not None:
            self.set_proximity(proximity)

    # ----------------------------------------------------------------------------- lifecycle

    def start(self) -> "FakeThymio":
        """Bind 127.0.0.1, start listening and serving in background threads; returns self."""
        if self._accept_thread is not None:
            return self
        if self.protocol == "tdm":
            self._tdm = _TDMSide(self)
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind((HOST, self._requested_port))
        except OSError:
            listener.close()
            raise
        listener.listen(8)
        listener.settimeout(_POLL)
        self._listener = listener
        self._stop.clear()
        self._accept_thread = threading.Thread(
            target=self._accept_loop, name=f"FakeThymio-accept-{self.port}", daemon=True
        )
        self._accept_thread.start()
        self._firmware_thread = threading.Thread(
            target=self._firmware_loop, name=f"FakeThymio-vm-{self.port}", daemon=True
        )
        self._firmware_thread.start()
        if self.serial:
            end = _PtyEnd()
            self.serial_port = end.path
            with self._lock:
                self._conn_count += 1
                conn = _Conn(end, end.path, self._conn_count, is_pty=True)
                self._conns.append(conn)
            conn.thread = threading.Thread(
                target=self._serve,
                args=(conn,),
                name=f"FakeThymio-serial-{self.port}",
                daemon=True,
            )
            conn.thread.start()
        log.info("FakeThymio (%s) listening on %s:%d", self.protocol, HOST, self.port)
        return self

    def stop(self, timeout: float = 2.0) -> None:
        """Close every connection and the listener, and join all threads (idempotent)."""
        self._stop.set()
        thread = self._accept_thread
        if thread is not None:
            thread.join(timeout)
        with self._lock:
            conns = list(self._conns)
        for conn in conns:
            self._shutdown_conn(conn)
        for conn in conns:
            if conn.thread is not None and conn.thread is not threading.current_thread():
                conn.thread.join(timeout)
        if self._listener is not None:
            self._listener.close()
        if self._firmware_thread is not None:
            self._firmware_thread.join(timeout)
        leftover = [
            t.name
            for t in [thread, self._firmware_thread, *(c.thread for c in conns)]
            if t is not None and t.is_alive()
        ]
        self._firmware_thread = None
        self._accept_thread = None
        if leftover:
            raise RuntimeError(f"FakeThymio threads did not stop within {timeout} s: {leftover}")

    def __enter__(self) -> "FakeThymio":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def port(self) -> int:
        """Return the TCP port actually bound (after :meth:`start`)."""
        if self._listener is None:
            return self._requested_port
        return self._listener.getsockname()[1]

    @property
    def address(self) -> tuple[str, int]:
        return (HOST, self.port)

    @property
    def running(self) -> bool:
        return self._accept_thread is not None and not self._stop.is_set()

    @property
    def connection_count(self) -> int:
        """TCP clients currently connected (the serial end is not counted)."""
        with self._lock:
            return sum(1 for c in self._conns if c.alive and not c.is_pty)

    @property
    def threads(self) -> list[threading.Thread]:
        """Return the fake's live threads, for leak checks."""
        with self._lock:
            ts = [self._accept_thread, *(c.thread for c in self._conns)]
        return [t for t in ts if t is not None and t.is_alive()]

    # ----------------------------------------------------------------------------- robot state

    def set_proximity(self, values: Sequence[float]) -> None:
        """
        Set ``prox.horizontal`` (7 values; a real robot reads 0 ... ~4500).

        The values: left, center-left, center, center-right, right, rear-left, rear-right.
        """
        vals = [_int16(v) for v in values]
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
        vals = [_int16(v) for v in (values if isinstance(values, (list, tuple)) else [values])]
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
                self._changed.wait(min(left, _POLL))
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
            self._memory[start:end] = [_int16(w) for w in words[: end - start]]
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

    # ----------------------------------------------------------------------------- serving

    def _accept_loop(self) -> None:
        assert self._listener is not None
        while not self._stop.is_set():
            try:
                sock, peer = self._listener.accept()
            except socket.timeout:
                continue
            except OSError:
                break
            if peer[0] != HOST:  # cannot happen with a 127.0.0.1 bind; belt and braces
                sock.close()
                continue
            sock.settimeout(_POLL)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._conn_count += 1
                conn = _Conn(sock, peer, self._conn_count)
                self._conns = [
                    c for c in self._conns if c.alive or (c.thread and c.thread.is_alive())
                ]
                self._conns.append(conn)
            conn.thread = threading.Thread(
                target=self._serve,
                args=(conn,),
                name=f"FakeThymio-client-{self.port}-{conn.index}",
                daemon=True,
            )
            conn.thread.start()

    def _shutdown_conn(self, conn: _Conn) -> None:
        with conn.send_lock:
            conn.alive = False
        try:
            conn.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass

    def _recv_exact(self, conn: _Conn, n: int) -> bytes | None:
        """Exactly n bytes, or None once the client closed or the fake is stopping."""
        buf = bytearray()
        while len(buf) < n:
            if self._stop.is_set() or not conn.alive:
                return None
            try:
                chunk = conn.sock.recv(n - len(buf))
            except socket.timeout:
                continue
            except OSError:
                return None
            if not chunk:
                return None
            buf += chunk
        return bytes(buf)

    def _serve(self, conn: _Conn) -> None:
        log.debug("client %d connected from %s", conn.index, conn.peer)
        try:
            if self.protocol == "aseba":
                self._serve_aseba(conn)
            else:
                assert self._tdm is not None
                self._tdm.serve(conn)
        except Exception:  # a bug here must not take the process down, but must be visible
            log.exception("FakeThymio: client %d handler failed", conn.index)
        finally:
            with conn.send_lock:
                conn.alive = False
            if self._tdm is not None:
                self._tdm.disconnected(conn)
            try:
                conn.sock.close()
            except OSError:
                pass
            log.debug("client %d disconnected", conn.index)

    # ----------------------------------------------------------------------------- Aseba

    def _serve_aseba(self, conn: _Conn) -> None:
        while True:
            header = self._recv_exact(conn, 6)
            if header is None:
                return
            length, source, msg_type = struct.unpack("<HHH", header)
            payload = self._recv_exact(conn, length) if length else b""
            if payload is None:
                return
            if not self.responsive:
                continue
            name = _MSG_NAMES.get(
                msg_type, "USER_EVENT" if msg_type < 0x8000 else f"0x{msg_type:04x}"
            )
            with self._lock:
                self.received[name] += 1
            for reply_type, reply_payload in self._aseba_handle(msg_type, payload):
                self._aseba_reply(conn, reply_type, reply_payload)

    def _aseba_reply(self, requester: _Conn, msg_type: int, payload: bytes) -> None:
        """
        Send a reply frame.

        The serial end is point to point, TCP clients share a bus (a switch broadcasts).
        """
        frame = struct.pack("<HHH", len(payload), self.node_id, msg_type) + payload
        if requester.is_pty:
            conns = [requester]
        else:
            with self._lock:
                conns = [c for c in self._conns if c.alive and not c.is_pty]
        for conn in conns:
            conn.send(frame)

    def _aseba_handle(self, msg_type: int, payload: bytes) -> list[tuple[int, bytes]]:
        words = [w for (w,) in struct.iter_unpack("<H", payload[: len(payload) // 2 * 2])]
        if msg_type < 0xA000:
            return []  # user events (this VM runs no program) and node-to-host messages
        if msg_type == MSG_LIST_NODES:
            return [(MSG_NODE_PRESENT, struct.pack("<H", self.protocol_version))]
        if msg_type == MSG_GET_DESCRIPTION:
            # "up to protocol version 4 included, target must answer to GetDescription"
            return self._description(-2) if words and words[0] <= 4 else []
        if not words or words[0] != self.node_id:
            return []  # a command for another node
        args = words[1:]
        if msg_type == MSG_GET_NODE_DESCRIPTION:
            return self._description(-2)
        if msg_type == MSG_GET_NODE_DESCRIPTION_FRAGMENT and len(args) >= 2:
            fragment = args[1] - 0x10000 if args[1] >= 0x8000 else args[1]
            return self._description(fragment)
        if msg_type == MSG_GET_DEVICE_INFO and args:
            if args[0] == DEVICE_INFO_UUID:
                data = self.uuid.bytes
            elif args[0] == DEVICE_INFO_NAME:
                data = self.name.encode()[:255]
            else:
                return []
            return [(MSG_DEVICE_INFO, bytes([args[0], len(data)]) + data)]
        if msg_type == MSG_GET_VARIABLES and len(args) >= 2:
            start, length = args[0], args[1]
            with self._lock:
                end = min(start + length, self.variables_size)
                values = list(self._memory[start:end])
            replies = []
            for i in range(0, len(values), MAX_VARIABLES_PER_MESSAGE):
                chunk = values[i:i + MAX_VARIABLES_PER_MESSAGE]
                replies.append((MSG_VARIABLES, struct.pack(f"<H{len(chunk)}h", start + i, *chunk)))
            return replies
        if msg_type == MSG_SET_VARIABLES and args:
            self._write_span(args[0], args[1:], "aseba")
            return []
        if msg_type == MSG_SET_BYTECODE and args:
            with self._lock:
                self.vm.load(args[0], list(args[1:]))
                self._vm_flags = VM_STEP_BY_STEP_MASK
            return [self._execution_state()]
        if msg_type in (MSG_RESET, MSG_STOP, MSG_PAUSE):
            with self._lock:
                self._vm_flags = VM_STEP_BY_STEP_MASK
                if msg_type == MSG_RESET:  # the firmware sets the init event up on reset
                    self._init_pending = True
                    self.vm.error = None
            return [self._execution_state()]
        if msg_type == MSG_RUN:
            with self._lock:
                self._vm_flags &= ~VM_STEP_BY_STEP_MASK
                if self._init_pending:
                    self._init_pending = False
                    self._run_vm_event(EVENT_INIT)
            return [self._execution_state()]
        if msg_type in (MSG_STEP, MSG_GET_EXECUTION_STATE):
            return [self._execution_state()]
        return []

    # ----------------------------------------------------------------------------- the VM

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
            wake = min(due.values(), default=now + _POLL)
            self._stop.wait(max(0.0005, min(_POLL, wake - time.monotonic())))

    def _emit(self, event: int, data: list[int]) -> None:
        """Send a user event the program emits to every client, as the firmware sends it."""
        payload = struct.pack(f"<{len(data)}h", *[_int16(v) for v in data])
        frame = struct.pack("<HHH", len(payload), self.node_id, event & 0xFFFF) + payload
        with self._lock:
            conns = [c for c in self._conns if c.alive]
        for conn in conns:
            conn.send(frame)

    def _execution_state(self) -> tuple[int, bytes]:
        return (MSG_EXECUTION_STATE_CHANGED, struct.pack("<HH", 0, self._vm_flags))

    def _description(self, fragment: int) -> list[tuple[int, bytes]]:
        """
        Return the node description like AsebaSendDescriptionFragment.

        Head if fragment < 0, every item if fragment == -2, else only the fragment-th (variables,
        then events, natives).
        """
        out: list[tuple[int, bytes]] = []
        if fragment < 0:
            head = _aseba_string("thymio-II") + struct.pack(
                "<HHHHHHH",
                self.protocol_version,
                766 + 768,  # bytecode size (words)
                32,  # stack size
                self.variables_size,
                len(THYMIO_II_VARIABLES),
                len(THYMIO_II_EVENTS),
                len(THYMIO_II_NATIVES),
            )
            out.append((MSG_DESCRIPTION, head))
        items: list[tuple[int, bytes]] = []
        for var_name, size in THYMIO_II_VARIABLES:
            items.append(
                (MSG_NAMED_VARIABLE_DESCRIPTION, struct.pack("<H", size) + _aseba_string(var_name))
            )
        for event_name, doc in THYMIO_II_EVENTS:
            items.append(
                (MSG_LOCAL_EVENT_DESCRIPTION, _aseba_string(event_name) + _aseba_string(doc))
            )
        for fun_name, sizes in THYMIO_II_NATIVES:
            body = (
                _aseba_string(fun_name)
                + _aseba_string(f"{fun_name} (fake)")
                + struct.pack("<H", len(sizes))
            )
            for i, size in enumerate(sizes):
                body += struct.pack("<h", size) + _aseba_string(f"arg{i}")
            items.append((MSG_NATIVE_FUNCTION_DESCRIPTION, body))
        if fragment == -2:
            out.extend(items)
        elif 0 <= fragment < len(items):
            out.append(items[fragment])
        return out

    # ----------------------------------------------------------------------------- TDM helpers

    def _tdm_snapshot(self) -> tuple[int, dict[str, list[int]]]:
        """
        Return {name: values} of every named variable.

        Cached per memory version: ServerHandler reads ``node.variables[name]`` in loops; callers
        must not mutate it.
        """
        with self._lock:
            cached = self._snapshot_cache
            if cached is None or cached[0] != self._version:
                cached = self._snapshot_cache = (
                    self._version,
                    {
                        n: list(self._memory[self._offsets[n]:self._offsets[n] + s])
                        for n, s in THYMIO_II_VARIABLES
                    },
                )
            return cached

    def _tdm_write(self, variables: dict[str, Any]) -> None:
        for var_name, values in variables.items():
            if var_name in self._offsets:
                off, size = self._offsets[var_name], self._sizes[var_name]
            elif var_name in self.program_variables:  # the program's own (the TDM knows them)
                off, size = self.program_variables[var_name]
            else:
                log.debug("TDM client wrote unknown variable %r (ignored)", var_name)
                continue
            vals = values if isinstance(values, (list, tuple)) else [values]
            self._write_span(off, [int(v) for v in vals[:size]], "tdm")

    def _tdm_compile_and_load(self, language: int, program: str, load: bool) -> tuple | None:
        """
        Compile Aseba source as the TDM does and load it (stopped; init runs on the next run).

        None, or (message, character, line, column) of a compilation failure.
        """
        if language != 1:  # ThymioFB.PROGRAMMING_LANGUAGE_ASEBA
            return (f"language {language} is not supported (only Aseba)", 0, 0, 0)
        variables = {n: (self._offsets[n], self._sizes[n]) for n, _ in THYMIO_II_VARIABLES}
        events = {n: self._local_event(n) for n, _ in THYMIO_II_EVENTS}
        try:
            code, own = compile_aseba(
                program, variables, events, self.named_size, self.variables_size - self.named_size
            )
        except CompileError as exc:
            return (exc.message, 0, exc.line, exc.column)
        if load:
            with self._lock:
                self.vm.load(0, code)
                self.program_variables = own
                self.program_source = program
                self._vm_flags = VM_STEP_BY_STEP_MASK
                self._init_pending = True
                self._version += 1
                self._changed.notify_all()
        return None

    def _tdm_execution(self, command: str) -> None:
        """SET_VM_EXECUTION_STATE: run (init first after a load or reset), stop, reset."""
        with self._lock:
            if command == "run":
                self._vm_flags &= ~VM_STEP_BY_STEP_MASK
                if self._init_pending:
                    self._init_pending = False
                    self._run_vm_event(EVENT_INIT)
            elif command == "stop":
                self._vm_flags = VM_STEP_BY_STEP_MASK
            elif command == "reset":  # the TDM's reset restarts the program from init
                self.vm.error = None
                self._vm_flags &= ~VM_STEP_BY_STEP_MASK
                self._run_vm_event(EVENT_INIT)
            self._version += 1
            self._changed.notify_all()


def _aseba_string(s: str) -> bytes:
    data = s.encode("utf-8")[:255]
    return bytes([len(data)]) + data


class _TDMSide:
    """
    The TDM protocol for a :class:`FakeThymio`, on top of tdmclient's reference server logic.

    Each client gets its own view of the one robot (a ``ServerNode`` whose ``variables`` are the
    fake's memory and whose ``status`` depends on who holds the lock): READY for the client that
    locked it, BUSY for the others, AVAILABLE when nobody holds it, as the real TDM shows it.
    """

    def __init__(self, fake: FakeThymio):
        try:
            from tdmclient import FlatBuffer, ServerHandler, ServerNode, ThymioFB
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise RuntimeError(
                "FakeThymio(protocol='tdm') needs tdmclient: pip install tdmclient"
            ) from e
        self.fake = fake
        self.FlatBuffer = FlatBuffer
        self.ThymioFB = ThymioFB
        self.ServerHandler = ServerHandler
        self.lock = threading.RLock()
        self.lock_owner: _Conn | None = None
        self.handlers: dict[_Conn, Any] = {}
        self.views: dict[_Conn, Any] = {}
        self.watching: set[_Conn] = set()
        self.node_id = str(uuid.uuid5(fake.uuid, "node"))
        self.group_id = str(uuid.uuid5(fake.uuid, "group"))

        side = self

        class _NodeView(ServerNode):

            def __init__(self, conn: _Conn | None):
                self._conn = conn
                super().__init__(
                    id=side.node_id,
                    group_id=side.group_id,
                    type=ThymioFB.NODE_TYPE_THYMIO2,
                    name=side.fake.name,
                )
                self.data_size = side.fake.variables_size
                self.bytecode_size = 766 + 768
                self.stack_size = 32
                self.compile_error: tuple | None = None

            def compile_and_load(self, language, program, options):
                load = bool(options & ThymioFB.COMPILATION_OPTION_LOAD_ON_TARGET)
                self.compile_error = side.fake._tdm_compile_and_load(language, program, load)
                return self.compile_error

            def run(self):
                super().run()
                side.fake._tdm_execution("run")

            def stop(self):
                super().stop()
                side.fake._tdm_execution("stop")

            def pause(self):
                super().pause()
                side.fake._tdm_execution("stop")

            def reset(self):
                super().reset()
                side.fake._tdm_execution("reset")

            @property
            def status(self) -> int:
                owner = side.lock_owner
                if owner is None:
                    return ThymioFB.NODE_STATUS_AVAILABLE
                return (
                    ThymioFB.NODE_STATUS_READY
                    if owner is self._conn
                    else ThymioFB.NODE_STATUS_BUSY
                )

            @status.setter
            def status(self, value: int) -> None:
                # ServerHandler locks with status = READY and unlocks with status = AVAILABLE
                if value == ThymioFB.NODE_STATUS_READY and side.lock_owner is None:
                    side.lock_owner = self._conn
                elif value == ThymioFB.NODE_STATUS_AVAILABLE and side.lock_owner is self._conn:
                    side.lock_owner = None

            @property
            def variables(self) -> dict[str, list[int]]:
                return side.fake._tdm_snapshot()[1]

            @variables.setter
            def variables(self, value: dict[str, Any]) -> None:
                # ServerHandler does node.variables = {**node.variables, **written}: keep the
                # entries that differ from the memory (what the client wrote)
                if not value:
                    return
                current = side.fake._tdm_snapshot()[1]
                written = {}
                for k, v in value.items():
                    vals = list(v) if isinstance(v, (list, tuple)) else [v]
                    if current.get(k) != vals:
                        written[k] = vals
                side.fake._tdm_write(written)

        self._NodeView = _NodeView

    @property
    def status(self) -> int:
        """Return the robot's status as a client that does not hold the lock sees it."""
        return self._NodeView(None).status

    def serve(self, conn: _Conn) -> None:
        view = self._NodeView(conn)
        handler = self.ServerHandler(None, [view], lambda packet: self._send(conn, packet))
        with self.lock:
            self.handlers[conn] = handler
            self.views[conn] = view
        fake = self.fake
        while True:
            head = fake._recv_exact(conn, 4)
            if head is None:
                return
            (length,) = struct.unpack("<I", head)
            packet = fake._recv_exact(conn, length) if length else b""
            if packet is None:
                return
            if not fake.responsive:
                continue
            msg_type, flags = self._peek(packet)
            with fake._lock:
                fake.received[f"tdm:{msg_type}"] += 1
            with self.lock:
                owner_before = self.lock_owner
                # a LOCK_NODE on a node that is not AVAILABLE is answered "node busy" by
                # ServerHandler
                handler.process_message(packet)
                owner_changed = owner_before is not self.lock_owner
                if (
                    msg_type == self.ThymioFB.MESSAGE_TYPE_COMPILE_AND_LOAD_CODE_ON_VM
                    and view.compile_error is not None
                ):
                    # ServerHandler builds the failure message but never sends it
                    self._send(
                        conn,
                        handler.thymio.create_msg_compilation_result_failure(
                            self._request_id(packet), *view.compile_error
                        ),
                    )
                    view.compile_error = None
                if msg_type == self.ThymioFB.MESSAGE_TYPE_WATCH_NODE:
                    if flags & self.ThymioFB.WATCHABLE_INFO_VARIABLES:
                        self.watching.add(conn)
                        handler.send_variables_changed(view)  # current values, as the TDM does
                    else:
                        self.watching.discard(conn)
            if owner_changed:
                self._nodes_changed(exclude=conn)

    def _peek(self, packet: bytes) -> tuple[int, int]:
        fb = self.FlatBuffer()
        try:
            fb.parse(packet, self.ThymioFB.SCHEMA)
            msg_type = fb.root.union_type
            flags = 0
            if msg_type == self.ThymioFB.MESSAGE_TYPE_WATCH_NODE:
                flags = self.FlatBuffer.field_val(fb.root.union_data[0].fields[2], 0)
            return msg_type, flags
        except Exception:  # malformed: let ServerHandler deal with it
            return -1, 0

    def _request_id(self, packet: bytes) -> int:
        fb = self.FlatBuffer()
        fb.parse(packet, self.ThymioFB.SCHEMA)
        return self.FlatBuffer.field_val(fb.root.union_data[0].fields[0], 0)

    def _send(self, conn: _Conn, packet: bytes) -> None:
        conn.send(struct.pack("<I", len(packet)) + packet)

    def _nodes_changed(self, exclude: _Conn | None = None) -> None:
        with self.lock:
            handlers = [h for c, h in self.handlers.items() if c is not exclude and c.alive]
        for handler in handlers:
            handler.send_nodes_changed()

    def variables_changed(self, names: Iterable[str]) -> None:
        """Push VARIABLES_CHANGED for ``names`` to every client watching variables."""
        with self.lock:
            targets = [c for c in self.watching if c.alive]
        if not targets:
            return
        snap = self.fake._tdm_snapshot()[1]
        msg = self.ThymioFB.create_message(
            (
                self.ThymioFB.MESSAGE_TYPE_VARIABLES_CHANGED,
                (
                    (self.ThymioFB.id_str_to_bytes(self.node_id),),
                    [(n, snap[n]) for n in names],
                ),
            ),
            self.ThymioFB.SCHEMA,
        )
        for conn in targets:
            self._send(conn, msg)

    def disconnected(self, conn: _Conn) -> None:
        with self.lock:
            self.handlers.pop(conn, None)
            self.views.pop(conn, None)
            self.watching.discard(conn)
            released = self.lock_owner is conn
            if released:  # the TDM unlocks a node whose client went away
                self.lock_owner = None
        if released:
            self._nodes_changed()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m thymio_adapt.hardware.fake_thymio",
        description="Serve a fake Thymio II on 127.0.0.1 for dry runs of the HAL node without a "
                    "robot.",
    )
    parser.add_argument(
        "--protocol",
        choices=("aseba", "tdm"),
        default="aseba",
        help="aseba: for kind thymiodirect-tcp (default); tdm: for kind tdm",
    )
    parser.add_argument(
        "--port",
        type=int,
        default=None,
        help=f"TCP port (default {DEFAULT_ASEBA_PORT} for aseba, {DEFAULT_TDM_PORT} for tdm; 0 = "
             "any)",
    )
    parser.add_argument(
        "--prox", default="0,0,0,0,0,0,0", help="initial prox.horizontal, 7 comma-separated values"
    )
    parser.add_argument("--node-id", type=int, default=52_006, help="Aseba node id")
    parser.add_argument("--name", default="fake-thymio", help="robot name")
    parser.add_argument(
        "--serial",
        action="store_true",
        help="aseba only: also serve the robot on a pseudo-terminal (for kind "
             "thymiodirect-serial)",
    )
    parser.add_argument(
        "-v", "--verbose", action="store_true", help="log every motor target written"
    )
    args = parser.parse_args(argv)
    if args.serial and args.protocol != "aseba":
        parser.error("--serial needs --protocol aseba")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    port = (
        args.port
        if args.port is not None
        else (DEFAULT_ASEBA_PORT if args.protocol == "aseba" else DEFAULT_TDM_PORT)
    )
    prox = [float(v) for v in args.prox.split(",")]
    fake = FakeThymio(
        port,
        protocol=args.protocol,
        node_id=args.node_id,
        name=args.name,
        proximity=prox,
        serial=args.serial,
    )
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    with fake:
        kind = "thymiodirect-tcp" if args.protocol == "aseba" else "tdm"
        print(
            f"fake Thymio ({args.protocol}) on {HOST}:{fake.port}: connect with kind={kind!r}, "
            f"port={fake.port}; Ctrl-C to stop",
            flush=True,
        )
        if fake.serial_port:
            print(
                f"  and on serial port {fake.serial_port}: kind='thymiodirect-serial', "
                f"serial_port={fake.serial_port!r}",
                flush=True,
            )
        seen = 0
        while not done.wait(0.1):
            writes = fake.writes
            for w in writes[seen:]:
                if args.verbose or w.name in (LEFT_VAR, RIGHT_VAR):
                    print(f"{w.protocol} write {w.name} = {list(w.values)}", flush=True)
            seen = len(writes)
    print(f"fake Thymio stopped; final motor targets {fake.motor_targets}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
