"""
The tdm backend: a robot managed by the Thymio Device Manager, through tdmclient.

:class:`TDMTransport` frames tdmclient's packets on a :class:`~.link_streams.Stream`;
:class:`TDMBackend` pumps tdmclient's ``ClientAsync`` state machine with deadlines to find,
lock and watch the robot, load the watchdog program, and send the wheel targets.
"""

from __future__ import annotations

import functools
import logging
import queue
import threading
import time
from typing import Any, Callable

from thymio_adapt.hardware.link_backend import Backend, LEFT_VAR, PROX_VAR, RIGHT_VAR
from thymio_adapt.hardware.link_errors import RobotUnavailable, TDM_HINT
from thymio_adapt.hardware.link_streams import POLL, Stream

# the public module's logger: the whole link logs under one name
log = logging.getLogger("thymio_adapt.hardware.thymio_link")


class TDMTransport:
    """
    Drop-in for ``tdmclient.TDMConnection`` over a :class:`Stream`.

    Packets with a uint32 little-endian length prefix on TCP, with an input thread that ends on
    :meth:`close`.
    """

    def __init__(self, stream: Stream):
        self.stream = stream
        self._queue: queue.Queue[bytes] = queue.Queue()
        self._out = threading.Lock()
        self.comm_error: str | None = None
        self.on_comm_error = None
        self._thread = threading.Thread(
            target=self._run, name=f"ThymioLink-tdm-input[{stream.where}]", daemon=True
        )
        self._thread.start()

    def _run(self) -> None:
        while True:
            try:
                length = int.from_bytes(self.stream.read(4), "little")
                packet = self.stream.read(length) if length else b""
            except TimeoutError:  # StreamClosed: closed or lost
                return
            self._queue.put(packet)

    def send_packet(self, packet: bytes) -> None:
        with self._out:
            self.stream.write(len(packet).to_bytes(4, "little") + packet)

    def receive_packet(self) -> bytes | None:
        try:
            return self._queue.get_nowait()
        except queue.Empty:
            return None

    def request_shutdown(self, on_terminated: Callable[[], None] | None = None) -> None:
        self.close()
        if on_terminated is not None:
            on_terminated()

    def close(self) -> None:
        self.stream.close()
        if self._thread is not threading.current_thread():
            self._thread.join(1.0 + 2 * POLL)
        self.stream.release()


