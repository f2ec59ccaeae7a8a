"""
The fake robot's Aseba side: answers the requests of the Aseba binary protocol as the firmware.

:class:`FakeAsebaNode` is the part of :class:`~thymio_adapt.hardware.fake_thymio.FakeThymio`
that reads frames from a client, answers them like the Aseba VM firmware
(``AsebaVMDebugMessage``: node list, description, device info, variables, bytecode and execution
state) and sends the user events the loaded program emits.
"""

from __future__ import annotations

import struct

from thymio_adapt.hardware.aseba_messages import (
    aseba_string,
    DEVICE_INFO_NAME,
    DEVICE_INFO_UUID,
    int16,
    MAX_VARIABLES_PER_MESSAGE,
    MSG_DESCRIPTION,
    MSG_DEVICE_INFO,
    MSG_EXECUTION_STATE_CHANGED,
    MSG_GET_DESCRIPTION,
    MSG_GET_DEVICE_INFO,
    MSG_GET_EXECUTION_STATE,
    MSG_GET_NODE_DESCRIPTION,
    MSG_GET_NODE_DESCRIPTION_FRAGMENT,
    MSG_GET_VARIABLES,
    MSG_LIST_NODES,
    MSG_LOCAL_EVENT_DESCRIPTION,
    MSG_NAMED_VARIABLE_DESCRIPTION,
    MSG_NAMES,
    MSG_NATIVE_FUNCTION_DESCRIPTION,
    MSG_NODE_PRESENT,
    MSG_PAUSE,
    MSG_RESET,
    MSG_RUN,
    MSG_SET_BYTECODE,
    MSG_SET_VARIABLES,
    MSG_STEP,
    MSG_STOP,
    MSG_VARIABLES,
    VM_STEP_BY_STEP_MASK,
)
from thymio_adapt.hardware.aseba_vm import EVENT_INIT
from thymio_adapt.hardware.fake_connections import ClientConn
from thymio_adapt.hardware.thymio_ii_firmware import (
    THYMIO_II_EVENTS,
    THYMIO_II_NATIVES,
    THYMIO_II_VARIABLES,
)


class FakeAsebaNode:
    """
    The Aseba protocol of a :class:`~thymio_adapt.hardware.fake_thymio.FakeThymio`.

    Uses its connections, memory and VM state (``_conns``, ``_memory``, ``_lock``, ``vm``,
    ``_vm_flags``, ``_init_pending``, ``received``, ``responsive``).
    """

    def _serve_aseba(self, conn: ClientConn) -> None:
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
            name = MSG_NAMES.get(
                msg_type, "USER_EVENT" if msg_type < 0x8000 else f"0x{msg_type:04x}"
            )
            with self._lock:
                self.received[name] += 1
            for reply_type, reply_payload in self._aseba_handle(msg_type, payload):
                self._aseba_reply(conn, reply_type, reply_payload)

    def _aseba_reply(self, requester: ClientConn, msg_type: int, payload: bytes) -> None:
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

    def _emit(self, event: int, data: list[int]) -> None:
        """Send a user event the program emits to every client, as the firmware sends it."""
        payload = struct.pack(f"<{len(data)}h", *[int16(v) for v in data])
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
            head = aseba_string("thymio-II") + struct.pack(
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
                (MSG_NAMED_VARIABLE_DESCRIPTION, struct.pack("<H", size) + aseba_string(var_name))
            )
        for event_name, doc in THYMIO_II_EVENTS:
            items.append(
                (MSG_LOCAL_EVENT_DESCRIPTION, aseba_string(event_name) + aseba_string(doc))
            )
        for fun_name, sizes in THYMIO_II_NATIVES:
            body = (
                aseba_string(fun_name)
                + aseba_string(f"{fun_name} (fake)")
                + struct.pack("<H", len(sizes))
            )
            for i, size in enumerate(sizes):
                body += struct.pack("<h", size) + aseba_string(f"arg{i}")
            items.append((MSG_NATIVE_FUNCTION_DESCRIPTION, body))
        if fragment == -2:
            out.extend(items)
        elif 0 <= fragment < len(items):
            out.append(items[fragment])
        return out
