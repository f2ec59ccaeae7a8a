"""
The fake robot's Thymio Device Manager side, on top of tdmclient's reference server logic.

:class:`TDMSide` serves TDM clients (:class:`tdmclient.ServerHandler` per client, one
``ServerNode`` view of the robot each, the lock released when its holder disconnects,
VARIABLES_CHANGED pushed to watchers); :class:`FakeTDMHooks` is the part of
:class:`~thymio_adapt.hardware.fake_thymio.FakeThymio` it calls: variable snapshots and writes,
compiling and loading Aseba source as the TDM does, and the VM execution commands.
"""

from __future__ import annotations

import logging
import struct
import threading
import uuid
from typing import Any, Iterable, TYPE_CHECKING

from thymio_adapt.hardware.aseba_messages import VM_STEP_BY_STEP_MASK
from thymio_adapt.hardware.aseba_vm import CompileError, compile_aseba, EVENT_INIT
from thymio_adapt.hardware.fake_connections import ClientConn
from thymio_adapt.hardware.thymio_ii_firmware import THYMIO_II_EVENTS, THYMIO_II_VARIABLES

if TYPE_CHECKING:
    from thymio_adapt.hardware.fake_thymio import FakeThymio

# the public module's logger: the whole fake logs under one name
log = logging.getLogger("thymio_adapt.hardware.fake_thymio")


class FakeTDMHooks:
    """
    What :class:`TDMSide` asks of a :class:`~thymio_adapt.hardware.fake_thymio.FakeThymio`.

    Uses its memory, VM and lock (``_memory``, ``_offsets``, ``_sizes``, ``_version``,
    ``_snapshot_cache``, ``program_variables``, ``vm``, ``_vm_flags``, ``_lock``).
    """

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


class TDMSide:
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
        self.lock_owner: ClientConn | None = None
        self.handlers: dict[ClientConn, Any] = {}
        self.views: dict[ClientConn, Any] = {}
        self.watching: set[ClientConn] = set()
        self.node_id = str(uuid.uuid5(fake.uuid, "node"))
        self.group_id = str(uuid.uuid5(fake.uuid, "group"))

        side = self

        class _NodeView(ServerNode):

            def __init__(self, conn: ClientConn | None):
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

    def serve(self, conn: ClientConn) -> None:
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

    def _send(self, conn: ClientConn, packet: bytes) -> None:
        conn.send(struct.pack("<I", len(packet)) + packet)

    def _nodes_changed(self, exclude: ClientConn | None = None) -> None:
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

    def disconnected(self, conn: ClientConn) -> None:
        with self.lock:
            self.handlers.pop(conn, None)
            self.views.pop(conn, None)
            self.watching.discard(conn)
            released = self.lock_owner is conn
            if released:  # the TDM unlocks a node whose client went away
                self.lock_owner = None
        if released:
            self._nodes_changed()