class TDMBackend(Backend):
    """
    tdmclient's ``ClientAsync`` state machine.

    Pumped by the link with deadlines (its coroutines wait without time-out).
    """

    kind = "tdm"

    def __init__(
        self,
        stream: Stream,
        where: str,
        deadline: float,
        timeout: float,
        *,
        node_id: str | None,
        robot_name: str | None,
        password: str | None,
        watchdog: bool = True,
    ):
        try:
            from tdmclient import ClientAsync, ThymioFB
        except ImportError as e:
            stream.release()
            raise ImportError("kind='tdm' needs tdmclient: pip install tdmclient") from e
        self.FB = ThymioFB
        self.where = where
        self.description = where
        self._transport = TDMTransport(stream)
        self._node = None
        self._locked = False
        self._write_error: str | None = None
        self._watchdog = False
        try:
            try:
                self._client = ClientAsync(
                    tdm_transport=self._transport, password=password
                )  # sends handshake
            except OSError as e:
                raise RobotUnavailable(
                    f"{where}: cannot send the TDM handshake: {e}. {TDM_HINT}."
                ) from None
            self._connect(node_id, robot_name, deadline, timeout)
            if watchdog:
                self._load_watchdog(deadline, timeout)
        except BaseException:
            self._transport.close()
            raise

    def _pump(self) -> None:
        if self._transport.stream.lost is not None:
            raise RobotUnavailable(
                f"{self.description}: connection to the TDM lost "
                f"({self._transport.stream.lost}). {TDM_HINT}."
            )
        try:
            self._client.process_waiting_messages()
        except RobotUnavailable:
            raise
        except Exception as e:
            raise RobotUnavailable(
                f"{self.description}: bad message from the TDM: {e!r}"
            ) from None

    def _pump_until(self, done: Callable[[], bool], deadline: float) -> bool:
        while True:
            self._pump()
            if done():
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)

    def _request(self, send: Callable[..., None], deadline: float) -> tuple[bool, Any]:
        result: list[Any] = []
        send(request_id_notify=result.append)
        ok = self._pump_until(lambda: bool(result), deadline)
        return ok, (result[0] if result else None)

    def _error_text(self, result: Any) -> str:
        code = result.get("error_code") if isinstance(result, dict) else None
        return self.FB.ERROR_MSG_DICT.get(code, str(result))

    def _connect(
        self, node_id: str | None, robot_name: str | None, deadline: float, timeout: float
    ) -> None:
        FB = self.FB

        def matching() -> list[Any]:
            return list(
                self._client.filter_nodes(
                    self._client.nodes, node_id=node_id, node_name=robot_name
                )
            )

        def available() -> bool:
            return any(n.status == FB.NODE_STATUS_AVAILABLE for n in matching())

        if not self._pump_until(available, deadline):
            nodes = [(n.props.get("name"), n.id_str, n.status) for n in self._client.nodes]
            if not nodes:
                what = (
                    "the TDM did not answer the handshake"
                    if self._client.protocol_version is None
                    else "the TDM lists no robot"
                )
                raise RobotUnavailable(f"{self.where}: {what} within {timeout:g} s. {TDM_HINT}.")
            busy = [n for n in matching() if n.status == FB.NODE_STATUS_BUSY]
            if busy:
                raise RobotUnavailable(
                    f"{self.where}: robot {busy[0].props.get('name')!r} is locked by another "
                    "client of the TDM (Thymio Suite, another program): release it and retry."
                )
            raise RobotUnavailable(
                f"{self.where}: no available robot matching node_id={node_id!r}, "
                f"robot_name={robot_name!r} within {timeout:g} s; the TDM lists "
                f"(name, id, status): {nodes}."
            )
        node = next(n for n in matching() if n.status == FB.NODE_STATUS_AVAILABLE)
        self._node = node
        self.description = f"{self.where}, robot {node.props.get('name')!r} ({node.id_str})"
        ok, result = self._request(node.send_lock_node, deadline)
        if not ok:
            raise RobotUnavailable(
                f"{self.description}: the TDM did not confirm the lock within {timeout:g} s."
            )
        if result is not None:
            raise RobotUnavailable(
                f"{self.description}: the TDM refused to lock the robot: "
                f"{self._error_text(result)}."
            )
        self._locked = True
        ok, result = self._request(
            functools.partial(node.watch_node, FB.WATCHABLE_INFO_VARIABLES), deadline
        )
        if not ok or result is not None:
            raise RobotUnavailable(
                f"{self.description}: watching the robot's variables failed: "
                f"{'time-out' if not ok else self._error_text(result)}."
            )
        if not self._pump_until(lambda: PROX_VAR in node.var, deadline):
            raise RobotUnavailable(
                f"{self.description}: the TDM sent no {PROX_VAR} within {timeout:g} s."
            )

    def _load_watchdog(self, deadline: float, timeout: float) -> None:
        """
        Load the watchdog: the robot zeroes its motors 0.5 s after the last command.

        Compile and load :data:`~.aseba_vm.WATCHDOG_SOURCE` on the locked robot (the TDM compiles
        it), then run it: from now on the robot zeroes its motors 0.5 s after the last command,
        whatever happens to this computer or the TDM.
        """
        from thymio_adapt.hardware.aseba_vm import WATCHDOG_SOURCE

        node = self._node
        ok, result = self._request(
            functools.partial(node.send_program, WATCHDOG_SOURCE, True), deadline
        )
        if not ok:
            raise RobotUnavailable(
                f"{self.description}: the TDM sent no compilation result for the watchdog "
                f"program within {timeout:g} s."
            )
        if result is not None:
            where = (
                f" (line {result.get('error_line')})"
                if isinstance(result, dict) and "error_line" in result
                else ""
            )
            what = (
                result.get("error_msg")
                if isinstance(result, dict) and "error_msg" in result
                else self._error_text(result)
            )
            raise RobotUnavailable(
                f"{self.description}: the TDM could not compile the watchdog program: "
                f"{what}{where}."
            )
        ok, result = self._request(
            functools.partial(node.set_vm_execution_state, self.FB.VM_EXECUTION_STATE_COMMAND_RUN),
            deadline,
        )
        if not ok or result is not None:
            raise RobotUnavailable(
                f"{self.description}: starting the watchdog program failed: "
                f"{'time-out' if not ok else self._error_text(result)}."
            )
        self._watchdog = True
        self.description += ", watchdog 0.5 s"

    def _check_node(self) -> None:
        if self._node.status in (self.FB.NODE_STATUS_DISCONNECTED, self.FB.NODE_STATUS_UNKNOWN):
            raise RobotUnavailable(
                f"{self.description}: the TDM reports the robot disconnected. {TDM_HINT}."
            )
        if self._write_error is not None:
            err, self._write_error = self._write_error, None
            raise RobotUnavailable(f"{self.description}: setting the wheel targets failed: {err}.")

    def read_proximity(self) -> list[float]:
        self._pump()
        self._check_node()
        values = self._node.var[PROX_VAR]
        return [float(v) for v in values]

    def _on_write_result(self, result: Any) -> None:
        if result is not None:
            self._write_error = self._error_text(result)

    def write_targets(self, left: int, right: int) -> None:
        self._pump()
        self._check_node()
        try:
            if self._watchdog:  # a command: the robot's watchdog starts again (before the targets)
                from thymio_adapt.hardware.aseba_vm import WATCHDOG_VARIABLE

                self._node.send_set_variables(
                    {WATCHDOG_VARIABLE: [0]}, request_id_notify=self._on_write_result
                )
            self._node.send_set_variables(
                {LEFT_VAR: [left], RIGHT_VAR: [right]}, request_id_notify=self._on_write_result
            )
        except OSError as e:
            raise RobotUnavailable(
                f"{self.description}: cannot send the wheel targets: {e}. {TDM_HINT}."
            ) from None

    def close(self) -> None:
        try:
            if self._locked and self._transport.stream.lost is None:
                # wait (briefly) for the unlock: the TDM then has processed the final stop too
                self._request(self._node.send_unlock_node, time.monotonic() + 1.0)
        except Exception as e:
            log.debug("%s: unlock on close failed: %s", self.description, e)
        finally:
            self._locked = False
            self._transport.close()
            self._client.tdm = None
