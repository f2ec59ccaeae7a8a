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

This module is the public face (:class:`FakeThymio` and :func:`main`, the ``fake_thymio``
command); its parts live next to it: :mod:`.fake_memory` (variables and the write log),
:mod:`.fake_aseba` (the Aseba protocol), :mod:`.fake_firmware` (the program's events and
timers), :mod:`.fake_tdm` (the TDM protocol), :mod:`.fake_connections` (client sockets and
the pseudo-terminal), :mod:`.aseba_messages` and :mod:`.thymio_ii_firmware` (the protocol's
constants and the robot's description).
"""

from __future__ import annotations

import argparse
import collections
import logging
import signal
import socket
import threading
import uuid
from typing import Sequence

from thymio_adapt.hardware.aseba_messages import int16, VM_STEP_BY_STEP_MASK
from thymio_adapt.hardware.aseba_vm import AsebaVM
from thymio_adapt.hardware.fake_aseba import FakeAsebaNode
from thymio_adapt.hardware.fake_connections import ClientConn, POLL, PtyEnd
from thymio_adapt.hardware.fake_firmware import FakeFirmware
from thymio_adapt.hardware.fake_memory import FakeMemory, VariableWrite
from thymio_adapt.hardware.fake_tdm import FakeTDMHooks, TDMSide
from thymio_adapt.hardware.thymio_ii_firmware import (
    ASEBA_PID_THYMIO2,
    LEFT_VAR,
    RIGHT_VAR,
    THYMIO_II_EVENTS,
    THYMIO_II_NATIVES,
    THYMIO_II_VARIABLES,
)

__all__ = [
    "DEFAULT_ASEBA_PORT",
    "DEFAULT_TDM_PORT",
    "FakeThymio",
    "HOST",
    "THYMIO_II_EVENTS",
    "THYMIO_II_NATIVES",
    "THYMIO_II_VARIABLES",
    "VariableWrite",
    "main",
]

log = logging.getLogger(__name__)

HOST = "127.0.0.1"
DEFAULT_ASEBA_PORT = 33333  # ASEBA_DEFAULT_PORT (asebaswitch, simulators)
DEFAULT_TDM_PORT = 8596  # tdmclient.Client.DEFAULT_TDM_PORT


class FakeThymio(FakeMemory, FakeAsebaNode, FakeFirmware, FakeTDMHooks):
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
        self._memory[self._offsets["_id"]] = int16(node_id)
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
        self._conns: list[ClientConn] = []
        self._conn_count = 0
        self._tdm: TDMSide | None = None
        if proximity is not None:
            self.set_proximity(proximity)

    # ----------------------------------------------------------------------------- lifecycle

    def start(self) -> "FakeThymio":
        """Bind 127.0.0.1, start listening and serving in background threads; returns self."""
        if self._accept_thread is not None:
            return self
        if self.protocol == "tdm":
            self._tdm = TDMSide(self)
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind((HOST, self._requested_port))
        except OSError:
            listener.close()
            raise
        listener.listen(8)
        listener.settimeout(POLL)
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
            end = PtyEnd()
            self.serial_port = end.path
            with self._lock:
                self._conn_count += 1
                conn = ClientConn(end, end.path, self._conn_count, is_pty=True)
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
            sock.settimeout(POLL)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._conn_count += 1
                conn = ClientConn(sock, peer, self._conn_count)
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

    def _shutdown_conn(self, conn: ClientConn) -> None:
        with conn.send_lock:
            conn.alive = False
        try:
            conn.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass

    def _recv_exact(self, conn: ClientConn, n: int) -> bytes | None:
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

    def _serve(self, conn: ClientConn) -> None:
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
